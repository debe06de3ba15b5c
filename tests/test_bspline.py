"""``bspline.py``: knot vectors, Greville abscissae and B-spline basis functions.

Expected values are written by hand (knot vectors, Greville averages, Bernstein polynomials) or
come from the textbook Cox-de Boor recursion written out below (The NURBS Book, A2.2).
"""

from __future__ import annotations

from math import comb

import numpy as np
import pytest
from falloff.engine import NurbsError
from falloff.engine import bspline as B

# A cubic with a double interior knot and a domain that does not start at 0.
KNOTS = np.array([1.0, 1, 1, 1, 1.5, 2.5, 2.5, 4, 4, 4, 4])
DEGREE = 3
N = len(KNOTS) - DEGREE - 1  # 7 control points


def cox_de_boor(x: float, t: np.ndarray, p: int) -> np.ndarray:
    """All n basis values N_i(x), by the recursion on the span t[k] <= x < t[k+1] (the last span at the end)."""
    n = len(t) - p - 1
    k = n - 1 if x >= t[n] else int(np.searchsorted(t, x, side="right") - 1)
    N = np.zeros(p + 1)
    N[0] = 1.0
    left, right = np.zeros(p + 1), np.zeros(p + 1)
    for j in range(1, p + 1):
        left[j], right[j] = x - t[k + 1 - j], t[k + j] - x
        saved = 0.0
        for r in range(j):
            temp = N[r] / (right[r + 1] + left[j - r])
            N[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        N[j] = saved
    out = np.zeros(n)
    out[k - p : k + 1] = N
    return out


def test_clamped_uniform_counts_knot_spans():
    assert B.clamped_uniform(5, 3).tolist() == [0, 0, 0, 0, 1, 2, 2, 2, 2]
    assert B.clamped_uniform(4, 3).tolist() == [0, 0, 0, 0, 1, 1, 1, 1]  # one span: a Bezier curve
    assert B.clamped_uniform(3, 1).tolist() == [0, 0, 1, 2, 2]


def test_check_degree_accepts_whole_numbers_and_names_the_fix(raises):
    assert B.check_degree(3, 4, "u") == 3 and B.check_degree(2.0, 4, "u") == 2
    with raises(NurbsError, "u degree", "integer"):
        B.check_degree("cubic", 4, "u")
    with raises(NurbsError, "whole number"):
        B.check_degree(2.5, 4, "u")
    with raises(NurbsError, ">= 1"):
        B.check_degree(0, 4, "u")
    with raises(NurbsError, "at least 4 control points", "lower the degree to 2"):
        B.check_degree(3, 3, "v")


def test_check_knots_fills_in_clamped_uniform_and_rhinos_short_form():
    t = B.check_knots(None, 5, 3, "u")
    assert t.tolist() == [0, 0, 0, 0, 1, 2, 2, 2, 2] and not t.flags.writeable
    short = B.check_knots([0, 0, 0, 1, 2, 2, 2], 5, 3, "u")  # OpenNURBS: n + degree - 1 knots
    assert short.tolist() == t.tolist() and not short.flags.writeable
    assert B.check_knots(KNOTS, N, DEGREE, "u").tolist() == KNOTS.tolist()


@pytest.mark.parametrize(
    ("knots", "n", "degree", "words"),
    [
        ([0, 0, 0, 1, 1, 1], 5, 3, ("need 9 knots", "7 in rhino's form", "knots=none")),
        ([0, 0, 0, 0, np.nan, 2, 2, 2, 2], 5, 3, ("finite",)),
        ([0, 0, 0, 0, 2, 1, 2, 2, 2], 5, 3, ("must not decrease", "knot 5")),
        ([0, 0, 0, 0, 0, 0, 0, 0, 0], 5, 3, ("empty domain",)),
        ([0, 0, 1, 1, 1, 2, 2], 6, 2, ("repeated 3 times", "at most 2")),  # Rhino's form, 6 points
        ("abc", 5, 3, ("list of numbers",)),
    ],
)
def test_check_knots_refuses_broken_vectors(raises, knots, n, degree, words):
    with raises(NurbsError, *words):
        B.check_knots(knots, n, degree, "u")


def test_domain_is_between_knot_degree_and_knot_n():
    assert B.domain(KNOTS, DEGREE) == (1.0, 4.0)
    assert B.domain(np.arange(9.0), 3) == (3.0, 5.0)  # unclamped: t[3], t[5]


def test_greville_abscissae_by_hand():
    # mean of three knots after each control point's own
    expect = [1, 1 + 0.5 / 3, (1 + 1.5 + 2.5) / 3, (1.5 + 5) / 3, (5 + 4) / 3, (2.5 + 8) / 3, 4]
    np.testing.assert_allclose(B.greville(KNOTS, DEGREE), expect, rtol=1e-15)
    # Unclamped 0..8: raw averages 2, 3, 4, 5, 6 are moved onto the domain [3, 5].
    np.testing.assert_array_equal(B.greville(np.arange(9.0), 3), [3, 3, 4, 5, 5])


def test_check_parameters_takes_a_hair_outside_as_the_end(raises):
    got = B.check_parameters([1 - 1e-13, 2.0, 4 + 1e-13], KNOTS, DEGREE, "u")
    assert got.tolist() == [1.0, 2.0, 4.0]
    for bad in ([0.99], [4.01], [np.nan]):
        with raises(NurbsError, "u must lie", "[1, 4]"):
            B.check_parameters(bad, KNOTS, DEGREE, "u")
    with raises(NurbsError, "numbers"):
        B.check_parameters(["a"], KNOTS, DEGREE, "u")


def test_basis_on_one_span_is_bernstein():
    x = np.linspace(0, 1, 11)
    cols, vals = B.basis(x, B.clamped_uniform(4, 3), 3)
    assert cols.tolist() == [[0, 1, 2, 3]] * 11
    bern = np.array([[comb(3, i) * u**i * (1 - u) ** (3 - i) for i in range(4)] for u in x])
    np.testing.assert_allclose(vals, bern, atol=1e-15)


def test_basis_matches_cox_de_boor_with_repeated_knots():
    x = np.r_[np.linspace(1, 4, 61), 1.5, 2.5]  # knots and the domain's ends included
    cols, vals = B.basis(x, KNOTS, DEGREE)
    assert cols.shape == vals.shape == (len(x), DEGREE + 1) and cols.dtype == np.int64
    for r, xr in enumerate(x):
        dense = np.zeros(N)
        dense[cols[r]] = vals[r]
        np.testing.assert_allclose(dense, cox_de_boor(xr, KNOTS, DEGREE), atol=1e-14, err_msg=str(xr))
    np.testing.assert_allclose(vals.sum(axis=1), 1.0, atol=1e-14)
    empty_cols, empty_vals = B.basis(np.zeros(0), KNOTS, DEGREE)
    assert empty_cols.shape == empty_vals.shape == (0, 4)


def test_dense_basis_matches_cox_de_boor():
    x = np.linspace(1, 4, 13)
    expect = np.array([cox_de_boor(v, KNOTS, DEGREE) for v in x])
    np.testing.assert_allclose(B.dense_basis(x, KNOTS, DEGREE), expect, atol=1e-14)
