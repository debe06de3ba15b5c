"""engine/corrections.py: the patent's weight correction (offsets, overrides, smoothing), against hand values."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from falloff.engine import RegionError
from falloff.engine.corrections import (
    apply_corrections,
    check_deltas,
    check_strength,
    correction_pairs,
    laplacian_smooth,
    override_values,
    shifted_corrections,
    without,
)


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


def test_pairs_from_a_mapping_or_a_pair_are_sorted_and_the_last_value_of_a_repeat_wins():
    i, v = correction_pairs({7: 0.5, 2: 0.25}, "offsets")
    np.testing.assert_array_equal(i, [2, 7])
    np.testing.assert_array_equal(v, [0.25, 0.5])
    i, v = correction_pairs(([4, 1, 4], [0.1, 0.2, 0.3]), "overrides")
    np.testing.assert_array_equal(i, [1, 4])
    np.testing.assert_array_equal(v, [0.2, 0.3])
    i, v = correction_pairs(([3, 5], 0.7), "offsets")  # one value for every index
    np.testing.assert_array_equal(v, [0.7, 0.7])
    assert correction_pairs(None, "offsets")[0].size == 0


@pytest.mark.parametrize(
    ("value", "words"),
    [
        (([1.5], [0.1]), "integers"),
        (([1, 2], [0.1, 0.2, 0.3]), "2 indices but 3 values"),
        (([1], [np.nan]), "finite"),
        ("junk", "dict"),
    ],
)
def test_bad_pairs_name_what_is_wrong(value, words):
    with pytest.raises(RegionError, match=words):
        correction_pairs(value, "offsets")


def test_offsets_add_then_overrides_replace_then_the_result_is_clamped():
    out = np.array([0.5, 0.5, 0.5, 0.9])
    got = apply_corrections(out, (np.array([0, 1, 3]), np.array([0.25, 0.2, 0.3])), (np.array([1]), np.array([0.0])))
    assert got is out
    np.testing.assert_allclose(out, [0.75, 0.0, 0.5, 1.0])  # 0.9 + 0.3 clamped to 1


def test_clamping_only_the_touched_entries_gives_the_same_weights():
    rng = np.random.default_rng(3)
    base = np.zeros(50)
    touched = (np.array([2, 5, 9]), np.array([10, 11, 30, 31]))
    base[touched[0]] = 1.4  # a limit above 1
    base[touched[1]] = rng.uniform(-0.5, 1.5, 4)
    offsets = (np.array([5, 11, 40]), np.array([-2.0, 0.3, 1.7]))
    overrides = (np.array([9, 30, 41]), np.array([0.5, 1.0, 0.0]))
    full = apply_corrections(base.copy(), offsets, overrides)
    part = apply_corrections(base.copy(), offsets, overrides, touched=touched)
    np.testing.assert_array_equal(part, full)
    # by hand: 1.4 -> 1; 1.4 - 2 -> 0; overridden 0.5; an untouched 0 + 1.7 -> 1
    assert part[2] == 1.0 and part[5] == 0.0 and part[9] == 0.5 and part[40] == 1.0


def test_without_removes_the_given_indices_or_everything():
    pairs = (np.array([1, 4, 6]), np.array([0.1, 0.4, 0.6]))
    i, v = without(pairs, [4, 9])
    np.testing.assert_array_equal(i, [1, 6])
    np.testing.assert_array_equal(v, [0.1, 0.6])
    assert without(pairs, None)[0].size == 0


def test_override_values_follow_the_callers_order():
    idx = np.array([2, 5, 9])  # the checked form of [9, 2, 5, 2]
    np.testing.assert_array_equal(override_values([9, 2, 5, 2], idx, [0.9, 0.2, 0.5, 0.3]), [0.3, 0.5, 0.9])
    np.testing.assert_array_equal(override_values([9, 2, 5], idx, 0.4), [0.4, 0.4, 0.4])
    mask = np.zeros(10, dtype=bool)
    mask[idx] = True
    np.testing.assert_array_equal(override_values(mask, idx, [0.1, 0.2, 0.3]), [0.1, 0.2, 0.3])
    with pytest.raises(RegionError, match="3 vertices but 2 values"):
        override_values(mask, idx, [0.1, 0.2])
    with pytest.raises(RegionError, match=r"\[0, 1\]"):
        override_values([9, 2, 5], idx, 1.5)


def test_deltas_and_strength_are_checked():
    np.testing.assert_array_equal(check_deltas(np.array([1, 2]), -0.25), [-0.25, -0.25])
    with pytest.raises(RegionError, match="2 vertices but 3 deltas"):
        check_deltas(np.array([1, 2]), [0.1, 0.2, 0.3])
    with pytest.raises(RegionError, match="finite"):
        check_deltas(np.array([1]), np.inf)
    assert check_strength(1) == 1.0
    with pytest.raises(RegionError, match=r"\[0, 1\]"):
        check_strength(1.5)
