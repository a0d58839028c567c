import numpy as np
import pytest

from sgpg.geometry.camera import Camera, get_camera
from sgpg.geometry.orientation import world_from_cam
from sgpg.reconstructability.heuristic import (
    HeuristicConfig,
    h_gain_of_view,
    h_values,
    pair_terms,
    visibility,
    visibility_grown,
)
from sgpg.reconstructability.overlap import (
    line_model_h,
    line_reconstructable_range,
    optimal_overlap,
    polygon_model_h,
)

CFG = HeuristicConfig()


def _views_around(s, dirs, d):
    pos = s + d * dirs
    yaw = np.arctan2(-dirs[:, 0], -dirs[:, 1])
    pitch = np.arctan2(-dirs[:, 2], np.hypot(dirs[:, 0], dirs[:, 1]))
    return pos, np.transpose(world_from_cam(yaw, pitch), (0, 2, 1))


def test_statement_1_three_rays_at_15_degrees_give_ht():
    # three rays with 15 deg between every pair, at the nominal distance (dmax = 2 d)
    beta = np.arcsin(np.sin(np.radians(7.5)) / np.sin(np.radians(60)))
    az = np.array([0, 2 * np.pi / 3, 4 * np.pi / 3])
    dirs = np.c_[np.sin(beta) * np.cos(az), np.sin(beta) * np.sin(az), np.full(3, np.cos(beta))]
    cam = get_camera("p4rtk_sim")
    d = cam.distance_for_gsd(0.02)
    pos, R = _views_around(np.zeros(3), dirs, d)
    table = visibility(np.zeros((1, 3)), np.array([[0, 0, 1.0]]), pos, R, cam, 2 * d, CFG)
    assert table.counts()[0] == 3
    H = h_values(table, 2 * d, CFG)[0]
    assert H == pytest.approx(1.30, abs=0.01)
    # pairwise parallax is 15 deg
    assert np.degrees(np.arccos(dirs[0] @ dirs[1])) == pytest.approx(15.0)


def test_pair_terms_shape_of_the_heuristic():
    # triangulation grows, matchability falls with parallax; the distance term halves at d = dmax / 2
    small, mid, large = (pair_terms(np.cos(np.radians(a)), 50.0, 1.0, 100.0, CFG) for a in (3, 20, 70))
    assert small < mid and large < mid
    assert pair_terms(np.cos(np.radians(20)), 100.0, 1.0, 100.0, CFG) == 0.0


def test_statement_2_p4rtk_optimal_overlap_is_50_percent():
    r = optimal_overlap(get_camera("p4rtk"))
    assert r.feasible and (r.forward, r.side) == (0.50, 0.50)
    assert r.h_min >= CFG.ht
    # one percent less and the centre of S loses coverage
    assert polygon_model_h(get_camera("p4rtk"), 0.49, 0.49).min() < CFG.ht


@pytest.mark.parametrize("fov", [30, 35, 40, 45, 50, 55])
@pytest.mark.parametrize("aspect", [4 / 3, 3 / 2])
def test_statement_3_fig7_h_above_2_for_fov_30_to_55(fov, aspect):
    w = 1000
    fx = w / 2 / np.tan(np.radians(fov) / 2)
    h = round(w / aspect)
    H = polygon_model_h(Camera(w, h, fx, fx, w / 2, h / 2), 0.5, 0.5)
    assert H.mean() > 2.0
    assert H.min() >= CFG.ht


def test_wider_fov_needs_more_than_50_percent():
    # the paper: for wider FOV 50% may not guarantee reconstructability ([20]'s 79 deg camera)
    r = optimal_overlap(get_camera("smith2018"))
    assert r.feasible and max(r.forward, r.side) > 0.50


def test_overlap_model_monotone():
    cam = get_camera("p4rtk_sim")
    mins = [polygon_model_h(cam, o, o, n_grid=32).min() for o in (0.45, 0.5, 0.56, 0.6, 0.66)]
    means = [polygon_model_h(cam, o, o, n_grid=32).mean() for o in (0.45, 0.5, 0.56, 0.6, 0.66)]
    assert all(a <= b + 1e-9 for a, b in zip(mins, mins[1:]))
    assert all(a < b for a, b in zip(means, means[1:]))


