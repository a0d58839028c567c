"""The reverse pass of the `sgpg-global` planner: SGP-G's views, thinned to those the surface needs.

Beyond the paper. SGP-G gives every small polygon its own edge-to-edge grid of targets, so neighbouring
polygons' views see the same surface several times over. This pass looks at all the plan's views at
once (polygon, line and point views together) on uniform samples of the visible proxy surface, the
samples the planner's reconstructable fraction is measured on, and removes views one at a time:

1. a view may go only when no sample that is reconstructable (H >= HT) falls below HT without it. H
   without view v is H minus v's pair terms with the sample's other views (Eq. 2 is a sum over pairs),
   so the reconstructable fraction can never drop (a fresh evaluation can only see more views per
   sample than the capped table here);
2. and only when the view graph stays one that aerial triangulation and dense stereo can use: every
   remaining view keeps at least `min_neighbours` stereo partners (unless it had fewer to begin with:
   then it keeps them all), and no more components appear. A partner w of view v sees at least
   `min_overlap` of v's footprint (the area of the samples v sees within `max_match_view_angle_deg` of
   their normal: grazing surface does not match), its optical axis is within
   `max_axis_angle_deg` of v's and it sees v's target at a parallax within [`min_parallax_deg`,
   `max_parallax_deg`]: the defaults are the pair rules of the dense stage (eval.reconstruction.dense), so that every
   image keeps the stereo pairs its depth map is made from. (H alone is not enough: on `mini` a pass
   that only kept H >= HT and a footprint overlap halved the views and the F-score with them);
3. of the views that may go, the one whose pair terms add least (area-weighted) goes first.

The pass ends when no view may go. Deterministic: ties go to the later view.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy import sparse

from sgpg.errors import InputError
from sgpg.options import opt
from sgpg.reconstructability.heuristic import HeuristicConfig, ViewTable, pair_terms
from sgpg.reconstructability.pairs import MAX_AXIS_ANGLE_DEG, MAX_PARALLAX_DEG, MIN_PARALLAX_DEG, PairRules
from sgpg.reconstructability.viewgraph import overlap_graph

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PruneConfig:
    min_overlap: float = opt(0.3, "sgpg-global: a neighbour sees at least this share of a view's footprint")
    min_neighbours: int = opt(2, "sgpg-global: every kept view keeps at least this many neighbours")
    max_axis_angle_deg: float = opt(MAX_AXIS_ANGLE_DEG, "planners' stereo pairs: a partner's optical axis is within "
                                    "this angle, deg (the dense stage's rule)")
    min_parallax_deg: float = opt(MIN_PARALLAX_DEG, "planners' stereo pairs: a partner sees the view's target at least "
                                  "this parallax, deg (the dense stage's rule)")
    max_parallax_deg: float = opt(MAX_PARALLAX_DEG, "planners' stereo pairs: ... and at most this parallax, deg")
    max_forward: float = opt(1.0, "sgpg-share: a stereo partner's baseline runs at most this share along the view's "
                             "optical axis (1: no limit, the default; 0.4 is the dense stage's rectification rule, "
                             "which turns sgpg-share with links 2 on mini and town at 5 cm to 70 and 424 views)")
    max_match_view_angle_deg: float = opt(60.0, "sgpg-global: footprints count the surface a view sees within this "
                                          "angle of its normal, deg (grazing surface does not match)")
    agree: int = opt(2, "sgpg-global: stereo partners that must also see a sample for a view to give it a depth")
    min_depth_views: int = opt(20, "sgpg-global: a removal may not leave a sample fewer views that give it a depth "
                               "(fewer lose F fast: bench/experiments/global_views.py)")
    h_keep: float = opt(1.0, "sgpg-global: a view may go only if every reconstructable sample keeps H >= h_keep x HT")

    @property
    def pairs(self) -> PairRules:
        """The stereo pair rules the planners judge partners by (sgpg.reconstructability.pairs)."""
        return PairRules(self.min_parallax_deg, self.max_parallax_deg, self.max_axis_angle_deg, self.max_forward)

    def __post_init__(self):
        if not 0.0 < self.min_overlap <= 1.0:
            raise InputError(f"min_overlap takes a share in (0, 1], got {self.min_overlap}")
        if not 0.0 < self.max_forward <= 1.0:
            raise InputError(f"max_forward takes a share in (0, 1], got {self.max_forward}")
        if self.min_neighbours < 0:
            raise InputError(f"min_neighbours must be >= 0, got {self.min_neighbours}")
        if not 0.0 < self.max_axis_angle_deg <= 180.0:
            raise InputError(f"max_axis_angle_deg must be in (0, 180], got {self.max_axis_angle_deg}")
        if not 0.0 <= self.min_parallax_deg < self.max_parallax_deg <= 180.0:
            raise InputError(f"parallax range must satisfy 0 <= min < max <= 180, got {self.min_parallax_deg}, "
                             f"{self.max_parallax_deg}")
        if self.agree < 1 or self.min_depth_views < 0:
            raise InputError(f"agree must be >= 1 and min_depth_views >= 0, got {self.agree}, {self.min_depth_views}")
        if not 1.0 <= self.h_keep <= 10.0:
            raise InputError(f"h_keep must be in [1, 10], got {self.h_keep}")


@dataclass
class PruneResult:
    keep: np.ndarray            # (m,) bool, the views that stay
    order: list[int]            # removed views in removal order
    h_before: np.ndarray        # (n,) H of the samples with every view
    h_after: np.ndarray         # (n,) H with the kept views (same capped table)


def contributions(table: ViewTable, dmax: float, hcfg: HeuristicConfig, block: int = 512) -> np.ndarray:
    """(n, K) each cell's pair terms with the other views of its sample; H = their row sum / 2."""
    n, K = table.view.shape
    out = np.zeros((n, K))
    valid = table.valid
    for b0 in range(0, n, block):
        sl = slice(b0, b0 + block)
        d = table.dirs[sl]
        cos_par = np.einsum("nad,nbd->nab", d, d)
        dist, cosn, ok = table.dist[sl], table.cosn[sl], valid[sl]
        c = pair_terms(cos_par, np.maximum(dist[:, :, None], dist[:, None, :]),
                       np.minimum(cosn[:, :, None], cosn[:, None, :]), dmax, hcfg)
        c *= ok[:, :, None] & ok[:, None, :]
        c[:, np.arange(K), np.arange(K)] = 0.0
        out[sl] = c.sum(axis=2)
    return out


