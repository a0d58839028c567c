"""Stereo partners and the match graph of the `sgpg-share` planner (beyond the paper).

The reconstructability heuristic H counts view pairs at any parallax; the dense stage keeps a depth
only where a reference image has at least two stereo partners (parallax within [min, max]_parallax_deg,
optical axes within max_axis_angle_deg: sgpg.planners.reverse_pass's PruneConfig holds the same rules), and SfM
registers only images that a chain of matchable images ties to the rest. Two passes on the selected
views make a plan meet both:
- `with_partners`: a view with fewer than `min_partners` partners on its own target (`level_partners`
  for a view near level, if more) gets the ones it lacks, turned +-partner_deg (then +-2 partner_deg)
  about the target around the camera's up axis, so that the baseline runs along the image width;
- `bridged`: while the match graph (`match_graph`: footprint overlap and axis angle) falls into
  pieces, the view of a smaller piece tilted 20 or 40 deg about its right axis that matches views of
  both that piece and the largest one is added (candidates judged once per pass, not once per bridge:
  a 225,000 m^2 campus needs dozens of bridges). With share.links 2 a piece that one link alone ties
  to the rest counts as apart (a bridge of the graph): SIFT fails on some pairs the model links.
Every added view passes the viewpoint validity checks (sgpg.primitives.viewpoints.valid_views).
"""

from __future__ import annotations

import logging
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from sgpg.geometry.orientation import yaw_pitch_of
from sgpg.primitives.viewpoints import Viewpoints, valid_views
from sgpg.reconstructability.heuristic import ViewTable
from sgpg.reconstructability.pairs import stereo_pair
from sgpg.reconstructability.viewgraph import match_graph, pieces

if TYPE_CHECKING:
    from sgpg.planners.facades import ShareSettings
    from sgpg.primitives.candidates import Geometry
    from sgpg.primitives.sampling import Samples

log = logging.getLogger(__name__)


def turned(vp: Viewpoints, deg: float, about: str = "up") -> np.ndarray:
    """(n, 3) positions of the views turned by deg about their target, about each camera's up axis (the
    baseline runs along the image width, as a stereo pair wants) or its right axis (the view tilts
    between facing its surface and looking down or up at it)."""
    sight = vp.target - vp.position
    right = np.c_[np.cos(vp.yaw), -np.sin(vp.yaw), np.zeros(len(vp))]
    axis = np.cross(right, sight) if about == "up" else right
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    r = vp.position - vp.target
    a = np.radians(deg)
    rot = (r * np.cos(a) + np.cross(axis, r) * np.sin(a)
           + axis * np.einsum("ij,ij->i", axis, r)[:, None] * (1 - np.cos(a)))
    return vp.target + rot


def turned_views(geo: Geometry, cfg: ShareSettings, vp: Viewpoints, deg: float, about: str) -> tuple[Viewpoints, np.ndarray]:
    """The valid views of vp turned by deg (see turned), looking at their targets, and which of vp they are."""
    pos = turned(vp, deg, about)
    ok = valid_views(vp.target, pos, geo.sdsm, geo.raycaster, cfg.geometry.viewpoints(), vp.normal)
    got = vp.subset(ok)
    yaw, pitch = yaw_pitch_of(got.target - pos[ok], nadir_yaw=got.yaw)
    return replace(got, position=pos[ok], yaw=yaw, pitch=pitch, adjusted=np.ones(len(got), bool)), ok


def target_partners(t, vp: Viewpoints, pcfg) -> np.ndarray:
    """(m,) per view, the other views that see its own target sample (table t over the samples vp.sample
    points into) within the dense stage's pair rules (partner_matrix of the views with themselves)."""
    m = partner_matrix(t, vp, vp, pcfg)
    np.fill_diagonal(m, False)
    return m.sum(axis=0)


def partner_turns(d: float) -> tuple[float, ...]:
    """The turns of a view's added stereo partners about its target, in the order they are tried: 2d keeps
    the widest pair of a view's two partners within 4 d."""
    return d, -d, 2 * d, -2 * d


def wanted_partners(vp: Viewpoints, share) -> np.ndarray:
    """(m,) the stereo partners each view wants: min_partners, or level_partners for a view within level_deg
    of level when that is more."""
    level = np.abs(np.degrees(vp.pitch)) < share.level_deg
    return np.where(level, share.most_partners, share.min_partners)