def test_line_model_range():
    cam = get_camera("p4rtk")
    lo, hi = line_reconstructable_range(cam, 0.5, 0.5)
    # consistent with the paper's (75, 270) on [90, 270]; see sgpg.reconstructability.overlap for the differences
    assert 75 <= lo <= 95 and hi >= 270
    assert line_model_h(cam, 180, 0.5, 0.5).min() >= CFG.ht
    assert line_model_h(cam, 60, 0.5, 0.5).min() < CFG.ht


def test_incremental_update_matches_full_recompute():
    rng = np.random.default_rng(0)
    cam = get_camera("p4rtk_sim")
    d = cam.distance_for_gsd(0.02)
    pts = np.c_[rng.uniform(-5, 5, (50, 2)), np.zeros(50)]
    nor = np.tile([0, 0, 1.0], (50, 1))
    dirs = rng.normal(size=(8, 3)) * [0.3, 0.3, 0] + [0, 0, 1]
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    pos, R = _views_around(np.zeros(3), dirs, d)
    full = visibility(pts, nor, pos, R, cam, 2 * d, CFG)
    first = visibility(pts, nor, pos[:7], R[:7], cam, 2 * d, CFG)
    last = visibility(pts, nor, pos[7:], R[7:], cam, 2 * d, CFG)
    rows = np.flatnonzero(last.valid[:, 0])
    gain = h_gain_of_view(first, rows, last.dirs[rows, 0], last.dist[rows, 0], last.cosn[rows, 0], 2 * d, CFG)
    H = h_values(first, 2 * d, CFG)
    H[rows] += gain
    np.testing.assert_allclose(H, h_values(full, 2 * d, CFG), atol=1e-9)


@pytest.mark.parametrize("n_old", [30, 5])
def test_grown_visibility_equals_the_table_of_all_views(n_old):
    # a site wider than dmax: the new views change only the rows near them; with fewer than 3 K old
    # views (n_old 5, K 4) the table is computed afresh
    rng = np.random.default_rng(3)
    cam = get_camera("p4rtk_sim")
    d = cam.distance_for_gsd(0.02)
    cfg = HeuristicConfig(max_views_per_sample=4)
    pts = np.c_[rng.uniform(-300, 300, (400, 2)), np.zeros(400)]
    nor = np.tile([0, 0, 1.0], (400, 1))
    dirs = rng.normal(size=(36, 3)) * [0.3, 0.3, 0] + [0, 0, 1]
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    pos, R = _views_around(np.zeros(3), dirs, d)
    pos = pos + np.c_[rng.uniform(-300, 300, (36, 2)), np.zeros(36)]
    old = visibility(pts, nor, pos[:n_old], R[:n_old], cam, 2 * d, cfg)
    grown = visibility_grown(old, n_old, pts, nor, pos, R, cam, 2 * d, cfg)
    full = visibility(pts, nor, pos, R, cam, 2 * d, cfg)
    for a, b in ((grown.view, full.view), (grown.dirs, full.dirs), (grown.dist, full.dist), (grown.cosn, full.cosn)):
        np.testing.assert_array_equal(a, b)
    changed = (old.view != full.view).any(axis=1)
    assert 0 < changed.sum() < len(pts)           # the new views matter, and not everywhere
    assert visibility_grown(old, n_old, pts, nor, pos[:n_old], R[:n_old], cam, 2 * d, cfg) is old


def test_h_values_allow_holes_and_match_the_full_square():
    """Tables with invalid slots between valid ones (line_model_h marks occluded views -1 in place)
    give the same H as packed tables, and the same as the plain sum over all pairs i < j."""
    from sgpg.reconstructability.heuristic import ViewTable, pair_terms

    rng = np.random.default_rng(3)
    n, K = 700, 12
    valid = rng.random((n, K)) < 0.5
    dirs = rng.normal(size=(n, K, 3)) * [0.4, 0.4, 0] + [0, 0, 1]
    dirs /= np.linalg.norm(dirs, axis=2, keepdims=True)
    dist, cosn = rng.uniform(5, 60, (n, K)), rng.uniform(0.2, 1, (n, K))
    t = ViewTable(np.where(valid, 1, -1), dirs, dist, cosn)
    c = pair_terms(np.einsum("nkd,nld->nkl", dirs, dirs), np.maximum(dist[:, :, None], dist[:, None, :]),
                   np.minimum(cosn[:, :, None], cosn[:, None, :]), 100.0, CFG)
    mask = valid[:, :, None] & valid[:, None, :] & np.triu(np.ones((K, K), bool), 1)
    np.testing.assert_allclose(h_values(t, 100.0, CFG), (c * mask).sum(axis=(1, 2)), atol=1e-12)
    assert (valid.sum(1) >= 2).any() and not np.array_equal(valid, np.sort(valid, axis=1)[:, ::-1])


