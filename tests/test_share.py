"""sgpg-share's facades (sgpg.planners.facades): coplanar neighbours share one target grid, nothing else merges,
every target lies on its own polygon, and the planner needs fewer views than the paper's."""

from dataclasses import asdict

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from sgpg.errors import InputError
from sgpg.geometry.camera import get_camera
from sgpg.planners.facades import ShareConfig, centred_grid, facade_samples, facades
from sgpg.primitives.extract import PolygonPrimitive
from sgpg.primitives.sampling import edge_grid

CAM = get_camera("p4rtk_sim")


def _wall(pid: int, x0: float, width: float, height: float, yaw_deg: float = 0.0, offset: float = 0.0,
          start=(0.0, 0.0)) -> PolygonPrimitive:
    """A vertical wall facing -y when yaw is 0 (turned by yaw about z through `start`), from x0 to
    x0 + width along its u axis, `offset` metres in front of its plane through `start`."""
    a = np.radians(yaw_deg)
    u = np.array([np.cos(a), np.sin(a), 0.0])
    normal = np.array([np.sin(a), -np.cos(a), 0.0])
    v = np.cross(normal, u)
    origin = np.array([start[0], start[1], 0.0]) + offset * normal
    return PolygonPrimitive(pid, pid, box(x0, 0.0, x0 + width, height), origin, u, v, normal)


def test_coplanar_neighbours_share_a_facade_and_other_polygons_do_not():
    a, b = _wall(0, 0.0, 12.0, 8.0), _wall(1, 12.0, 6.0, 8.0)               # one facade split in two
    far = _wall(2, 26.0, 6.0, 8.0)                                         # same plane, 8 m away
    step = _wall(3, 18.0, 5.0, 8.0, offset=3.0)                            # a 3 m set-back, adjacent
    turned = _wall(4, 0.0, 5.0, 8.0, yaw_deg=30.0, start=(18.0, 0.0))           # meets b at 30 deg
    groups = facades([a, b, far, step, turned], ShareConfig())
    members = sorted(sorted(p.id for p in f.members) for f in groups)
    assert members == [[0, 1], [2], [3], [4]]
    wide = facades([a, b, far], ShareConfig(max_gap_m=9.0))
    assert [sorted(p.id for p in f.members) for f in wide] == [[0, 1, 2]]


def test_a_curved_surface_does_not_chain_into_one_facade():
    # facets turning 6 deg each: neighbours are within 10 deg, the chain is not
    facets, xy = [], np.zeros(2)
    for i in range(8):
        facets.append(_wall(i, 0.0, 4.0, 8.0, yaw_deg=6.0 * i, start=tuple(xy)))
        xy = xy + 4.0 * facets[-1].u[:2]
    groups = facades(facets, ShareConfig(max_angle_deg=10.0, max_offset_m=10.0))
    for f in groups:
        cos = [float(m.normal @ f.seed.normal) for m in f.members]
        assert min(cos) >= np.cos(np.radians(10.0)) - 1e-12
    assert 1 < len(groups) < len(facets)
    assert sorted(p.id for f in groups for p in f.members) == list(range(8))


def test_a_facade_grid_needs_fewer_targets_and_each_lies_on_its_polygon():
    su, sv = 9.4, 7.0
    a, b = _wall(0, 0.0, 11.0, 6.0), _wall(1, 0.0, 11.0, 6.0, yaw_deg=4.0, start=(11.0, 0.0))
    per_polygon = sum(len(edge_grid(0, 11.0, su)) * len(edge_grid(0, 6.0, sv)) for _ in (a, b))
    [f] = facades([a, b], ShareConfig())
    parts, target = facade_samples(f, su, sv)
    assert target.all() and len(target) < per_polygon                      # 4 columns instead of 2 x 3
    for (pos, nor, area, pid, _), m in zip(parts, f.members):
        assert np.allclose((pos - m.origin) @ m.normal, 0.0, atol=1e-9)     # on the member's own plane
        uv = np.c_[(pos - m.origin) @ m.u, (pos - m.origin) @ m.v]
        assert shapely.intersects_xy(m.polygon.buffer(1e-6), uv[:, 0], uv[:, 1]).all()
        assert np.allclose(nor, m.normal) and np.isclose(area.sum(), m.area)


