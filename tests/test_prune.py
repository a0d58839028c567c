"""sgpg-global's reverse pass (sgpg.planners.reverse_pass): fewer views, no reconstructable sample lost, a registrable graph."""

import numpy as np
import pytest
from scipy import sparse
from scipy.sparse.csgraph import connected_components

from sgpg.errors import InputError
from sgpg.geometry.camera import get_camera
from sgpg.geometry.orientation import direction, world_from_cam
from sgpg.planners.reverse_pass import (
    PruneConfig,
    _DenseCover,
    _Graph,
    contributions,
    prune_views,
)
from sgpg.reconstructability.heuristic import HeuristicConfig, h_values, visibility
from sgpg.reconstructability.viewgraph import overlap_graph

CFG = HeuristicConfig()
CAM = get_camera("p4rtk_sim")


def _graph_rules(cfg):
    return cfg.pairs, cfg.min_overlap, cfg.max_match_view_angle_deg


def _site(seed=0):
    """A 60 x 40 m ground seen by a dense grid of slightly tilted views at the 2 cm distance."""
    rng = np.random.default_rng(seed)
    d = CAM.distance_for_gsd(0.02)
    pts = np.c_[rng.uniform(0, 60, (3000, 1)), rng.uniform(0, 40, (3000, 1)), np.zeros((3000, 1))]
    nor = np.tile([0.0, 0.0, 1.0], (3000, 1))
    gx, gy = np.meshgrid(np.arange(0, 61, 4.0), np.arange(0, 41, 3.0))
    xy = np.c_[gx.ravel(), gy.ravel()]
    yaw = rng.uniform(-0.5, 0.5, len(xy))
    pitch = np.radians(rng.uniform(-90, -70, len(xy)))
    axes = direction(yaw, pitch)
    pos = np.c_[xy, np.zeros(len(xy))] - d * axes
    R = np.transpose(world_from_cam(yaw, pitch), (0, 2, 1))
    targets = np.c_[xy, np.zeros(len(xy))]
    return pts, nor, pos, R, axes, targets, 2 * d


def test_contributions_sum_to_h():
    pts, nor, pos, R, _, _, dmax = _site()
    t = visibility(pts, nor, pos, R, CAM, dmax, CFG)
    np.testing.assert_allclose(contributions(t, dmax, CFG).sum(axis=1) / 2, h_values(t, dmax, CFG), atol=1e-9)


def test_reverse_pass_keeps_every_reconstructable_sample_and_a_connected_graph():
    pts, nor, pos, R, axes, tg, dmax = _site()
    t = visibility(pts, nor, pos, R, CAM, dmax, CFG)
    cfg = PruneConfig(min_depth_views=6)
    res = prune_views(t, np.ones(len(pts)), pos, axes, tg, dmax, CFG, cfg)
    kept = np.flatnonzero(res.keep)
    assert 0 < len(kept) < 0.7 * len(pos)                # a dense grid has views to spare
    assert len(res.order) == len(pos) - len(kept) and not res.keep[res.order].any()
    recon = res.h_before >= CFG.ht
    assert recon.mean() > 0.8
    fresh = h_values(visibility(pts, nor, pos[kept], R[kept], CAM, dmax, CFG), dmax, CFG)
    assert (fresh[recon] >= CFG.ht).all()                # nothing reconstructable was lost
    np.testing.assert_allclose(fresh, res.h_after, atol=1e-9)
    # the kept views' graph, built afresh: every view keeps two stereo partners (or all it had), one component
    before = overlap_graph(t, np.ones(len(pts)), pos, axes, tg, *_graph_rules(cfg))
    t2 = visibility(pts, nor, pos[kept], R[kept], CAM, dmax, CFG)
    nb = overlap_graph(t2, np.ones(len(pts)), pos[kept], axes[kept], tg[kept], *_graph_rules(cfg))
    had = np.asarray(before.sum(axis=1)).ravel()[kept]
    assert (had >= cfg.min_neighbours).mean() > 0.5
    assert (np.asarray(nb.sum(axis=1)).ravel() >= np.minimum(had, cfg.min_neighbours)).all()
    assert connected_components(nb + nb.T, directed=False)[0] == connected_components(before + before.T)[0]
    # every sample keeps min_depth_views views whose stereo partners also see it (or all it had)
    depth_views = lambda tab, g: _DenseCover(tab.view, tab.valid, g, cfg.agree, 10**9).floor  # noqa: E731
    assert (depth_views(t2, nb) >= np.minimum(depth_views(t, before), cfg.min_depth_views)).all()


def test_a_removal_is_refused_exactly_when_it_adds_a_piece_to_the_graph():
    """The pass's cut-vertex rule against its definition: a component count of the live views with and without v."""
    rng = np.random.default_rng(3)
    for trial in range(8):
        m = 24
        nb = sparse.csr_matrix(rng.random((m, m)) < rng.uniform(0.03, 0.12))
        nb.setdiag(False)
        nb.eliminate_zeros()
        g = _Graph(nb, 0)
        sym = (nb + nb.T).astype(bool).tocsr()
        for step in range(8):
            alive = np.flatnonzero(g.alive)
            pieces = lambda keep: connected_components(sym[keep][:, keep], directed=False)[0]  # noqa: E731
            for v in alive:
                assert g.may_remove(int(v)) == (pieces(alive[alive != v]) <= pieces(alive)), (trial, step, v)
            g.remove(int(rng.choice([v for v in alive if g.may_remove(int(v))] or alive)))


def test_stricter_settings_keep_more_views():
    pts, nor, pos, R, axes, tg, dmax = _site(1)
    t = visibility(pts, nor, pos, R, CAM, dmax, CFG)
    n_kept = [int(prune_views(t, np.ones(len(pts)), pos, axes, tg, dmax, CFG, c).keep.sum())
              for c in (PruneConfig(min_depth_views=6), PruneConfig(min_depth_views=6, h_keep=1.5),
                        PruneConfig(min_depth_views=6, min_neighbours=4), PruneConfig(min_depth_views=12))]
    assert n_kept[1] >= n_kept[0] and n_kept[2] >= n_kept[0] and n_kept[3] > 1.5 * n_kept[0]


@pytest.mark.parametrize("kw", [{"min_overlap": 0.0}, {"min_overlap": 1.5}, {"min_neighbours": -1}, {"h_keep": 0.5},
                                {"max_axis_angle_deg": 0.0}, {"min_parallax_deg": 40.0}])
def test_bad_settings_are_input_errors(kw):
    with pytest.raises(InputError):
        PruneConfig(**kw)


def test_a_bad_setting_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys):
    from eval.cli import main

    rc = main(["-q", "plan", "--scene", "mini", "--planner", "sgpg-global", "--set", "plan.planner.prune.min_overlap=2",
               "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err == ["sgpg: error: min_overlap takes a share in (0, 1], got 2.0"]