def _selection_case(seed: int, n_candidates: int):
    """A 16 x 16 m ground of 300 samples, 3 initial views and n_candidates candidate views at 2 cm."""
    rng = np.random.default_rng(seed)
    cam = get_camera("p4rtk_sim")
    d = cam.distance_for_gsd(0.02)
    pts = np.c_[rng.uniform(-8, 8, (300, 2)), np.zeros(300)]
    nor = np.tile([0, 0, 1.0], (300, 1))
    areas = rng.uniform(0.5, 2.0, 300)

    def views(k, spread):
        dirs = rng.normal(size=(k, 3)) * [spread, spread, 0] + [0, 0, 1]
        return _views_around(rng.uniform(-6, 6, 3) * [1, 1, 0], dirs / np.linalg.norm(dirs, axis=1, keepdims=True), d)

    p0, R0 = views(3, 0.2)
    return cam, d, pts, nor, areas, (p0, R0), views(n_candidates, 0.6)


def test_submodular_incremental_eh_picks_what_full_recomputation_picks():
    """select() keeps EH up to date incrementally; a plain greedy that recomputes EH and H from
    scratch after every pick chooses the same views in the same order."""
    from sgpg.reconstructability.submodular import SubmodularConfig, gain, select

    cam, d, pts, nor, areas, (p0, R0), (pc, Rc) = _selection_case(5, 25)
    t1 = visibility(pts, nor, p0, R0, cam, 2 * d, CFG)
    tc = visibility(pts, nor, pc, Rc, cam, 2 * d, CFG)
    H0 = h_values(t1, 2 * d, CFG)
    log, H = select(H0, areas, t1, tc, len(pc), 2 * d, CFG, SubmodularConfig(lam=1.0, patience=1000))
    assert len(log.selected) >= 3
    unrecon0 = H0 < CFG.ht
    chosen: list[int] = []
    for _ in range(len(log.selected)):
        sel = np.r_[np.arange(3), 3 + np.array(chosen, int)]
        Href = h_values(visibility(pts, nor, np.vstack([p0, pc])[sel], np.vstack([R0, Rc])[sel], cam, 2 * d, CFG),
                        2 * d, CFG)
        w = gain(Href, CFG) * areas * unrecon0
        eh = np.array([w[(tc.view == c).any(axis=1)].sum() for c in range(len(pc))])
        eh[chosen] = -np.inf
        chosen.append(int(np.argmax(eh)))
    assert log.selected == chosen


def test_submodular_stop_rule_does_not_keep_the_idle_views_it_fired_on():
    """When the last `patience` views raised H by less than the threshold on average, the trailing
    views that each added less than it are taken back: the plan does not fly them, and H is what
    the kept views give."""
    from sgpg.reconstructability.submodular import SubmodularConfig, select

    cam, d, pts, nor, areas, (p0, R0), (pc, Rc) = _selection_case(7, 60)
    t1, tc = visibility(pts, nor, p0, R0, cam, 2 * d, CFG), visibility(pts, nor, pc, Rc, cam, 2 * d, CFG)
    H0 = h_values(t1, 2 * d, CFG)
    free, _ = select(H0, areas, t1, tc, len(pc), 2 * d, CFG, SubmodularConfig(lam=1.0, patience=1000))
    assert np.mean(free.delta_h[:3]) < 40 <= free.delta_h[1] and free.delta_h[2] < 40     # the case below
    log, H = select(H0, areas, t1, tc, len(pc), 2 * d, CFG, SubmodularConfig(lam=1.0, patience=3, min_mean_delta_h=40))
    assert log.stop_reason.startswith("the last 3 views") and log.dropped_idle == 1
    assert log.selected == free.selected[:2] and log.delta_h[-1] >= 40
    _, H_two = select(H0, areas, t1, tc, len(pc), 2 * d, CFG, SubmodularConfig(lam=1.0, patience=1000, max_views=2))
    np.testing.assert_allclose(H, H_two, atol=1e-9)          # H as if the third view had never been added