def test_a_member_without_a_grid_point_gets_a_sample_only_point():
    big, small = _wall(0, 0.0, 20.0, 6.0), _wall(1, 20.0, 1.0, 6.0)
    [f] = facades([big, small], ShareConfig())
    parts, target = facade_samples(f, 9.4, 7.0, centred_grid)
    ids = np.concatenate([p[3] for p in parts])
    assert (ids[~target] == 1).all() and (~target).sum() == 1


def test_centred_grid_covers_with_the_fewest_points():
    for lo, hi, step in [(0, 10, 3), (0, 2, 5), (1, 9.4, 9.4), (0, 9.41, 9.4)]:
        g = centred_grid(lo, hi, step)
        assert len(g) == max(1, int(np.ceil((hi - lo) / step - 1e-9)))
        assert g[0] - lo <= step / 2 + 1e-9 and hi - g[-1] <= step / 2 + 1e-9
        assert np.all(np.diff(g) <= step + 1e-9)


@pytest.mark.parametrize("kw", [{"max_angle_deg": 50.0}, {"max_angle_deg": -1.0}, {"max_offset_m": -0.1},
                                {"max_gap_m": 11.0}, {"grid": "hex"}, {"links": 3}, {"links": 0}, {"lam": 0.0},
                                {"lam": 1.5}, {"level_partners": 5}, {"level_partners": -1}, {"level_deg": 0.0},
                                {"level_deg": 91.0}])
def test_bad_share_settings_are_input_errors(kw):
    with pytest.raises(InputError):
        ShareConfig(**kw)