def with_partners(geo: Geometry, cfg: ShareSettings, s: Samples, vp: Viewpoints, visibility_of, diag: dict,
                  key: str = "partners") -> Viewpoints:
    """The views and, for each view with fewer stereo partners on its own target (target_partners) than it
    wants (wanted_partners), the turned views it lacks: each lonely view's own (share.shared_partners off),
    or the fewest turned views that give every lonely view what it lacks, one serving all the views
    whose targets it sees within the pair rules (greedy cover). visibility_of(views): the visibility
    table of the samples s for those views."""
    need = np.maximum(wanted_partners(vp, cfg.share) - target_partners(visibility_of(vp), vp, cfg.prune), 0)
    lonely = vp.subset(need > 0)
    need = need[need > 0]
    d = cfg.share.partner_deg
    if cfg.share.shared_partners:
        add, need = _shared_partners(geo, cfg, lonely, need, visibility_of)
    else:
        added = []
        for deg in partner_turns(d):
            todo = np.flatnonzero(need > 0)
            if len(todo) == 0:
                break
            views, ok = turned_views(geo, cfg, lonely.subset(todo), deg, "up")
            added.append(views)
            need[todo[ok]] -= 1
        add = Viewpoints.concat(added) if added else vp.subset(np.zeros(len(vp), bool))
    diag["share"][key] = {"lonely": len(lonely), "added": len(add), "still_short": int((need > 0).sum())}
    log.info("sgpg-share: %d views had fewer stereo partners than they want (%d, %d near level), %d partners added",
             len(lonely), cfg.share.min_partners, cfg.share.most_partners, len(add))
    return Viewpoints.concat([vp, add])


def partner_matrix(t, cand: Viewpoints, views: Viewpoints, pcfg) -> np.ndarray:
    """(len(cand), len(views)) bool: candidate c is a stereo partner of view v on v's own target: it sees
    the target sample (table t of the candidates) within the dense stage's pair rules: parallax at the
    target in [min, max]_parallax_deg, optical axes within max_axis_angle_deg and a baseline mostly
    across the view (at most max_forward of it along v's optical axis: rectification degenerates for
    forward motion)."""
    rows = t.view[views.sample]                                     # (n, K) candidates seeing each target
    ok = rows >= 0
    r = np.where(ok, rows, 0)
    ok &= stereo_pair(views.target[:, None, :], views.position[:, None, :], views.directions[:, None, :],
                      cand.position[r], cand.directions[r], pcfg.pairs)
    m = np.zeros((len(cand), len(views)), bool)
    n_idx, k_idx = np.nonzero(ok)
    m[rows[n_idx, k_idx], n_idx] = True
    return m


def _shared_partners(geo: Geometry, cfg: ShareSettings, lonely: Viewpoints, need: np.ndarray, visibility_of):
    """Greedy cover: of the lonely views' turned views (+-partner_deg, +-2 partner_deg about their targets),
    the one that is a partner of the most views still short goes next (ties: the first), until none is short
    or no candidate helps. Returns the chosen views and what each lonely view still lacks."""
    d = cfg.share.partner_deg
    parts = [turned_views(geo, cfg, lonely, deg, "up")[0] for deg in partner_turns(d)]
    cand = Viewpoints.concat(parts)
    need = need.copy()
    if len(cand) == 0:
        return cand, need
    m = partner_matrix(visibility_of(cand), cand, lonely, cfg.prune)
    free = np.ones(len(cand), bool)
    chosen = []
    while (need > 0).any():
        score = np.where(free, m[:, need > 0].sum(axis=1), 0)
        best = int(np.argmax(score))
        if score[best] == 0:
            break
        chosen.append(best)
        free[best] = False
        need[m[best]] -= 1
    return cand.subset(np.array(chosen, np.int64)), need


def side_by_side(t, tc, m: int):
    """One table of two view sets' tables over the same samples: t's m views, then tc's (numbered from m)."""
    return ViewTable(np.hstack([t.view, np.where(tc.valid, tc.view + m, -1)]), np.hstack([t.dirs, tc.dirs]),
                     np.hstack([t.dist, tc.dist]), np.hstack([t.cosn, tc.cosn]))


