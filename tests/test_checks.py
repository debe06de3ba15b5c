"""``_checks.py``: the one validation of vertex selections (index lists and boolean masks).

``_checks`` is private to the engine; ``vertex_indices``, ``as_indices`` and ``as_mask`` are its
interface to the other engine modules, tested here through the module.
"""

from __future__ import annotations

import numpy as np
from falloff.engine import RegionError
from falloff.engine import _checks as C


def test_vertex_indices_reads_every_way_of_naming_vertices():
    expect = [1, 3, 4]
    for selection in ([4, 1, 3, 3], (3, 1, 4), {1, 3, 4}, frozenset({4, 1, 3})):
        got = C.vertex_indices(selection, 6)
        assert got.dtype == np.int64 and got.tolist() == expect, selection
    assert C.vertex_indices(range(1, 5, 3), 6).tolist() == [1, 4]
    assert C.vertex_indices(np.array([4.0, 1.0]), 6).tolist() == [1, 4]  # integral floats
    assert C.vertex_indices(np.array([[1, 4], [3, 1]], dtype=np.uint8), 6).tolist() == expect  # flattened
    mask = np.zeros(6, dtype=bool)
    mask[expect] = True
    assert C.vertex_indices(mask, 6).tolist() == expect
    assert C.vertex_indices(None, 6).tolist() == [] and C.vertex_indices([], 6).dtype == np.int64


def test_vertex_indices_keeps_the_callers_order_when_asked():
    assert C.vertex_indices([4, 1, 4, 0], 6, unique=False).tolist() == [4, 1, 4, 0]


def test_vertex_indices_without_n_checks_only_the_sign_and_integrality(raises):
    assert C.vertex_indices([10**12], None).tolist() == [10**12]
    assert C.vertex_indices(np.ones(7, dtype=bool), None).tolist() == list(range(7))
    with raises(RegionError, "negative"):
        C.vertex_indices([-1], None)


def test_vertex_indices_refuses_out_of_range_without_wrapping(raises):
    with raises(RegionError, "focal", "index 6", "0..5"):
        C.vertex_indices([0, 6], 6, "focal")
    with raises(RegionError, "-1", "negative"):
        C.vertex_indices([2, -1], 6)
    # 2**64 - 1 wraps to -1 (the last vertex) in int64: it is checked in its own dtype first.
    with raises(RegionError, str(2**64 - 1), "out of range"):
        C.vertex_indices(np.array([2**64 - 1], dtype=np.uint64), 6)
    with raises(RegionError, "64-bit"):
        C.vertex_indices(np.array([2**63], dtype=np.uint64), None)


def test_vertex_indices_refuses_what_is_not_an_index(raises):
    for bad in ([1.5], [np.nan], [np.inf], ["a", "b"], [1 + 2j]):
        with raises(RegionError, "selection", "integers", "bool mask"):
            C.vertex_indices(bad, 6, "selection")
    with raises(RegionError, "flat list"):
        C.vertex_indices([[1, 2], [3]], 6)  # ragged
    with raises(RegionError, "integers"):
        C.vertex_indices({1, "a"}, 6)  # a set that cannot be sorted


def test_vertex_indices_refuses_a_mask_of_the_wrong_shape_or_dtype(raises):
    with raises(RegionError, "5 entries", "6 vertices"):
        C.vertex_indices(np.ones(5, dtype=bool), 6)
    with raises(RegionError, "one-dimensional", "(2, 3)"):
        C.vertex_indices(np.ones((2, 3), dtype=bool), 6)
    # A mask cast to numbers would select vertices {0, 1}: refused, with both ways out named.
    with raises(RegionError, "astype(bool)", "flatnonzero"):
        C.vertex_indices(np.array([1, 0, 1, 1, 0, 0], dtype=float), 6)
    # Two entries are an ordinary index list.
    assert C.vertex_indices([1, 0], 6).tolist() == [0, 1]


def test_as_indices_and_as_mask_are_each_others_inverse():
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(1, 40))
        mask = rng.random(n) < 0.4
        idx = np.flatnonzero(mask)
        np.testing.assert_array_equal(C.as_mask(idx, n), mask)
        np.testing.assert_array_equal(C.as_indices(mask, n), idx)
        np.testing.assert_array_equal(C.as_mask(C.as_indices(mask, n), n), mask)


def test_as_mask_validates_like_vertex_indices(raises):
    with raises(RegionError, "falloff", "out of range"):
        C.as_mask([9], 6, "falloff")
    with raises(RegionError, "falloff", "out of range"):
        C.as_indices([9], 6, "falloff")