class _Graph:
    """The view graph as the pass removes views: neighbour counts and connectivity. Taking a view out adds
    a piece to the graph exactly when the view is an articulation point of its live part (a cut vertex):
    one linear-time search per removal instead of a component count per candidate."""

    def __init__(self, nb: sparse.csr_matrix, min_neighbours: int):
        self.nb = nb                                   # nb[v, w]: w is a neighbour of v
        self.by = nb.T.tocsr()                         # by[v, u]: v is a neighbour of u
        sym = (nb + nb.T).astype(bool).tocoo()
        self.sym = nx.Graph()
        self.sym.add_nodes_from(range(nb.shape[0]))
        self.sym.add_edges_from(zip(sym.row.tolist(), sym.col.tolist()))
        self.alive = np.ones(nb.shape[0], bool)
        self.count = np.asarray(nb.sum(axis=1)).ravel().astype(int)
        self.need = min_neighbours
        self._cut: set[int] | None = None

    def _cut_vertices(self) -> set[int]:
        if self._cut is None:
            self._cut = set(nx.articulation_points(self.sym))
        return self._cut

    def may_remove(self, v: int) -> bool:
        users = self.by.indices[self.by.indptr[v]:self.by.indptr[v + 1]]
        users = users[self.alive[users]]
        if (self.count[users] - 1 < self.need).any():
            return False
        return v not in self._cut_vertices()

    def remove(self, v: int) -> None:
        users = self.by.indices[self.by.indptr[v]:self.by.indptr[v + 1]]
        self.count[users] -= 1
        self.alive[v] = False
        self.sym.remove_node(v)
        self._cut = None


