"""A collision-free photographic route (section 3.3): TSP over the viewpoints with energy costs.

Nodes are the take-off point (node 0) and the viewpoints; the tour starts and ends at take-off.
The cost of a leg is its Eq. 6 energy (sgpg.route.energy). A leg that the SDSM finds blocked is replaced
by a climb-over connection: straight up, across at the lowest safe altitude over the line, straight
down (always clear in a 2.5D SDSM, since the column above a free point is free); if that exceeds the
altitude limit the leg costs infinity. Only the 20 nearest nodes of each node get exact costs (the
paper's k-proximity); other pairs are costed when a tour needs them.

Solvers: "aco", the paper's choice, an ant colony system (Dorigo & Gambardella 1997) with candidate
lists, all ants stepping at once as array operations, and 2-opt on the best tour (we write our own
because no maintained Python ACO package handles candidate lists and lazy costs; OR-Tools is the
well-kept reference and is offered as "ortools"); "nn", nearest neighbour + 2-opt, a baseline.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from sgpg.constants import MAX_ALTITUDE_M
from sgpg.errors import PlanningError
from sgpg.options import opt
from sgpg.route.energy import M300, UAVParams, angle_diff_deg, leg_cost
from sgpg.route.stops import stop_seconds
from sgpg.site.sdsm import SDSM

log = logging.getLogger(__name__)

INF = float("inf")


@dataclass(frozen=True)
class RouteConfig:
    solver: str = opt("aco", "route solver: aco (the paper's), ortools (reference), nn (nearest neighbour + 2-opt)",
                      choices=("aco", "ortools", "nn"))
    n_neighbours: int = opt(20, "candidate edges per node (nearest neighbours)")
    n_ants: int = opt(10, "ants per ACO iteration")
    iterations: int = opt(40, "most ACO iterations")
    ant_steps: int = opt(100_000, "ACO budget: iterations = clamp(ant_steps // n, min_iterations, iterations)")
    min_iterations: int = opt(5, "fewest ACO iterations")
    alpha: float = opt(1.0, "ACO pheromone exponent")
    beta: float = opt(3.0, "ACO heuristic (1 / cost) exponent")
    rho: float = opt(0.1, "ACO global evaporation")
    xi: float = opt(0.1, "ACO local evaporation")
    q0: float = opt(0.9, "ACO exploitation probability")
    seed: int = opt(0, "route seed (set from the plan's route seed)", derived=True)
    ortools_seconds: float = opt(10.0, "time limit of the OR-Tools solver, s")
    max_altitude_m: float = opt(MAX_ALTITUDE_M, "altitude limit of climb-over legs (set from the plan's)", derived=True)


def climb_over_points(sdsm: SDSM, a: np.ndarray, b: np.ndarray, max_altitude_m: float) -> np.ndarray | None:
    """Intermediate points [(a_xy, z), (b_xy, z)] of a climb-over connection a -> b, z the lowest
    altitude 0.5 m over the safety surface along the line (and not below either end), or None
    above the altitude limit."""
    n = max(2, int(np.ceil(np.linalg.norm(b[:2] - a[:2]) / (sdsm.cell_m / 2))) + 1)
    line = a[None, :2] + (b - a)[None, :2] * np.linspace(0, 1, n)[:, None]
    z = max(a[2], b[2], float(sdsm.surface(line).max()) + 0.5)
    if z - sdsm.ground_z > max_altitude_m:
        return None
    return np.array([[a[0], a[1], z], [b[0], b[1], z]])


class LegCosts:
    """Exact leg costs (energy J) between nodes, with climb-over detours for blocked legs, cached."""

    def __init__(self, pos: np.ndarray, yaw_deg: np.ndarray, pitch_deg: np.ndarray, sdsm: SDSM | None,
                 uav: UAVParams = M300, max_altitude_m: float = MAX_ALTITUDE_M):
        self.pos, self.yaw, self.pitch, self.sdsm, self.uav = pos, yaw_deg, pitch_deg, sdsm, uav
        self.max_alt = max_altitude_m
        self.cache: dict[tuple[int, int], float] = {}
        self.detours: dict[tuple[int, int], np.ndarray] = {}
        self._scalar = None

    def direct(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        length = np.linalg.norm(self.pos[i] - self.pos[j], axis=-1)
        e, _ = leg_cost(length, angle_diff_deg(self.yaw[i], self.yaw[j]), np.abs(self.pitch[i] - self.pitch[j]), self.uav)
        return e

    def climb_over(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        return climb_over_points(self.sdsm, a, b, self.max_alt)

    def exact(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """(k,) exact costs of the pairs (i, j); blocked pairs get a detour or inf."""
        i, j = np.atleast_1d(i), np.atleast_1d(j)
        out = self.direct(i, j)
        if self.sdsm is None or len(i) == 0:
            return out
        clear = self.sdsm.segments_clear(self.pos[i], self.pos[j])
        for k in np.flatnonzero(~clear).tolist():
            a, b = int(i[k]), int(j[k])
            key = (min(a, b), max(a, b))
            mid = self.climb_over(self.pos[key[0]], self.pos[key[1]])
            if mid is None:
                out[k] = INF
                continue
            self.detours[key] = mid
            pts = np.vstack([self.pos[key[0]], mid, self.pos[key[1]]])
            length = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
            e, _ = leg_cost(length, angle_diff_deg(self.yaw[a], self.yaw[b]), abs(self.pitch[a] - self.pitch[b]), self.uav)
            out[k] = e
        return out

    def prefetch(self, i: np.ndarray, j: np.ndarray) -> None:
        """Compute and cache the pairs (i, j) not cached yet in one vectorised call (one pair at a
        time costs ~0.1 ms of numpy overhead; this is what the 2-opt and ant tours ask for)."""
        lo, hi = np.minimum(i, j).tolist(), np.maximum(i, j).tolist()
        todo = sorted({(a, b) for a, b in zip(lo, hi) if a != b and (a, b) not in self.cache})
        if not todo:
            return
        arr = np.array(todo, dtype=np.int64)
        for key, v in zip(todo, self.exact(arr[:, 0], arr[:, 1]).tolist()):
            self.cache[key] = v

    def lower(self, a: int, b: int) -> float:
        """The exact cost if known, else the straight-leg cost, a lower bound (a detour only adds),
        in plain Python: the 2-opt asks this first and computes exact costs only for promising moves."""
        c = self.cache.get((a, b) if a < b else (b, a))
        if c is not None:
            return c
        if self._scalar is None:
            u = self.uav
            self._scalar = (self.pos.tolist(), self.yaw.tolist(), self.pitch.tolist(), (u.p_lift_w + u.p_drag_w) / u.cruise_speed_ms,
                            u.p_lift_w, u)
        pos, yaw, pitch, per_m, lift, u = self._scalar
        dy = abs(yaw[a] - yaw[b]) % 360.0
        hover = stop_seconds(min(dy, 360.0 - dy), pitch[a] - pitch[b], u)
        return per_m * math.dist(pos[a], pos[b]) + lift * hover

    def __call__(self, a: int, b: int) -> float:
        key = (a, b) if a < b else (b, a)
        c = self.cache.get(key)
        if c is None:
            c = float(self.exact(np.array([a]), np.array([b]))[0])
            self.cache[key] = c
        return c

    def via(self, a: int, b: int) -> np.ndarray:
        """Intermediate points of the leg a -> b in flight order ((0, 3) when direct)."""
        key = (a, b) if a < b else (b, a)
        self(a, b)
        mid = self.detours.get(key)
        if mid is None:
            return np.zeros((0, 3))
        return mid if a < b else mid[::-1]


def candidate_lists(costs: LegCosts, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, k) nearest neighbours by distance and their exact costs, sorted by cost."""
    n = len(costs.pos)
    k = min(k, n - 1)
    _, q = cKDTree(costs.pos).query(costs.pos, k=k + 1)
    # drop each node from its own list; with coincident nodes it need not come first
    not_self = q != np.arange(n)[:, None]
    not_self[not_self.sum(axis=1) > k, -1] = False
    nbr = q[not_self].reshape(n, k)
    rows = np.repeat(np.arange(n), k)
    c = costs.exact(rows, nbr.ravel()).reshape(n, k)
    for a, b, v in zip(rows.tolist(), nbr.ravel().tolist(), c.ravel().tolist()):
        costs.cache[(min(a, b), max(a, b))] = v
    order = np.argsort(c, axis=1, kind="stable")
    return np.take_along_axis(nbr, order, 1), np.take_along_axis(c, order, 1)


