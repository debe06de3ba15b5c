"""Graph queries shared by every point set with edges (a Mesh, a NURBS control net).

Both build a symmetric (n, n) CSR matrix of edge lengths; these functions answer the questions
that only need its pattern, so the two point sets answer them the same way.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


def adjacency_pattern(graph: sp.csr_matrix) -> sp.csr_matrix:
    """(n, n) CSR pattern of ``graph`` (int8 ones): row i's ``indices`` are i's neighbours."""
    g = graph.copy()
    g.data = np.ones_like(g.data, dtype=np.int8)
    return g


def point_neighbors(adjacency: sp.csr_matrix, i: int) -> np.ndarray:
    """(k,) indices of the points sharing an edge with point ``i``."""
    return adjacency.indices[adjacency.indptr[i] : adjacency.indptr[i + 1]]


def neighbor_pairs(adjacency: sp.csr_matrix, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All (point, neighbour) pairs of the given points, vectorized, in O(their degree).

    Parameters
    ----------
    adjacency : (n, n) CSR pattern (see :func:`adjacency_pattern`)
    indices : (m,) int point indices

    Returns
    -------
    rows, cols : (k,) int64
        ``cols[j]`` is a neighbour of ``rows[j]``; rows are taken from ``indices``.
    """
    idx = np.asarray(indices, dtype=np.int64).reshape(-1)
    starts = adjacency.indptr[idx]
    counts = adjacency.indptr[idx + 1] - starts
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    rows = np.repeat(idx, counts)
    # positions starts[i] .. starts[i] + counts[i] - 1 for each i, without a Python loop
    offsets = np.repeat(starts - np.cumsum(np.r_[0, counts[:-1]]), counts)
    return rows, adjacency.indices[offsets + np.arange(total)].astype(np.int64)


class EdgeGraph:
    """Neighbour and part queries for a point set with edges, answered from its ``graph``.

    A Mesh and a NURBS control net both inherit it: each defines ``graph``, the (n, n)
    symmetric CSR matrix of its edge lengths, and gets the rest from here, cached.
    """

    graph: sp.csr_matrix

    @cached_property
    def adjacency(self) -> sp.csr_matrix:
        """(n, n) CSR adjacency pattern; row i's ``indices`` are the neighbours of point i."""
        return adjacency_pattern(self.graph)

    def neighbors(self, i: int) -> np.ndarray:
        """(k,) indices of the points sharing an edge with point ``i``."""
        return point_neighbors(self.adjacency, i)

    def neighbors_of(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """All (point, neighbour) pairs for the given points, vectorized, in O(their degree).

        Returns
        -------
        rows, cols : (k,) int64
            ``cols[j]`` is a neighbour of ``rows[j]``; rows are taken from ``indices``.
        """
        return neighbor_pairs(self.adjacency, indices)

    @cached_property
    def _components(self) -> tuple[int, np.ndarray]:
        return connected_components(self.adjacency, directed=False)

    @property
    def components(self) -> np.ndarray:
        """(n,) connected-part label of each point (an isolated point is a part of its own)."""
        return self._components[1]

    @property
    def n_components(self) -> int:
        """Number of connected parts of the edge graph (an isolated point is one)."""
        return int(self._components[0])

    @cached_property
    def component_sizes(self) -> np.ndarray:
        """(n_components,) number of points in each connected part."""
        return np.bincount(self.components, minlength=self.n_components)
