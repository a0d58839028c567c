"""Submodular selection of viewpoints for point primitives (section 3.2.4, Eq. 5).

The printed Eq. 5, EH(v) = sum over unreconstructable samples s seen by v of exp(HT - H(s)) A_s,
can never be negative, yet Table 3 reports negative EH and the stopping rule "until EH < 0" needs
it. Our reading: S_unrecon is fixed once, as the samples left unreconstructable by V1 (the paper's
definition, Eq. 3), and EH sums over the members of S_unrecon that v sees, with the per-sample gain
    g(H) = exp(HT - H) - 1,
which is positive while a sample is below HT, zero at HT and negative (down to -1) above it. So
EH(v) = sum_{s in S_unrecon, v sees s} g(H(s)) A_s falls for every candidate as views are added
(diminishing returns), ranks views that see only unreconstructable samples exactly as the printed
form does (each term shifted by A_s), and turns negative once a view would mostly add views to
samples already reconstructed: the convergence the paper stops at. Samples outside S_unrecon (the
large, well covered polygons) do not enter EH, so a view of a tree is not penalised for the
ground behind it. Selection: take the max-EH candidate, update H only for the samples it sees
(incremental pair terms), repeat until the best EH < 0, the reconstructable share of S_unrecon
reaches lambda, or candidates run out. One more rule of ours: stop when the last 5 views raised H
over S_unrecon by less than 0.1 on average: samples that only grazing views see (tree undersides)
would otherwise draw views that each add almost nothing; the trailing views that each added less
than 0.1 are then taken back (the rule fired on them: they are not flown). Each iteration records
EH and the actual Delta H over S_unrecon (Fig. 10, Table 3).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from sgpg.options import opt
from sgpg.reconstructability.heuristic import HeuristicConfig, ViewTable, h_gain_of_view

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SubmodularConfig:
    lam: float = opt(0.90, "stop when this share of the unreconstructed samples is reconstructable (lambda)")
    max_views: int = opt(100_000, "most views the selection may add")
    patience: int = opt(5, "stop when the last `patience` views raised H by less than min_mean_delta_h on average")
    min_mean_delta_h: float = opt(0.1, "see patience (samples that only grazing views can see)")


def gain(H: np.ndarray, cfg: HeuristicConfig) -> np.ndarray:
    """Per-sample expected gain g(H) = exp(HT - H) - 1 of one more view (see the module text)."""
    return np.exp(cfg.ht - H) - 1.0


@dataclass
class SelectionLog:
    selected: list[int] = field(default_factory=list)     # candidate indices in order
    eh: list[float] = field(default_factory=list)
    delta_h: list[float] = field(default_factory=list)
    recon_share: list[float] = field(default_factory=list)
    stop_reason: str = ""
    dropped_idle: int = 0                                 # trailing views taken back by the stop rule


class GrowingTable:
    """The views selected so far per sample, with room to append (padded, grows by 8 columns)."""

    def __init__(self, table: ViewTable):
        self.view, self.dirs, self.dist, self.cosn = table.view.copy(), table.dirs.copy(), table.dist.copy(), table.cosn.copy()

    def table(self) -> ViewTable:
        return ViewTable(self.view, self.dirs, self.dist, self.cosn)

    def append(self, rows: np.ndarray, view_id: int, dirs: np.ndarray, dist: np.ndarray, cosn: np.ndarray) -> None:
        free = self.view[rows] < 0
        if (~free.any(axis=1)).any() or self.view.shape[1] == 0:
            pad = 8
            n = len(self.view)
            self.view = np.concatenate([self.view, np.full((n, pad), -1)], axis=1)
            self.dirs = np.concatenate([self.dirs, np.zeros((n, pad, 3))], axis=1)
            self.dist = np.concatenate([self.dist, np.zeros((n, pad))], axis=1)
            self.cosn = np.concatenate([self.cosn, np.zeros((n, pad))], axis=1)
            free = self.view[rows] < 0
        col = free.argmax(axis=1)
        self.view[rows, col] = view_id
        self.dirs[rows, col] = dirs
        self.dist[rows, col] = dist
        self.cosn[rows, col] = cosn


def _drop_idle_tail(out: "SelectionLog", H: np.ndarray, added: list, min_delta_h: float) -> None:
    """Take back the trailing views that each raised H by less than min_delta_h: the stop rule fires
    on them, and a plan should not fly views that add nothing (H restored in place)."""
    while out.delta_h and out.delta_h[-1] < min_delta_h:
        rows, dh = added.pop()
        H[rows] -= dh
        for series in (out.selected, out.eh, out.delta_h, out.recon_share):
            series.pop()
        out.dropped_idle += 1


def select(H0: np.ndarray, areas: np.ndarray, selected: ViewTable, candidates: ViewTable, n_candidates: int,
           dmax: float, hcfg: HeuristicConfig, cfg: SubmodularConfig = SubmodularConfig()) -> tuple[SelectionLog, np.ndarray]:
    """Greedy max-EH selection. H0 (n,): H from the initial set; selected: its ViewTable;
    candidates: which candidates see which samples. Returns the log and the final H."""
    H = H0.copy()
    unrecon0 = H0 < hcfg.ht
    n_un = int(unrecon0.sum())
    out = SelectionLog()
    grow = GrowingTable(selected)
    cv = candidates.view
    rows_of = {}
    valid = cv >= 0
    r_idx, k_idx = np.nonzero(valid)
    order = np.argsort(cv[r_idx, k_idx], kind="stable")
    r_idx, k_idx = r_idx[order], k_idx[order]
    ids = cv[r_idx, k_idx]
    starts = np.searchsorted(ids, np.arange(n_candidates + 1))
    for c in range(n_candidates):
        rows_of[c] = (r_idx[starts[c]:starts[c + 1]], k_idx[starts[c]:starts[c + 1]])
    taken = np.zeros(n_candidates, bool)
    if n_un == 0:
        out.stop_reason = "nothing unreconstructable"
        return out, H
    # EH of every candidate, kept up to date incrementally: a chosen view only changes H (and so the
    # weight w) of the samples it sees, and only the candidates seeing those samples change their EH.
    # Recomputing all of EH per chosen view cost O(views x pairs): 50 s of a 225,000 m^2 plan.
    w = gain(H, hcfg) * areas * unrecon0
    eh = np.bincount(ids, weights=w[r_idx], minlength=n_candidates)
    added: list[tuple[np.ndarray, np.ndarray]] = []            # (rows, their H increase) per chosen view
    while True:
        share = float((H[unrecon0] >= hcfg.ht).mean())
        if share >= cfg.lam:
            out.stop_reason = f"reconstructable share of S_unrecon reached {cfg.lam:.0%}"
            break
        if taken.all() or len(out.selected) >= cfg.max_views:
            out.stop_reason = "no candidates left"
            break
        eh[taken] = -np.inf
        best = int(np.argmax(eh))
        if not np.isfinite(eh[best]) or eh[best] < 0:
            out.stop_reason = "best expected gain EH < 0"
            break
        eh_best = float(eh[best])
        rows, ks = rows_of[best]
        dH = h_gain_of_view(grow.table(), rows, candidates.dirs[rows, ks], candidates.dist[rows, ks],
                            candidates.cosn[rows, ks], dmax, hcfg)
        before = H[rows].copy()
        H[rows] += dH
        w_new = gain(H[rows], hcfg) * areas[rows] * unrecon0[rows]
        seen_by = cv[rows]                                          # (r, K) candidates seeing each row
        ok = seen_by >= 0
        np.add.at(eh, seen_by[ok], np.broadcast_to((w_new - w[rows])[:, None], seen_by.shape)[ok])
        w[rows] = w_new
        grow.append(rows, 10_000_000 + best, candidates.dirs[rows, ks], candidates.dist[rows, ks],
                    candidates.cosn[rows, ks])
        taken[best] = True
        out.selected.append(best)
        out.eh.append(eh_best)
        out.delta_h.append(float((H[rows] - before)[unrecon0[rows]].sum()))
        out.recon_share.append(float((H[unrecon0] >= hcfg.ht).mean()))
        added.append((rows, H[rows] - before))
        recent = out.delta_h[-cfg.patience:]
        if len(recent) == cfg.patience and np.mean(recent) < cfg.min_mean_delta_h:
            out.stop_reason = f"the last {cfg.patience} views raised H by less than {cfg.min_mean_delta_h} on average"
            _drop_idle_tail(out, H, added, cfg.min_mean_delta_h)
            break
    log.info("submodular: %d views added, %s (S_unrecon %d samples)", len(out.selected), out.stop_reason, n_un)
    return out, H
