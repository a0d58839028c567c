"""The reference subset of dense stereo (eval.reconstruction.dense_refs): every cell keeps its cover, redundancy goes."""

import numpy as np
import pytest

from eval.reconstruction.dense_refs import greedy_cover, seen_cells


def _strip_views(n_views=30, width=10, step=2, n_cells=80):
    """Views along a strip, each seeing `width` consecutive cells, `step` cells apart: each cell is
    seen by about width/step views."""
    return [np.arange(s, min(s + width, n_cells)) for s in range(0, n_cells - width + 1, step)][:n_views], n_cells


@pytest.mark.parametrize("cover", [1, 2, 3])
def test_every_cell_keeps_its_cover_with_fewer_references(cover):
    cells, n = _strip_views()
    chosen = greedy_cover(cells, n, cover)
    seen = np.zeros(n, int)
    for c in cells:
        seen[c] += 1
    got = np.zeros(n, int)
    for a in chosen:
        got[cells[a]] += 1
    assert np.all(got >= np.minimum(seen, cover))
    assert len(chosen) == len(set(chosen))
    assert len(chosen) < len(cells)                       # about 5 views see each cell: some are spare
    assert len(chosen) <= cover * len(cells) // 2


def test_a_cell_seen_once_keeps_its_only_view_and_order_is_deterministic():
    cells = [np.array([0, 1, 2]), np.array([1, 2, 3]), np.array([3, 4]), np.array([5]), np.array([0, 1, 2, 3, 4])]
    chosen = greedy_cover(cells, 6, 1)
    assert 3 in chosen                                     # cell 5 is seen by view 3 only
    assert chosen[0] == 4                                  # the most cells first
    assert sorted(chosen) == [3, 4]
    assert greedy_cover(cells, 6, 1) == chosen
    assert greedy_cover(cells, 6, 2) == greedy_cover(cells, 6, 2)


def test_ties_go_to_the_lower_index():
    cells = [np.array([0, 1]), np.array([2, 3]), np.array([0, 1])]
    assert greedy_cover(cells, 4, 1) == [0, 1]


def test_no_cells_no_references():
    assert greedy_cover([np.zeros(0, np.int64)] * 3, 0, 2) == []


def test_seen_cells_groups_points_by_cell():
    xyz = np.array([[0.1, 0.1, 0], [0.4, 0.2, 0], [1.2, 0.1, 0], [5, 5, 5]])
    cells, n = seen_cells([xyz[[0, 1, 2]], xyz[[2, 3]], np.zeros((0, 3))], 1.0)
    assert n == 3
    assert len(cells[0]) == 2 and len(cells[1]) == 2 and len(cells[2]) == 0
    assert len(np.intersect1d(cells[0], cells[1])) == 1   # the point at x 1.2 in both