def bridge_candidates(geo: Geometry, cfg: ShareSettings, vp: Viewpoints) -> Viewpoints:
    """Views of vp tilted +-40 and +-20 deg about their camera's right axis (about the target), valid ones."""
    return Viewpoints.concat([turned_views(geo, cfg, vp, deg, "right")[0] for deg in (40.0, -40.0, 20.0, -20.0)])


def bridged(geo: Geometry, cfg: ShareSettings, s: Samples, vp: Viewpoints, visibility_of, diag: dict,
            most: int = 50, passes: int = 10) -> Viewpoints:
    """The views and, while the match graph (match_graph) falls into pieces, the tilted view (bridge_candidates)
    that matches views of both the largest piece and another, most matches first (at most `most` of them).

    A pass takes the tilted views of every view outside the largest piece as candidates and judges their
    matches once, each candidate as if it were added alone (what it sees from the candidates' own
    visibility table, what the views see from theirs: side_by_side); its rounds then only find the
    pieces of the views and the bridges taken so far and score the candidates left (_bridges). The
    pieces are then counted again on the table of the views and bridges: a view added can push
    another out of a sample's nearest views and cut a link, so a pass that leaves no fewer pieces than
    it found is dropped and the bridging stops; the next pass starts from the new pieces (at most
    `passes` passes). visibility_of(views): the visibility table of the samples s for those views;
    visibility_of.grown(table, n_old, views): the same, given the table of their first n_old."""
    sh = cfg.share

    def graph(views: Viewpoints, table):
        return match_graph(table, s.area, views.directions, sh.link_overlap, sh.link_axis_deg).tocsr()

    t = visibility_of(vp)
    n_comp, label = pieces(graph(vp, t), sh.links)
    added, found = 0, int(n_comp)
    for k in range(passes):
        if n_comp <= 1 or added >= most:         # one piece, or no views at all (the planner says so)
            break
        cand = bridge_candidates(geo, cfg, vp.subset(label != np.bincount(label).argmax()))
        if len(cand) == 0:
            break
        both = Viewpoints.concat([vp, cand])
        taken = _bridges(graph(both, side_by_side(t, visibility_of(cand), len(vp))), len(vp), sh.links,
                         most - added)
        if not taken:
            break
        grown = Viewpoints.concat([vp, cand.subset(np.array(taken, np.int64))])
        t_grown = visibility_of.grown(t, len(vp), grown)
        n_grown, label_grown = pieces(graph(grown, t_grown), sh.links)
        log.debug("bridging pass %d: %d candidates, %d taken, %d piece(s) -> %d", k, len(cand), len(taken), n_comp,
                  n_grown)
        if n_grown >= n_comp:                    # its views cut as many links as they made: not kept, stop
            break
        t, vp, added, n_comp, label = t_grown, grown, added + len(taken), n_grown, label_grown
    diag["share"]["bridges"] = {"added": added, "pieces_found": found, "pieces_left": int(n_comp)}
    log.info("sgpg-share: %d bridge views, %d piece(s) of the match graph left", added, n_comp)
    return vp


def _bridges(g, m: int, links: int, rounds: int) -> list[int]:
    """Greedy bridges on the match graph g of m views followed by the candidates: while the views and the
    candidates taken fall into pieces, the candidate linked to both the largest piece and another, with the
    most links to them, is taken (ties: the first). Returns the candidates taken, in order (0-based)."""
    active = np.zeros(g.shape[0], bool)
    active[:m] = True
    taken: list[int] = []
    cand_links = g[m:]
    for _ in range(rounds):
        nodes = np.flatnonzero(active)
        n_comp, lab = pieces(g[nodes][:, nodes], links)
        if n_comp <= 1:
            break
        label = np.full(g.shape[0], -1)
        label[nodes] = lab
        main = np.bincount(lab).argmax()
        to_main = cand_links @ (label == main).astype(float)
        to_own = cand_links @ ((label >= 0) & (label != main)).astype(float)
        score = np.where((to_main > 0) & (to_own > 0) & ~active[m:], to_main + to_own, 0)
        if score.max() <= 0:
            break
        best = int(np.argmax(score))
        taken.append(best)
        active[m + best] = True
    return taken
