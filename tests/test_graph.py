"""engine/graph.py: neighbour queries on a hand-made graph whose answers are read off the drawing.

    0 --- 1 --- 2        3 (alone)
"""

import numpy as np
import scipy.sparse as sp
from falloff.engine.graph import adjacency_pattern, neighbor_pairs, point_neighbors


def _path_graph() -> sp.csr_matrix:
    e = np.array([[0, 1], [1, 2]])
    w = np.array([2.0, 3.0])
    return sp.coo_matrix((np.r_[w, w], (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(4, 4)).tocsr()


def test_adjacency_pattern_keeps_the_edges_and_drops_the_lengths():
    a = adjacency_pattern(_path_graph())
    assert a.dtype == np.int8
    assert a.toarray().tolist() == [[0, 1, 0, 0], [1, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 0]]


def test_point_neighbors():
    a = adjacency_pattern(_path_graph())
    assert sorted(point_neighbors(a, 1).tolist()) == [0, 2]
    assert point_neighbors(a, 0).tolist() == [1]
    assert point_neighbors(a, 3).tolist() == []


def test_neighbor_pairs_lists_every_pair_of_the_given_points():
    a = adjacency_pattern(_path_graph())
    rows, cols = neighbor_pairs(a, np.array([1, 3, 0]))
    assert rows.dtype == np.int64 and cols.dtype == np.int64
    assert sorted(zip(rows.tolist(), cols.tolist(), strict=True)) == [(0, 1), (1, 0), (1, 2)]
    rows, cols = neighbor_pairs(a, np.array([3]))
    assert rows.size == 0 and cols.size == 0
