"""View graphs: which views SfM or dense stereo can tie together, from what each view sees of the samples
(a visibility table, sgpg.reconstructability.heuristic.ViewTable), and the pieces a graph falls into.

- `overlap_graph`: directed stereo partners (footprint overlap of the reference's footprint, the pair
  rules' axis and parallax): sgpg-global's reverse pass keeps every view's partners and the graph whole;
- `match_graph`: symmetric matchability (overlap of the smaller footprint, axis angle): sgpg-share's
  bridges join its pieces;
- `pieces`: connected (links 1) or 2-edge-connected (links 2) components.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components

from sgpg.reconstructability.heuristic import ViewTable
from sgpg.reconstructability.pairs import PairRules, axes_within, parallax_deg


def overlap_graph(table: ViewTable, areas: np.ndarray, centres: np.ndarray, axes: np.ndarray, targets: np.ndarray,
                  rules: PairRules, min_overlap: float, max_view_angle_deg: float) -> sparse.csr_matrix:
    """(m, m) boolean: [v, w] when view w is a stereo partner of view v (sgpg-global's view graph): it sees
    at least min_overlap of v's footprint (the area of the samples v sees within max_view_angle_deg of their
    normal), its optical axis is within the rules' axis angle of v's, and it sees v's target (centres, axes,
    targets: (m, 3)) at a parallax within the rules' range (the forward rule is not applied)."""
    m = len(axes)
    r, k = np.nonzero(table.valid & (table.cosn >= np.cos(np.radians(max_view_angle_deg))))
    inc = sparse.csr_matrix((np.ones(len(r)), (r, table.view[r, k])), shape=(len(areas), m))
    shared = (inc.T @ sparse.diags(areas) @ inc).tocsr()          # shared[v, w] = area both see
    foot = shared.diagonal()
    shared.setdiag(0.0)
    shared.eliminate_zeros()
    coo = shared.tocoo()
    v, w = coo.row, coo.col
    ok = coo.data >= min_overlap * np.maximum(foot[v], 1e-12)
    ok &= axes_within(axes[v], axes[w], rules)
    par = parallax_deg(targets[v], centres[v], centres[w])
    ok &= (par >= rules.min_parallax_deg) & (par <= rules.max_parallax_deg)
    return sparse.csr_matrix((np.ones(int(ok.sum()), bool), (v[ok], w[ok])), shape=(m, m))


def match_graph(t, areas: np.ndarray, axes: np.ndarray, min_overlap: float, max_axis_deg: float):
    """(m, m) sparse bool: views that SfM can match: they see at least min_overlap of the smaller one's
    footprint (area of the samples each sees, table t) and their optical axes are within max_axis_deg."""
    r, k = np.nonzero(t.valid)
    inc = sparse.csr_matrix((areas[r], (r, t.view[r, k])), shape=(len(areas), len(axes)))
    shared = (inc.T @ (inc > 0)).tocoo()                     # shared[v, w] = area of v's samples w also sees
    foot = np.asarray(inc.sum(axis=0)).ravel()
    v, w = shared.row, shared.col
    ok = (v != w) & (shared.data >= min_overlap * np.minimum(foot[v], foot[w]))
    ok &= np.einsum("ij,ij->i", axes[v], axes[w]) >= np.cos(np.radians(max_axis_deg))
    return sparse.csr_matrix((np.ones(int(ok.sum()), bool), (v[ok], w[ok])), shape=(len(axes), len(axes)))


def pieces(g, links: int) -> tuple[int, np.ndarray]:
    """(count, label per view) of the pieces of the match graph g: its connected components (links 1) or
    its 2-edge-connected components (links 2: pieces that no single link holds to the rest)."""
    if links == 1:
        return connected_components(g, directed=False)
    g = g.tocoo()
    graph = nx.Graph()
    graph.add_nodes_from(range(g.shape[0]))
    graph.add_edges_from(zip(g.row.tolist(), g.col.tolist()))
    label = np.zeros(g.shape[0], np.int64)
    comps = sorted((sorted(c) for c in nx.k_edge_components(graph, 2)), key=lambda c: c[0])
    for k, comp in enumerate(comps):
        label[comp] = k
    return len(comps), label