def test_a_bad_share_setting_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys):
    from eval.cli import main

    rc = main(["-q", "plan", "--scene", "mini", "--planner", "sgpg-share", "--set",
               "plan.planner.share.max_angle_deg=90", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err == ["sgpg: error: share max_angle_deg must be in [0, 45], got 90.0"]


def test_sgpg_share_plans_fewer_views_than_sgpg_and_is_deterministic(mini_scene):
    from sgpg.plan.planner import PlanConfig, plan
    from sgpg.primitives.candidates import GeometryConfig

    geo = GeometryConfig(0.05, 0.53, 0.53)
    paper = plan(mini_scene, PlanConfig(geo, planner="sgpg"))
    share = plan(mini_scene, PlanConfig(geo, planner="sgpg-share"))
    again = plan(mini_scene, PlanConfig(geo, planner="sgpg-share"))
    assert share.metrics["n_viewpoints"] < 0.7 * paper.metrics["n_viewpoints"]
    assert share.metrics["reconstructable_fraction"] >= paper.metrics["reconstructable_fraction"] - 0.05
    assert share.plan["diagnostics"]["share"]["facades"] < share.plan["diagnostics"]["share"]["polygons"]
    np.testing.assert_array_equal(share.viewpoints.position, again.viewpoints.position)
    assert share.plan["config"]["share"] == asdict(ShareConfig())
    partners = share.plan["diagnostics"]["share"]["partners"]
    assert partners["added"] >= partners["lonely"] > partners["still_short"]
    bridges = share.plan["diagnostics"]["share"]["bridges"]       # a kept pass leaves fewer pieces than it found
    assert bridges["added"] > 0 and bridges["pieces_left"] < bridges["pieces_found"]


def test_a_turned_partner_keeps_its_distance_and_moves_along_the_image_width():
    from sgpg.geometry.orientation import yaw_pitch_of
    from sgpg.planners.partners import turned as turn
    from sgpg.primitives.viewpoints import Viewpoints

    targets = np.array([[0.0, 0.0, 5.0], [10.0, 3.0, 0.0], [2.0, -4.0, 1.0]])
    positions = targets + np.array([[0.0, -30.0, 0.0], [0.0, 0.0, 40.0], [20.0, 10.0, 25.0]])   # level, nadir, oblique
    yaw, pitch = yaw_pitch_of(targets - positions, nadir_yaw=np.radians(30.0))
    n = len(targets)
    vp = Viewpoints(positions, yaw, pitch, targets, np.tile([0.0, 0.0, 1.0], (n, 1)), np.zeros(n, int),
                    np.zeros(n, int), np.arange(n), np.zeros(n, bool))
    turned = turn(vp, 12.0)
    r0, r1 = positions - targets, turned - targets
    np.testing.assert_allclose(np.linalg.norm(r1, axis=1), np.linalg.norm(r0, axis=1))
    cos = np.einsum("ij,ij->i", r0, r1) / np.linalg.norm(r0, axis=1) ** 2
    np.testing.assert_allclose(np.degrees(np.arccos(cos)), 12.0, atol=1e-9)
    right = np.c_[np.cos(yaw), -np.sin(yaw), np.zeros(n)]
    base = turned - positions
    assert (np.abs(np.einsum("ij,ij->i", base, right)) / np.linalg.norm(base, axis=1) > 0.99).all()


def test_target_partners_count_views_within_the_pair_rules():
    from sgpg.geometry.orientation import yaw_pitch_of
    from sgpg.planners.partners import target_partners
    from sgpg.planners.reverse_pass import PruneConfig
    from sgpg.planners.selection import cam_rotations
    from sgpg.primitives.viewpoints import Viewpoints
    from sgpg.reconstructability.heuristic import HeuristicConfig, visibility

    target = np.array([[0.0, 0.0, 0.0]])
    d = 30.0
    angles = np.radians([0.0, 10.0, -10.0, 2.0, 50.0])       # partners of view 0: 10 and -10 (2 too close, 50 too far)
    positions = np.c_[d * np.sin(angles), np.zeros(5), d * np.cos(angles)]
    positions = np.r_[positions, [[6.0, 0.0, 10.0]]]          # parallax 31 deg, but 96% of the baseline along the axis
    yaw, pitch = yaw_pitch_of(-positions, nadir_yaw=0.0)
    vp = Viewpoints(positions, yaw, pitch, np.repeat(target, 6, axis=0), np.tile([0.0, 0.0, 1.0], (6, 1)),
                    np.zeros(6, int), np.zeros(6, int), np.zeros(6, int), np.zeros(6, bool))
    t = visibility(target, np.array([[0.0, 0.0, 1.0]]), positions, cam_rotations(vp), CAM, 100.0, HeuristicConfig())
    count = target_partners(t, vp, PruneConfig(max_forward=0.4))
    assert count[0] == 2 and count[4] == 0
    assert target_partners(t, vp, PruneConfig())[0] == 3


def test_the_match_graph_links_views_of_one_surface_and_not_a_level_view_with_a_nadir_one():
    from sgpg.geometry.orientation import direction, yaw_pitch_of
    from sgpg.planners.selection import cam_rotations
    from sgpg.primitives.viewpoints import Viewpoints
    from sgpg.reconstructability.heuristic import HeuristicConfig, visibility
    from sgpg.reconstructability.viewgraph import match_graph

    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-10, 10, 2000), rng.uniform(-10, 10, 2000), np.zeros(2000)]
    pts = np.r_[pts, np.c_[rng.uniform(-10, 10, 2000), np.full(2000, -10.0), rng.uniform(0, 10, 2000)]]
    nor = np.r_[np.tile([0.0, 0.0, 1.0], (2000, 1)), np.tile([0.0, -1.0, 0.0], (2000, 1))]
    positions = np.array([[0.0, 0.0, 30.0], [6.0, 0.0, 30.0], [0.0, -40.0, 5.0], [5.0, -40.0, 5.0]])
    targets = np.array([[0.0, 0.0, 0.0], [6.0, 0.0, 0.0], [0.0, -10.0, 5.0], [5.0, -10.0, 5.0]])
    yaw, pitch = yaw_pitch_of(targets - positions, nadir_yaw=0.0)
    vp = Viewpoints(positions, yaw, pitch, targets, np.zeros((4, 3)), np.zeros(4, int), np.zeros(4, int),
                    np.zeros(4, int), np.zeros(4, bool))
    t = visibility(pts, nor, positions, cam_rotations(vp), CAM, 100.0, HeuristicConfig())
    g = match_graph(t, np.ones(len(pts)), direction(yaw, pitch), 0.3, 30.0).toarray()
    assert g[0, 1] and g[1, 0] and g[2, 3] and g[3, 2]
    assert not g[0, 2] and not g[2, 0] and not g[1, 3]


