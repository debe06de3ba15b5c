"""engine/weights.py: the weights cache and the correction arithmetic, against hand values."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from falloff.engine import Deformer, Mesh, RigError
from falloff.engine.weights import WeightsCache, laplacian_smooth, shifted_corrections

from .geometry import grid


def _path(n: int) -> sp.csr_matrix:
    """Adjacency of the path 0 - 1 - ... - n-1."""
    i = np.arange(n - 1)
    a = sp.coo_matrix((np.ones(n - 1), (i, i + 1)), shape=(n, n))
    return (a + a.T).tocsr()


def test_smoothing_moves_towards_the_neighbours_mean():
    w = np.array([0.0, 1.0, 0.0, 0.5])
    # vertex 1: neighbours 0 and 2 (mean 0): 0.5 * 1 + 0.5 * 0 = 0.5; vertex 3: neighbour 2 (0): 0.25
    np.testing.assert_allclose(laplacian_smooth(_path(4), w, np.array([1, 3]), 0.5, 1), [0.5, 0.25])
    # two iterations on vertex 1 alone: 1 -> 0.5 -> 0.25 (its neighbours stay 0)
    np.testing.assert_allclose(laplacian_smooth(_path(4), w, np.array([1]), 0.5, 2), [0.25])
    assert w[1] == 1.0  # the input is not changed


def test_an_isolated_vertex_keeps_its_weight():
    adj = sp.csr_matrix((3, 3))
    np.testing.assert_allclose(laplacian_smooth(adj, np.array([0.2, 0.7, 0.1]), np.array([1]), 1.0, 3), [0.7])


def test_added_weights_change_overrides_where_they_exist_else_offsets():
    offsets = (np.array([2]), np.array([0.1]))
    overrides = (np.array([5]), np.array([0.9]))
    ovr, off = shifted_corrections(offsets, overrides, np.array([2, 3, 5]), np.array([0.2, -0.3, 0.3]))
    np.testing.assert_array_equal(ovr[0], [5])
    np.testing.assert_allclose(ovr[1], [1.0])  # 0.9 + 0.3 clipped to 1
    np.testing.assert_array_equal(off[0], [2, 3])
    np.testing.assert_allclose(off[1], [0.3, -0.3])  # 0.1 + 0.2, and a fresh offset


def test_the_cache_computes_once_per_state_and_keeps_undo_boundaries():
    v, f, col, _ = grid(6, 6)
    mesh = Mesh(v, f)
    d = Deformer("d", focal=col == 0, falloff=(col > 0) & (col < 4), metric="edges")
    cache = WeightsCache(cache_size=1, keep_size=1)
    first = cache.weights_of(d, mesh)
    np.testing.assert_array_equal(first, d.weights(mesh))
    assert not first.flags.writeable
    assert cache.weights_of(d, mesh) is first and cache.stats == {"computed": 1, "reused": 1}
    cache.keep(d)  # an undo step begins here
    d.falloff = (col > 0) & (col < 3)
    cache.weights_of(d, mesh)  # pushes the first state out of the one-slot recent cache
    d.falloff = (col > 0) & (col < 4)
    assert cache.weights_of(d, mesh) is first  # found among the kept boundaries, not recomputed
    assert cache.stats["computed"] == 2
    cache.prune([])
    cache.weights_of(d, mesh)
    assert cache.stats["computed"] == 3


def test_installed_weights_must_fit():
    d = Deformer("d", focal=[0], falloff=[1])
    with pytest.raises(RigError, match=r"shape \(4,\)"):
        WeightsCache().install(d, np.zeros(3), 4)
