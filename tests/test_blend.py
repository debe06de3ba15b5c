"""Blend modes on weight matrices; expected values worked out by hand or from the definitions."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine.blend import BLEND_MODES, BlendError, blend, rest_weight
from falloff.engine.errors import FalloffError
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

W = np.array(
    [
        [0.0, 0.0, 0.0],  # untouched vertex
        [0.5, 0.0, 0.0],  # one deformer, half weight
        [0.2, 0.2, 0.0],  # sum 0.4
        [1.0, 1.0, 0.0],  # sum 2
        [0.6, 0.3, 0.9],  # sum 1.8
        [0.25, 0.25, 0.5],  # already sums to 1
    ]
)


def test_modes():
    assert BLEND_MODES == ("normalize", "anchor", "none")


def test_none_returns_raw_copy():
    out = blend(W, "none")
    assert np.array_equal(out, W) and out is not W


def test_normalize_by_hand():
    out = blend(W, "normalize")
    expect = np.array(
        [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.5, 0.5, 0.0],
            [0.5, 0.5, 0.0],
            [1 / 3, 1 / 6, 1 / 2],
            [0.25, 0.25, 0.5],
        ]
    )
    np.testing.assert_allclose(out, expect, atol=1e-15)
    assert np.array_equal(W[0], [0, 0, 0])  # input untouched


def test_anchor_by_hand():
    out = blend(W, "anchor")
    expect = W.copy()
    expect[3] = [0.5, 0.5, 0.0]
    expect[4] = [1 / 3, 1 / 6, 1 / 2]
    np.testing.assert_allclose(out, expect, atol=1e-15)
    np.testing.assert_allclose(rest_weight(out), [1.0, 0.5, 0.6, 0.0, 0.0, 0.0], atol=1e-15)


def test_locked_column_is_kept_and_others_share_the_remainder():
    out = blend(W, "normalize", locked=[2])
    assert np.array_equal(out[:, 2], W[:, 2])  # bit-exact
    # Row 4: locked 0.9, remainder 0.1 shared 2:1 -> 0.0666.., 0.0333..
    np.testing.assert_allclose(out[4], [0.1 * 2 / 3, 0.1 / 3, 0.9], atol=1e-15)
    # Row 5: locked 0.5, remainder 0.5 shared 1:1.
    np.testing.assert_allclose(out[5], [0.25, 0.25, 0.5], atol=1e-15)
    # Row 2: nothing locked there, unlocked normalized to 1.
    np.testing.assert_allclose(out[2], [0.5, 0.5, 0.0], atol=1e-15)
    # The same with a bool mask.
    assert np.array_equal(blend(W, "normalize", locked=[False, False, True]), out)


def test_locked_sum_above_one_leaves_nothing_for_the_others():
    w = np.array([[0.7, 0.8, 0.4]])
    out = blend(w, "normalize", locked=[0, 1])
    assert np.array_equal(out, [[0.7, 0.8, 0.0]])


def test_anchor_with_locks():
    w = np.array([[0.6, 0.8, 0.2], [0.1, 0.1, 0.1]])
    out = blend(w, "anchor", locked=[0])
    np.testing.assert_allclose(out[0], [0.6, 0.4 * 0.8, 0.4 * 0.2], atol=1e-15)
    assert np.array_equal(out[1], w[1])  # sum below 1: kept


@settings(max_examples=60, deadline=None)
@given(
    w=hnp.arrays(
        np.float64, hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=6), elements=st.floats(0.0, 1.0)
    ),
    data=st.data(),
)
def test_properties(w, data):
    k = w.shape[1]
    locked = np.array(data.draw(st.lists(st.booleans(), min_size=k, max_size=k)))
    norm = blend(w, "normalize", locked=locked)
    anch = blend(w, "anchor", locked=locked)
    for out in (norm, anch):
        assert np.array_equal(out[:, locked], w[:, locked])
        assert np.all(out >= 0) and np.all(np.isfinite(out))
    free = ~locked
    fsum = w[:, free].sum(axis=1)
    lsum = w[:, locked].sum(axis=1)
    rows = (fsum > 1e-300) & (lsum <= 1.0)
    expect = np.where(rows, 1.0, norm.sum(axis=1))
    np.testing.assert_allclose(norm.sum(axis=1)[rows], expect[rows], rtol=1e-12)
    # Anchor: rows summing to at most 1 are untouched; others sum to max(1, locked sum).
    small = w.sum(axis=1) <= 1.0
    assert np.array_equal(anch[small], w[small])
    big = ~small & (fsum > 1e-300)
    np.testing.assert_allclose(anch[big].sum(axis=1), np.maximum(1.0, lsum[big]), rtol=1e-12)
    # Unlocked proportions are preserved.
    if free.sum() >= 2:
        a, b = np.flatnonzero(free)[:2]
        ok = (w[:, a] > 1e-150) & (w[:, b] > 1e-150) & (norm[:, b] > 1e-150)
        np.testing.assert_allclose(norm[ok, a] / norm[ok, b], w[ok, a] / w[ok, b], rtol=1e-9)


def test_normalized_rows_sum_to_one():
    rng = np.random.default_rng(3)
    w = rng.uniform(0, 1, size=(500, 5)) * (rng.uniform(size=(500, 5)) > 0.5)
    out = blend(w, "normalize")
    some = w.sum(axis=1) > 0
    np.testing.assert_allclose(out[some].sum(axis=1), 1.0, rtol=1e-14)
    assert np.all(out[~some] == 0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"weights": W, "mode": "average"},
        {"weights": W[0], "mode": "normalize"},
        {"weights": np.array([[np.nan, 0.0]]), "mode": "normalize"},
        {"weights": np.array([[-0.1, 0.0]]), "mode": "normalize"},
        {"weights": W, "mode": "normalize", "locked": [True]},
        {"weights": W, "mode": "normalize", "locked": [5]},
        {"weights": W, "mode": "normalize", "locked": [0.5]},
    ],
)
def test_errors(kwargs):
    with pytest.raises(BlendError) as info:
        blend(**kwargs)
    assert isinstance(info.value, FalloffError) and isinstance(info.value, ValueError)