def test_the_partner_matrix_applies_the_pair_rules_of_target_partners():
    from sgpg.geometry.orientation import yaw_pitch_of
    from sgpg.planners.partners import partner_matrix, target_partners
    from sgpg.planners.reverse_pass import PruneConfig
    from sgpg.planners.selection import cam_rotations
    from sgpg.primitives.viewpoints import Viewpoints
    from sgpg.reconstructability.heuristic import HeuristicConfig, visibility

    target, d = np.array([[0.0, 0.0, 0.0]]), 30.0
    angles = np.radians([0.0, 10.0, -10.0, 2.0, 50.0])
    positions = np.r_[np.c_[d * np.sin(angles), np.zeros(5), d * np.cos(angles)], [[6.0, 0.0, 10.0]]]
    yaw, pitch = yaw_pitch_of(-positions, nadir_yaw=0.0)
    n = len(positions)
    vp = Viewpoints(positions, yaw, pitch, np.repeat(target, n, axis=0), np.tile([0.0, 0.0, 1.0], (n, 1)),
                    np.zeros(n, int), np.zeros(n, int), np.zeros(n, int), np.zeros(n, bool))
    t = visibility(target, np.array([[0.0, 0.0, 1.0]]), positions, cam_rotations(vp), CAM, 100.0, HeuristicConfig())
    rules = PruneConfig(max_forward=0.4)
    m = partner_matrix(t, vp, vp.subset(np.arange(n) == 0), rules)
    assert m[:, 0].tolist() == [False, True, True, False, False, False]      # view 0 is not its own partner: 0 deg
    assert m[:, 0].sum() == target_partners(t, vp, rules)[0]


def test_shared_partners_give_every_lonely_view_its_partners_with_fewer_views(mini_scene):
    from sgpg.plan.planner import PlanConfig, plan
    from sgpg.primitives.candidates import GeometryConfig

    geo = GeometryConfig(0.05, 0.53, 0.53)
    own = plan(mini_scene, PlanConfig(geo, planner="sgpg-share", share=ShareConfig(min_partners=3)))
    shared = plan(mini_scene, PlanConfig(geo, planner="sgpg-share",
                                         share=ShareConfig(min_partners=3, shared_partners=True)))
    a, b = own.plan["diagnostics"]["share"]["partners"], shared.plan["diagnostics"]["share"]["partners"]
    assert a["lonely"] == b["lonely"] > 0
    assert b["added"] < a["added"] and b["still_short"] <= a["still_short"]


def test_level_views_get_the_partners_they_want_and_the_others_keep_min_partners(mini_scene):
    import sgpg.planners.share as share_planner
    from sgpg.plan.planner import PlanConfig, plan
    from sgpg.planners.partners import target_partners, wanted_partners
    from sgpg.primitives.candidates import GeometryConfig

    seen = {}
    real = share_planner.with_partners

    def spy(geo, cfg, s, vp, visibility_of, diag, key="partners"):
        out = real(geo, cfg, s, vp, visibility_of, diag, key)
        seen.update(before=vp, after=out, vis=visibility_of, cfg=cfg)
        return out

    geo = GeometryConfig(0.05, 0.53, 0.53)
    base = plan(mini_scene, PlanConfig(geo, planner="sgpg-share", share=ShareConfig(level_partners=0)))
    share_planner.with_partners = spy
    try:
        lvl = plan(mini_scene, PlanConfig(geo, planner="sgpg-share", share=ShareConfig(level_partners=3)))
    finally:
        share_planner.with_partners = real
    want = wanted_partners(seen["before"], seen["cfg"].share)
    level = np.abs(np.degrees(seen["before"].pitch)) < 20.0
    assert (want[level] == 3).all() and (want[~level] == 2).all() and level.any() and (~level).any()
    after = seen["after"]
    have = target_partners(seen["vis"](after), after, seen["cfg"].prune)[:len(seen["before"])]
    short = lvl.plan["diagnostics"]["share"]["partners"]["still_short"]
    assert (have >= want).sum() >= len(want) - short        # every view has what it wants, but the few still short
    assert lvl.metrics["n_viewpoints"] > base.metrics["n_viewpoints"]


