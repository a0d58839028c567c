import numpy as np
import pytest
import trimesh
from shapely.geometry import box as sbox

from scenes import geometry as geo
from sgpg.constants import AIR_DENSITY, GRAVITY
from sgpg.route.energy import UAVParams, leg_cost, path_cost
from sgpg.route.solver import RouteConfig, nearest_free, solve_route
from sgpg.site.sdsm import build_sdsm


def test_straight_leg_by_hand():
    uav = UAVParams(mass_kg=7.1, rotor_area_m2=0.894, frontal_area_m2=0.2, drag_coefficient=1.0,
                    cruise_speed_ms=5.0, settle_s=1.5, shoot_s=0.5)
    W = 7.1 * GRAVITY
    p_lift = W ** 1.5 / np.sqrt(2 * AIR_DENSITY * 0.894)      # ideal induced power
    p_drag = 0.5 * 1.0 * 0.2 * AIR_DENSITY * 5.0 ** 3
    assert p_lift == pytest.approx(392.6, abs=0.1)      # 69.63 N ** 1.5 / 1.480
    assert p_drag == pytest.approx(15.31, abs=0.01)
    # 100 m at 5 m/s = 20 s moving, then a 90 deg turn (3 s at 30 deg/s) plus 1.5 s settle and 0.5 s shot
    e, t = leg_cost(100.0, 90.0, 0.0, uav)
    assert t == pytest.approx(20 + 3 + 2)
    assert e == pytest.approx((p_lift + p_drag) * 20 + p_lift * 5)
    # the gimbal tilts after the turn, not during it (as every client runs a stop): 30 deg at 60 deg/s adds 0.5 s
    assert leg_cost(100.0, 90.0, -30.0, uav)[1] == pytest.approx(20 + 3 + 0.5 + 2)
    pc = path_cost(np.array([[0, 0, 10.0], [100, 0, 10.0]]), np.array([0.0, 90.0]), np.array([0.0, 0.0]),
                   np.array([True, True]), uav)
    assert pc.length_m == pytest.approx(100.0)
    # the first stop is sized for a half turn (6 s), the second turns 90 deg from it
    assert pc.energy_j == pytest.approx(p_lift * (20 + 8 + 5) + p_drag * 20)


def _wall_world():
    wall = geo.prism(sbox(-2, -30, 2, 30), 0, 25.0, bottom=True)
    ground = geo.cap(sbox(-60, -60, 60, 60).difference(sbox(-2, -30, 2, 30)), 0.0)
    return build_sdsm(trimesh.util.concatenate([wall, ground]), ground_z=0.0)


def test_route_never_passes_a_blocked_leg():
    sdsm = _wall_world()
    rng = np.random.default_rng(1)
    xs = np.r_[rng.uniform(-50, -8, 20), rng.uniform(8, 50, 20)]
    pos = np.c_[xs, rng.uniform(-25, 25, 40), rng.uniform(5, 15, 40)]
    pos = np.vstack([[-50.0, -50.0, 4.0], pos])
    n = len(pos)
    r = solve_route(pos, np.zeros(n), np.full(n, -30.0), sdsm, RouteConfig(iterations=10))
    assert sorted(r.order) == list(range(n))
    order = r.order + [r.order[0]]
    switches = detours = 0
    for k, (a, b) in enumerate(zip(order, order[1:])):
        pts = np.vstack([pos[a], r.legs[k], pos[b]])
        assert sdsm.segments_clear(pts[:-1], pts[1:]).all()
        if not sdsm.segments_clear(pos[a], pos[b])[0]:
            assert len(r.legs[k]) > 0    # a blocked straight leg always gets its climb-over
        detours += len(r.legs[k]) > 0
        switches += (pos[a, 0] < 0) != (pos[b, 0] < 0)
    # the tour goes to the far side of the wall and back (climbing over or round an end), and
    # with 40 nodes along the wall at least one of those crossings is a climb-over
    assert switches >= 2 and detours >= 1


def test_unreachable_leg_is_an_error():
    from sgpg.errors import PlanningError

    sdsm = _wall_world()
    pos = np.array([[-20.0, 0, 10], [20.0, 0, 10]])
    with pytest.raises(PlanningError, match="collision-free"):
        solve_route(pos, np.zeros(2), np.zeros(2), sdsm, RouteConfig(iterations=2, max_altitude_m=20.0))


