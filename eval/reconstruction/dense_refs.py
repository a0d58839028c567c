"""Which registered images dense stereo takes as references: all of them, or a subset that still sees
every part of the surface the sparse model found.

Neighbouring references of a flight at 50-80% overlap see the same surface several times over, and
each reference costs its stereo pairs (four SGBM runs). The subset is a greedy set cover on a grid of
cells over the sparse points: every cell is to be seen by `cover` selected references (or by all the
candidates that see it, when fewer do); the reference that meets the most open demand is taken
next (ties to the lower image id, so the choice is deterministic). A cell is a cube of `cell_gsd`
ground sampling distances: large enough to hold several sparse points, small enough that a
reference covering one corner of a facade does not count for the whole facade.

Greedy set cover is within a factor ln(n) of the smallest cover and is what every view-selection
method of multi-view stereo (COLMAP's and others') does in some form; the lazy evaluation below uses
that the open demand a reference meets only falls as others are taken.
"""

from __future__ import annotations

import heapq

import numpy as np


def seen_cells(points: list[np.ndarray], cell_m: float) -> tuple[list[np.ndarray], int]:
    """Per image, the sorted indices of the grid cells (side cell_m) holding the (n, 3) sparse points
    it observes; and the number of distinct cells."""
    keys = [np.floor(np.reshape(x, (-1, 3)) / cell_m).astype(np.int64) for x in points]
    if not sum(len(k) for k in keys):
        return [np.zeros(0, np.int64) for _ in points], 0
    _, inverse = np.unique(np.vstack(keys), axis=0, return_inverse=True)
    inverse = inverse.ravel()
    out, start = [], 0
    for k in keys:
        out.append(np.unique(inverse[start:start + len(k)]))
        start += len(k)
    return out, int(inverse.max()) + 1


def greedy_cover(cells: list[np.ndarray], n_cells: int, cover: int) -> list[int]:
    """Positions into `cells` of the references chosen so that every cell is seen `cover` times (or by
    all that see it); in the order they were chosen."""
    seen = np.zeros(n_cells, np.int64)
    for c in cells:
        seen[c] += 1
    need = np.minimum(seen, cover)
    heap = [(-len(c), a) for a, c in enumerate(cells) if len(c)]
    heapq.heapify(heap)
    chosen = []
    while heap and need.any():
        _, a = heapq.heappop(heap)
        gain = int(np.count_nonzero(need[cells[a]]))
        if gain == 0:
            continue
        if heap and (-gain, a) > heap[0]:           # stale: below the next one's bound (or tied, higher id)
            heapq.heappush(heap, (-gain, a))
            continue
        chosen.append(a)
        need[cells[a]] = np.maximum(need[cells[a]] - 1, 0)
    return chosen


def select_references(points: dict[int, np.ndarray], cover: int, cell_m: float) -> list[int]:
    """The image ids (sorted) dense stereo takes as references, from the candidates' observed sparse
    points (eval.reconstruction.dense.seen_points): all candidates when cover is 0."""
    ids = sorted(points)
    if cover <= 0 or not ids:
        return ids
    cells, n = seen_cells([points[i] for i in ids], cell_m)
    return sorted(ids[a] for a in greedy_cover(cells, n, cover))