class _DenseCover:
    """Per sample, its views that can give it a depth: a view of which at least `agree` stereo partners also
    see the sample (the dense stage keeps a depth where two neighbours agree). A removal may not take a
    sample below `min_refs` such views (or below what it had, if fewer)."""

    def __init__(self, view: np.ndarray, valid: np.ndarray, partners: sparse.csr_matrix, agree: int, min_refs: int,
                 block: int = 256):
        self.P = partners.toarray()
        self.view, self.valid, self.agree = np.where(valid, view, 0), valid, agree
        self.pc = np.zeros(view.shape, np.int32)
        for b0 in range(0, len(view), block):
            vv, ok = self.view[b0:b0 + block], valid[b0:b0 + block]
            self.pc[b0:b0 + block] = (self.P[vv[:, :, None], vv[:, None, :]] & ok[:, None, :]).sum(axis=2) * ok
        refs = (valid & (self.pc >= agree)).sum(axis=1)
        self.floor = np.minimum(refs, min_refs)

    def _after(self, v: int, rows: np.ndarray, ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ok = self.valid[rows].copy()
        ok[np.arange(len(rows)), ks] = False
        pc = self.pc[rows] - (self.P[self.view[rows], v] & ok)
        return pc, ok

    def may_remove(self, v: int, rows: np.ndarray, ks: np.ndarray) -> bool:
        pc, ok = self._after(v, rows, ks)
        return bool(((ok & (pc >= self.agree)).sum(axis=1) >= self.floor[rows]).all())

    def remove(self, v: int, rows: np.ndarray, ks: np.ndarray) -> None:
        pc, _ = self._after(v, rows, ks)
        self.pc[rows] = pc             # self.valid is the pass's own mask, updated by _remove


def _cells_by_view(view: np.ndarray, m: int) -> list[tuple[np.ndarray, np.ndarray]]:
    r, k = np.nonzero(view >= 0)
    order = np.argsort(view[r, k], kind="stable")
    r, k = r[order], k[order]
    starts = np.searchsorted(view[r, k], np.arange(m + 1))
    return [(r[starts[v]:starts[v + 1]], k[starts[v]:starts[v + 1]]) for v in range(m)]


def prune_views(table: ViewTable, areas: np.ndarray, centres: np.ndarray, axes: np.ndarray, targets: np.ndarray,
                dmax: float, hcfg: HeuristicConfig, cfg: PruneConfig = PruneConfig()) -> PruneResult:
    """Remove the views (centres, optical axes, targets: (m, 3)) of a table that the surface does not
    need (module text)."""
    m = len(axes)
    contrib = contributions(table, dmax, hcfg)
    valid = table.valid.copy()
    H = contrib.sum(axis=1) / 2.0
    h_before = H.copy()
    partners = overlap_graph(table, areas, centres, axes, targets, cfg.pairs, cfg.min_overlap,
                             cfg.max_match_view_angle_deg)
    graph = _Graph(partners, cfg.min_neighbours)
    cover = _DenseCover(table.view, valid, partners, cfg.agree, cfg.min_depth_views)
    cells = _cells_by_view(table.view, m)
    rows, cols = np.nonzero(valid)
    order: list[int] = []
    ht = hcfg.ht * cfg.h_keep
    refused: dict[int, bool] = {}      # the dense cover's answer per view, kept until a removal touches its samples

    def covered(c: int) -> bool:
        if c not in refused:
            refused[c] = cover.may_remove(c, *cells[c])
        return refused[c]

    while True:
        live = valid[rows, cols]
        r, k, v = rows[live], cols[live], table.view[rows[live], cols[live]]
        breaks = (H[r] >= hcfg.ht) & (H[r] - contrib[r, k] < ht)
        blocked = np.bincount(v, weights=breaks, minlength=m) > 0
        score = np.bincount(v, weights=areas[r] * contrib[r, k], minlength=m)
        cand = np.flatnonzero(graph.alive & ~blocked)
        cand = cand[np.lexsort((-cand, score[cand]))]
        chosen = next((int(c) for c in cand if graph.may_remove(int(c)) and covered(int(c))), None)
        if chosen is None:
            break
        for u in np.unique(table.view[cells[chosen][0]]):   # the views whose samples this removal touches
            refused.pop(int(u), None)
        cover.remove(chosen, *cells[chosen])
        _remove(table, contrib, valid, H, chosen, cells[chosen], dmax, hcfg)
        graph.remove(chosen)
        order.append(chosen)
    log.info("reverse pass: %d of %d views removed, %d kept", len(order), m, int(graph.alive.sum()))
    return PruneResult(graph.alive.copy(), order, h_before, H)


def _remove(table: ViewTable, contrib: np.ndarray, valid: np.ndarray, H: np.ndarray, v: int,
            cells: tuple[np.ndarray, np.ndarray], dmax: float, hcfg: HeuristicConfig) -> None:
    """Take view v (its table cells) out of the samples that see it: their H and their other cells' pair terms."""
    r, k = cells
    H[r] -= contrib[r, k]
    valid[r, k] = False
    d = table.dirs[r]
    cos_par = np.einsum("rkd,rd->rk", d, table.dirs[r, k])
    c = pair_terms(cos_par, np.maximum(table.dist[r], table.dist[r, k][:, None]),
                   np.minimum(table.cosn[r], table.cosn[r, k][:, None]), dmax, hcfg) * valid[r]
    contrib[r] -= c
    contrib[r, k] = 0.0
