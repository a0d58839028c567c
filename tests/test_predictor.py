"""The plan-level predictor (sgpg.plan.predictor): H counted over the largest piece of the match graph."""

import numpy as np
import pytest

from sgpg.geometry.camera import get_camera
from sgpg.plan.predictor import PredictorConfig, predict, triangulation_error
from sgpg.reconstructability.heuristic import HeuristicConfig


def _ground(half_w: float = 40.0, n: int = 4000, seed: int = 0):
    rng = np.random.default_rng(seed)
    pts = np.c_[rng.uniform(-half_w, half_w, (n, 2)), np.zeros(n)]
    return pts, np.tile([0.0, 0.0, 1.0], (n, 1))


def _nadir_block(x0: float, x1: float, step: float, alt: float):
    xs, ys = np.meshgrid(np.arange(x0, x1 + 1e-9, step), np.arange(-30.0, 30.0 + 1e-9, step))
    pos = np.c_[xs.ravel(), ys.ravel(), np.full(xs.size, alt)]
    return pos, np.zeros(len(pos)), np.full(len(pos), -np.pi / 2)


def _terms(blocks, cfg=PredictorConfig(), dense=False):
    pos = np.vstack([b[0] for b in blocks])
    yaw = np.concatenate([b[1] for b in blocks])
    pitch = np.concatenate([b[2] for b in blocks])
    pts, nor = _ground()
    return predict(pts, nor, pos, yaw, pitch, get_camera("p4rtk_sim"), 60.0, HeuristicConfig(), cfg=cfg, dense=dense)


def test_one_connected_grid_predicts_its_reconstructable_fraction():
    t = _terms([_nadir_block(-30.0, 30.0, 6.0, 20.0)])
    assert t["pieces"] == 1 and t["registrable_share"] == 1.0
    assert t["predicted"] == t["reconstructable"] > 0.5


def test_views_in_pieces_count_only_the_largest_piece():
    """Two grids over the two halves, 40 m apart with nothing seen in common: SfM registers one of them."""
    left, right = _nadir_block(-38.0, -20.0, 6.0, 20.0), _nadir_block(20.0, 38.0, 6.0, 20.0)
    right = (right[0][:-7], right[1][:-7], right[2][:-7])           # the right grid is the smaller one
    t = _terms([left, right])
    assert t["pieces"] == 2 and 0.5 < t["registrable_share"] < 0.65
    assert t["predicted"] < 0.75 * t["reconstructable"]
    # views whose axes differ by more than the link angle do not link either
    tilted = _nadir_block(-30.0, 30.0, 6.0, 20.0)
    steep = (tilted[0] + [0.0, -20.0, 0.0], tilted[1], np.full(len(tilted[0]), np.radians(-42.5)))   # 47.5 deg off nadir
    both = _terms([tilted, steep], PredictorConfig(link_axis_deg=50.0))
    apart = _terms([tilted, steep], PredictorConfig(link_axis_deg=45.0))
    assert both["pieces"] == 1 and apart["pieces"] == 2


def test_no_views_predict_nothing():
    pts, nor = _ground()
    t = predict(pts, nor, np.zeros((0, 3)), np.zeros(0), np.zeros(0), get_camera("p4rtk_sim"), 60.0, HeuristicConfig())
    assert t == {"reconstructable": 0.0, "registrable_share": 0.0, "pieces": 0, "predicted": 0.0, "accurate": 0.0}


def test_the_best_pair_sets_the_triangulation_error():
    """Two views 20 m from a sample at 30 deg parallax: (20 m / f) x 0.5 px / sin 30; a third view at 60 deg is
    beyond the 40 deg cap and does not help; one view alone triangulates nothing."""
    from sgpg.reconstructability.heuristic import ViewTable

    cam = get_camera("p4rtk_sim")
    ang = np.radians([0.0, 30.0, 90.0])
    dirs = np.stack([np.sin(ang), np.zeros(3), np.cos(ang)], axis=1)[None]
    table = ViewTable(np.array([[0, 1, 2]]), dirs, np.full((1, 3), 20.0), np.ones((1, 3)))
    err = triangulation_error(table, cam, 0.5, 40.0)
    assert err[0] == pytest.approx(20.0 / (0.5 * (cam.fx + cam.fy)) * 0.5 / np.sin(np.radians(30.0)))
    alone = ViewTable(np.array([[0, -1, -1]]), dirs, np.full((1, 3), 20.0), np.ones((1, 3)))
    assert np.isinf(triangulation_error(alone, cam, 0.5, 40.0)[0])
    # the accurate share falls with a looser stereo matcher (the same as flying 16x farther)
    near = _terms([_nadir_block(-30.0, 30.0, 6.0, 20.0)])
    far = _terms([_nadir_block(-30.0, 30.0, 6.0, 20.0)], PredictorConfig(sigma_px=8.0))
    assert far["accurate"] < near["accurate"] <= near["predicted"]


def test_only_the_pairs_dense_stereo_takes_count_for_accurate_dense():
    """Two nadir-looking views 20 m above a sample: at 38 deg parallax the capped rule counts them (under 40) but
    dense stereo's does not (over 35); at 30 deg both do; with axes 50 deg apart dense stereo does not either; and
    a pair counts for dense stereo only when one of its views has min_agree partners (two by default)."""
    from sgpg.reconstructability.heuristic import ViewTable
    from sgpg.reconstructability.pairs import PairRules

    cam = get_camera("p4rtk_sim")

    def errs(deg, axis_tilt_deg=0.0, min_agree=1, middle=False):
        a = np.radians([-deg / 2, deg / 2] + ([0.0] if middle else []))
        dirs = np.stack([np.sin(a), np.zeros(len(a)), np.cos(a)], axis=1)[None]
        table = ViewTable(np.arange(len(a))[None], dirs, np.full((1, len(a)), 20.0), np.ones((1, len(a))))
        t = np.radians(axis_tilt_deg)
        axes = np.array([[0.0, 0.0, -1.0], [np.sin(t), 0.0, -np.cos(t)], [0.0, 0.0, -1.0]])
        return (triangulation_error(table, cam, 0.5, 40.0)[0],
                triangulation_error(table, cam, 0.5, 40.0, axes=axes, rules=PairRules(), min_agree=min_agree)[0])

    capped, dense = errs(38.0)
    assert np.isfinite(capped) and np.isinf(dense)
    capped, dense = errs(30.0)
    assert np.isfinite(dense) and dense == pytest.approx(capped)
    assert np.isinf(errs(30.0, axis_tilt_deg=50.0)[1])
    assert np.isinf(errs(30.0, min_agree=2)[1])                        # each view has one partner
    # with a third view between them every view has two partners: the widest pair, 30 deg, is the best one
    assert errs(30.0, min_agree=2, middle=True)[1] == pytest.approx(errs(30.0)[1])
    t = _terms([_nadir_block(-30.0, 30.0, 6.0, 20.0)], dense=True)
    assert 0.0 < t["accurate_dense"] <= t["accurate"]
    assert "accurate_dense" not in _terms([_nadir_block(-30.0, 30.0, 6.0, 20.0)])    # the planner does not pay for it