def test_a_piece_one_link_holds_is_apart_when_two_links_are_asked():
    from scipy import sparse

    from sgpg.reconstructability.viewgraph import pieces

    # two triangles of views and a tail of one view, each joined to the rest by a single link
    edges = [(0, 1), (1, 2), (0, 2), (3, 4), (4, 5), (3, 5), (2, 3), (5, 6)]
    a, b = np.array(edges).T
    g = sparse.csr_matrix((np.ones(2 * len(edges), bool), (np.r_[a, b], np.r_[b, a])), shape=(7, 7))
    n1, l1 = pieces(g, 1)
    n2, l2 = pieces(g, 2)
    assert n1 == 1 and (l1 == 0).all()
    assert n2 == 3 and len(set(l2[:3])) == 1 and len(set(l2[3:6])) == 1 and len({l2[0], l2[3], l2[6]}) == 3
    cycle = sparse.csr_matrix(g + sparse.csr_matrix((np.ones(2, bool), ([0, 4], [4, 0])), shape=(7, 7)))
    assert pieces(cycle, 2)[0] == 2                   # a second link between the triangles joins them; the tail stays


def test_bridges_join_the_largest_piece_to_the_others_most_links_first_and_stop_when_joined():
    from scipy import sparse

    from sgpg.planners.partners import _bridges

    # views: a triangle {0, 1, 2}, a pair {3, 4}, a lone view 5; candidates 6..9: c0 sees the triangle
    # only, c1 the triangle and view 3, c2 two of each (the most links), c3 the pair and view 5
    edges = [(0, 1), (1, 2), (0, 2), (3, 4), (6, 0), (6, 1), (7, 0), (7, 3), (8, 0), (8, 1), (8, 3), (8, 4),
             (9, 3), (9, 5)]

    def graph(edges):
        a, b = np.array(edges).T
        return sparse.csr_matrix((np.ones(2 * len(edges), bool), (np.r_[a, b], np.r_[b, a])), shape=(10, 10))

    assert _bridges(graph(edges), 6, links=1, rounds=10) == [2, 3]   # c3 only counts once the pair is joined
    assert _bridges(graph(edges), 6, links=1, rounds=1) == [2]
    assert _bridges(graph(edges[:-1]), 6, links=1, rounds=10) == [2]  # nothing reaches view 5: stop, no c1


def test_side_by_side_numbers_the_second_table_after_the_first():
    from sgpg.planners.partners import side_by_side
    from sgpg.reconstructability.heuristic import ViewTable

    def table(view):
        view = np.array(view)
        return ViewTable(view, np.zeros((*view.shape, 3)), np.ones(view.shape), np.ones(view.shape))

    t = side_by_side(table([[0, 1], [2, -1]]), table([[1, -1], [-1, -1]]), 3)
    assert t.view.tolist() == [[0, 1, 4, -1], [2, -1, -1, -1]] and t.dirs.shape == (2, 4, 3)


def test_views_cut_from_one_set_keep_each_unplaceable_id_once():
    from sgpg.primitives.viewpoints import Viewpoints

    n = 4
    vp = Viewpoints(np.zeros((n, 3)), np.zeros(n), np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n, int),
                    np.zeros(n, int), np.arange(n), np.zeros(n, bool), unplaceable=np.array([3, 7]))
    grown = vp
    for _ in range(30):                      # the bridging rounds: concat of the set and a part of it
        grown = Viewpoints.concat([grown, grown.subset(np.arange(len(grown)) < 1)])
    assert grown.unplaceable.tolist() == [3, 7] and len(grown) == n + 30