def tour_cost(tour: list[int], costs: LegCosts) -> float:
    return float(sum(costs(a, b) for a, b in zip(tour, tour[1:] + tour[:1])))


def two_opt(tour: list[int], costs: LegCosts, nbr: np.ndarray) -> list[int]:
    """2-opt with neighbour lists and don't-look bits on a closed tour; keeps tour[0] first.

    Only nodes next to a changed edge are looked at again (a queue of "active" nodes, Bentley 1992)
    instead of sweeping every node until a whole pass finds nothing; both tour neighbours of a node
    are tried, and a neighbour list (sorted by cost) is left as soon as the new edge would be no
    shorter than the removed one (an improving move always has such a side); each move reverses the
    shorter side of the cycle; a move is costed with straight legs first (a lower bound) and with
    collision-checked legs only if that could pay. Profiling town planning showed repeated full
    passes of the plain version as the planner's slowest part (bench/results/profile_before.txt).
    """
    n = len(tour)
    if n < 5:
        return list(tour)
    t = list(tour)
    nb = nbr.tolist()
    pos = [0] * n
    for k, v in enumerate(t):
        pos[v] = k
    queue = deque(t)
    queued = [True] * n
    arr = np.asarray(t)
    costs.prefetch(arr, np.roll(arr, -1))              # the tour's own edges, in one batch

    def reverse(lo: int, hi: int) -> None:          # reverse t[lo..hi] (cyclic positions, inclusive)
        lo, hi = lo % n, hi % n
        inner = (hi - lo) % n + 1
        if 2 * inner > n:
            lo, hi, inner = (hi + 1) % n, (lo - 1) % n, n - inner
        if inner < 2:
            return
        if lo <= hi:                                # one slice: reversed in C, positions in one pass
            seg = t[lo:hi + 1]
            seg.reverse()
            t[lo:hi + 1] = seg
            for k, v in enumerate(seg, lo):
                pos[v] = k
            return
        for s in range(inner // 2):
            x, y = (lo + s) % n, (hi - s) % n
            t[x], t[y] = t[y], t[x]
            pos[t[x]], pos[t[y]] = x, y

    def requeue(*nodes: int) -> None:
        for x in nodes:
            if not queued[x]:
                queued[x] = True
                queue.append(x)

    while queue:
        a = queue.popleft()
        queued[a] = False
        moved = False
        for step in (1, -1):                           # a's successor edge, then its predecessor edge
            i = pos[a]
            b = t[(i + step) % n]
            d_ab = costs(a, b)
            for c in nb[a]:                            # sorted by cost: stop once (a, c) is no shorter
                d_ac = costs(a, c)
                if d_ac >= d_ab:
                    break
                j = pos[c]
                d = t[(j + step) % n]
                if c == b or d == a:
                    continue
                d_cd, tol = costs(c, d), -1e-9 * max(d_ab, 1.0)
                if d_ac + costs.lower(b, d) - d_ab - d_cd >= tol:
                    continue                           # not even the straight leg b-d would pay
                if d_ac + costs(b, d) - d_ab - d_cd < tol:
                    # succ: a b ... c d -> a c ... b d;  pred: d c ... b a -> d b ... c a
                    reverse(i + 1, j) if step == 1 else reverse(j, i - 1)
                    requeue(a, b, c, d)
                    moved = True
                    break
            if moved:
                break
    k = t.index(tour[0])
    return t[k:] + t[:k]


def nearest_free(pos: np.ndarray, taken: np.ndarray, cur: int) -> int:
    """The node nearest to `cur` (straight-line distance) among those not `taken`."""
    free = np.flatnonzero(~taken)
    d = pos[free] - pos[cur]
    return int(free[np.argmin(np.einsum("ij,ij->i", d, d))])


def nearest_neighbour(costs: LegCosts, nbr: np.ndarray, start: int = 0) -> list[int]:
    n = len(costs.pos)
    seen = np.zeros(n, bool)
    tour, cur = [start], start
    seen[start] = True
    for _ in range(n - 1):
        cand = [c for c in nbr[cur].tolist() if not seen[c]]
        if cand:
            nxt = min(cand, key=lambda c: costs(cur, c))
        else:
            nxt = nearest_free(costs.pos, seen, cur)
        tour.append(nxt)
        seen[nxt] = True
        cur = nxt
    return tour


def _deposit(tau: np.ndarray, nbr: np.ndarray, a: np.ndarray, b: np.ndarray, add: float) -> None:
    """Add pheromone to the edges (a, b), both directions, where they are candidate edges."""
    for x, y in ((a, b), (b, a)):
        rows, cols = np.nonzero(nbr[x] == y[:, None])
        tau[x[rows], cols] += add


def aco(costs: LegCosts, nbr: np.ndarray, ncost: np.ndarray, cfg: RouteConfig) -> list[int]:
    """Ant colony system over candidate lists; returns the best closed tour (starting at node 0).

    Pheromone lives on the candidate edges only, an (n, k) array beside the neighbour lists (ants
    only choose among those; an ant whose list is used up takes the nearest free node), so memory is
    O(n k) instead of O(n^2): 1.8 GB at the 15,000 viewpoints of a 225,000 m^2 site otherwise.
    """
    n = len(costs.pos)
    rng = np.random.default_rng(cfg.seed)
    best = two_opt(nearest_neighbour(costs, nbr), costs, nbr)
    best_cost = tour_cost(best, costs)
    tau0 = 1.0 / (n * best_cost)
    tau = np.full(nbr.shape, tau0)
    eta = np.where(np.isfinite(ncost), 1.0 / np.maximum(ncost, 1e-9), 0.0) ** cfg.beta
    m = cfg.n_ants
    ants = np.arange(m)
    # Each ant step costs ~0.1 ms of numpy overhead, so 40 iterations over the 15,000 viewpoints of
    # a 225,000 m^2 site would take ~90 s; large instances get fewer iterations (deterministic, unlike
    # a time budget). Their tour quality comes mostly from the 2-opt: bench_route.py measures ACO
    # within about 1% of nearest neighbour + 2-opt on 100-2,000 nodes.
    iterations = int(np.clip(cfg.ant_steps // max(n, 1), cfg.min_iterations, cfg.iterations))
    for it in range(iterations):
        cur = rng.integers(0, n, m)
        visited = np.zeros((m, n), bool)
        visited[ants, cur] = True
        tours = np.empty((m, n), np.int64)
        tours[:, 0] = cur
        for step in range(1, n):
            cand = nbr[cur]                                       # (m, k)
            free = ~visited[ants[:, None], cand]
            score = (tau[cur] ** cfg.alpha) * eta[cur] * free
            has = score.sum(axis=1) > 0
            greedy = rng.random(m) < cfg.q0
            pick = np.where(greedy, score.argmax(axis=1), 0)
            rw = ~greedy & has
            if rw.any():
                p = score[rw] / score[rw].sum(axis=1, keepdims=True)
                pick[rw] = (p.cumsum(axis=1) < rng.random((rw.sum(), 1))).sum(axis=1).clip(0, cand.shape[1] - 1)
            nxt = cand[ants, pick]
            for a in np.flatnonzero(~has).tolist():                # candidate list exhausted: the nearest free
                nxt[a] = nearest_free(costs.pos, visited[a], int(cur[a]))
            # local update of the edges just taken, both directions (the reverse slot where it exists)
            fwd = ants[has]
            tau[cur[fwd], pick[fwd]] = (1 - cfg.xi) * tau[cur[fwd], pick[fwd]] + cfg.xi * tau0
            back = nbr[nxt] == cur[:, None]
            hb = back.any(axis=1)
            slot = back.argmax(axis=1)
            tau[nxt[hb], slot[hb]] = (1 - cfg.xi) * tau[nxt[hb], slot[hb]] + cfg.xi * tau0
            visited[ants, nxt] = True
            tours[:, step] = nxt
            cur = nxt
        costs.prefetch(tours.ravel(), np.roll(tours, -1, axis=1).ravel())
        lengths = [tour_cost(t.tolist(), costs) for t in tours]
        k = int(np.argmin(lengths))
        cand_tour = tours[k].tolist()
        if lengths[k] < best_cost * 1.05:
            cand_tour = two_opt(cand_tour, costs, nbr)
        c = tour_cost(cand_tour, costs)
        if c < best_cost:
            best, best_cost = cand_tour, c
        arr = np.array(best)
        tau *= (1 - cfg.rho)
        _deposit(tau, nbr, arr, np.roll(arr, -1), add=cfg.rho / best_cost)   # global update, best tour
    i0 = best.index(0)
    return best[i0:] + best[:i0]


def ortools_tour(costs: LegCosts, nbr: np.ndarray, seconds: float) -> list[int]:
    """OR-Tools routing (cheapest arc + guided local search) on the full cost matrix."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n = len(costs.pos)
    ii, jj = np.triu_indices(n, 1)
    mat = np.zeros((n, n))
    mat[ii, jj] = costs.direct(ii, jj)
    mat += mat.T
    for (a, b), v in costs.cache.items():         # exact costs known for candidate pairs
        mat[a, b] = mat[b, a] = v
    finite = mat[np.isfinite(mat)]
    big = float(finite.max() * n if len(finite) else 1e9)
    scale = 1e6 / max(float(np.median(finite)), 1e-9)   # integer costs keep about six digits
    imat = np.round(np.where(np.isfinite(mat), mat, big) * scale).astype(np.int64)
    manager = pywrapcp.RoutingIndexManager(n, 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    cb = routing.RegisterTransitMatrix(imat.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(int(seconds * 1000))
    sol = routing.SolveWithParameters(params)
    if sol is None:
        raise PlanningError("OR-Tools found no tour")
    idx, tour = routing.Start(0), []
    while not routing.IsEnd(idx):
        tour.append(manager.IndexToNode(idx))
        idx = sol.Value(routing.NextVar(idx))
    return tour


@dataclass
class Route:
    order: list[int]                     # node ids in flight order, starting with 0 (take-off)
    legs: list[np.ndarray] = field(default_factory=list)   # intermediate points per leg (closing leg last)
    cost_j: float = 0.0
    solver: str = "aco"
    seconds: float = 0.0


def solve_route(pos: np.ndarray, yaw_deg: np.ndarray, pitch_deg: np.ndarray, sdsm: SDSM | None,
                cfg: RouteConfig = RouteConfig(), uav: UAVParams = M300, solver: str | None = None,
                costs: LegCosts | None = None) -> Route:
    """A closed tour over nodes pos (n, 3) (node 0 = take-off) and the detour points of its legs."""
    solver = solver or cfg.solver
    t0 = time.perf_counter()
    n = len(pos)
    costs = costs or LegCosts(pos, yaw_deg, pitch_deg, sdsm, uav, cfg.max_altitude_m)
    if n == 1:
        return Route([0], [np.zeros((0, 3))], 0.0, solver)
    nbr, ncost = candidate_lists(costs, cfg.n_neighbours)
    if solver == "aco":
        tour = aco(costs, nbr, ncost, cfg)
    elif solver == "ortools":
        tour = ortools_tour(costs, nbr, cfg.ortools_seconds)
    elif solver == "nn":
        tour = two_opt(nearest_neighbour(costs, nbr), costs, nbr)
    else:
        raise PlanningError(f"unknown route solver {solver!r} (aco, ortools, nn)")
    pairs = list(zip(tour, tour[1:] + tour[:1]))
    total = tour_cost(tour, costs)
    if not np.isfinite(total):
        bad = [(a, b) for a, b in pairs if not np.isfinite(costs(a, b))]
        raise PlanningError(f"no collision-free connection for {len(bad)} legs (e.g. nodes {bad[0]}); "
                            f"raise the altitude limit")
    legs = [costs.via(a, b) for a, b in pairs]
    dt = time.perf_counter() - t0
    log.info("route %s over %d nodes: %.0f J in %.2f s (%d detours)", solver, n, total, dt,
             sum(len(l) > 0 for l in legs))
    return Route(tour, legs, total, solver, dt)