@pytest.mark.slow
def test_aco_within_5_percent_of_ortools_on_200_nodes():
    rng = np.random.default_rng(7)
    pos = np.c_[rng.uniform(0, 400, (200, 2)), np.full(200, 30.0)]
    yaw = rng.choice([0.0, 90.0, 180.0, -90.0], 200)
    pitch = np.full(200, -45.0)
    cfg = RouteConfig(seed=3, ortools_seconds=8.0)
    aco = solve_route(pos, yaw, pitch, None, cfg, solver="aco")
    ort = solve_route(pos, yaw, pitch, None, cfg, solver="ortools")
    assert aco.cost_j <= 1.05 * ort.cost_j
    # and the ACO is deterministic for a seed
    assert solve_route(pos, yaw, pitch, None, cfg, solver="aco").order == aco.order


def test_segments_clear_in_batches_equals_one_by_one():
    """segments_clear sorts segments by length and checks them in memory-bounded batches; the answer
    is the same as checking each segment alone (long and short segments mixed: several batches)."""
    sdsm = _wall_world()
    rng = np.random.default_rng(4)
    a = np.c_[rng.uniform(-60, 60, (3000, 2)), rng.uniform(1, 30, 3000)]
    b = np.c_[rng.uniform(-60, 60, (3000, 2)), rng.uniform(1, 30, 3000)]
    b[::3] = a[::3] + rng.normal(size=(1000, 3))          # a third are short
    batched = sdsm.segments_clear(a, b)
    one = np.array([sdsm.segments_clear(a[i:i + 1], b[i:i + 1])[0] for i in range(len(a))])
    assert np.array_equal(batched, one) and batched.any() and (~batched).any()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_opt_ends_in_a_local_optimum_of_its_neighbour_lists(seed):
    """From a random tour (so that reversals wrap around the tour's end as well as not), 2-opt keeps
    the first node first, returns a permutation, never costs more, and leaves no improving move
    between a node, a tour neighbour and a node of its neighbour list."""
    from sgpg.route.solver import LegCosts, candidate_lists, tour_cost, two_opt

    rng = np.random.default_rng(seed)
    n = 120
    pos = np.c_[rng.uniform(0, 300, (n, 2)), np.full(n, 30.0)]
    costs = LegCosts(pos, np.zeros(n), np.zeros(n), None)
    nbr, _ = candidate_lists(costs, 8)
    start = [0] + rng.permutation(np.arange(1, n)).tolist()
    t = two_opt(start, costs, nbr)
    assert t[0] == 0 and sorted(t) == list(range(n))
    assert tour_cost(t, costs) < 0.6 * tour_cost(start, costs)
    succ = {a: b for a, b in zip(t, t[1:] + t[:1])}
    for a in range(n):
        b = succ[a]
        for c in nbr[a].tolist():
            d = succ[c]
            if c in (a, b) or d == a:
                continue
            assert costs(a, c) + costs(b, d) >= costs(a, b) + costs(c, d) - 1e-6


def test_nearest_free_skips_taken_nodes_and_picks_the_closest():
    rng = np.random.default_rng(3)
    pos = rng.uniform(-50, 50, (200, 3))
    taken = rng.random(200) < 0.7
    taken[17] = True
    j = nearest_free(pos, taken, 17)
    d = np.linalg.norm(pos - pos[17], axis=1)
    assert not taken[j]
    assert d[j] == d[~taken].min()


def test_a_battery_too_small_for_one_stop_is_refused_in_one_line():
    from sgpg.errors import InputError
    from sgpg.route.sorties import BatteryConfig, Tour, cut_sorties

    tour = Tour(np.zeros(3), 0.0, np.array([[10.0, 0, 10], [20.0, 0, 10]]), np.array([0.0, 180.0]),
                np.array([-30.0, -60.0]), tuple(np.zeros((0, 3)) for _ in range(3)))
    # a half turn (6 s at 30 deg/s), a 30 deg tilt (0.5 s at 60 deg/s), the 4.5 s settle and the 1 s hold
    with pytest.raises(InputError, match="longest photo stop: 12 s"):
        cut_sorties(tour, None, UAVParams(), BatteryConfig(capacity_wh=1.0), 120.0)
