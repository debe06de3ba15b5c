"""Knot vectors and B-spline basis functions, one parameter direction at a time.

The evaluator is :meth:`scipy.interpolate.BSpline.design_matrix` (de Boor's recursion, compiled,
maintained with scipy): it returns the (m, n) matrix of basis values N_i(x) at m parameters, a
sparse matrix with exactly ``degree + 1`` entries per row. Rational curves and surfaces are
evaluated in homogeneous coordinates on top of it (:mod:`falloff.engine.nurbs`). It was chosen
over geomdl and rhino3dm's ``PointAt`` by measurement (``bench/bench_nurbs.py``: the same points
to 1e-15, and 2-3 orders of magnitude faster on a tessellation, because it is vectorized).

Knot vectors are the full form of n + degree + 1 values (as scipy, geomdl and most textbooks
write them). OpenNURBS (Rhino, ``.3dm``) stores n + degree - 1 values, without the two
"superfluous" end knots; :func:`check_knots` accepts that form too and adds them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.interpolate import BSpline

from .errors import NurbsError

# Parameters this close outside the domain (relative to its length) are taken as the end.
_DOMAIN_TOL = 1e-12


def clamped_uniform(n: int, degree: int) -> np.ndarray:
    """The clamped uniform knot vector of ``n`` control points, on the domain [0, n - degree].

    Each interior knot is one unit from the next, so the parameter counts knot spans (as Rhino's
    default for a surface made from control points).

    Returns
    -------
    (n + degree + 1,) float64
    """
    spans = n - degree
    return np.r_[np.zeros(degree), np.arange(spans + 1, dtype=np.float64), np.full(degree, float(spans))]


def check_degree(degree: Any, n: int, what: str) -> int:
    """A valid degree for ``n`` control points along one direction, or :class:`NurbsError`."""
    try:
        p = int(degree)
    except (TypeError, ValueError):
        raise NurbsError(f"{what} degree must be an integer such as 3, got {degree!r}") from None
    if p != degree or p < 1:
        raise NurbsError(f"{what} degree must be a whole number >= 1 (1 linear, 2 quadratic, 3 cubic), got {degree!r}")
    if n < p + 1:
        raise NurbsError(
            f"{what}: degree {p} needs at least {p + 1} control points, got {n}; "
            f"add control points or lower the degree to {max(n - 1, 1)}"
        )
    return p


def check_knots(knots: Any, n: int, degree: int, what: str) -> np.ndarray:
    """Validate a knot vector for ``n`` control points of ``degree``; None gives :func:`clamped_uniform`.

    Parameters
    ----------
    knots : (n + degree + 1,) or (n + degree - 1,) array_like, or None
        Non-decreasing finite values; the shorter OpenNURBS form gets its end knots repeated.
    n, degree : int
    what : str
        Names the direction in messages ("u", "v", "curve").

    Returns
    -------
    (n + degree + 1,) float64, read-only

    Raises
    ------
    NurbsError
        Wrong length, NaN, decreasing values, an interior knot repeated more than ``degree``
        times, or an empty domain; each message says what a valid vector looks like.
    """
    if knots is None:
        t = clamped_uniform(n, degree)
        t.setflags(write=False)
        return t
    try:
        t = np.array(knots, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise NurbsError(f"{what} knots must be a list of numbers") from None
    full = n + degree + 1
    if len(t) == full - 2 and len(t) >= 2:
        t = np.r_[t[0], t, t[-1]]  # OpenNURBS form: add the superfluous end knots
    if len(t) != full:
        raise NurbsError(
            f"{what} knots: {n} control points of degree {degree} need {full} knots "
            f"(or {full - 2} in Rhino's form), got {len(t)}; pass knots=None for a clamped uniform vector"
        )
    if not np.isfinite(t).all():
        raise NurbsError(f"{what} knots must be finite numbers (no NaN or inf)")
    if np.any(np.diff(t) < 0):
        i = int(np.flatnonzero(np.diff(t) < 0)[0])
        raise NurbsError(f"{what} knots must not decrease: knot {i + 1} ({t[i + 1]:g}) is below knot {i} ({t[i]:g})")
    lo, hi = t[degree], t[n]
    if not hi > lo:
        raise NurbsError(f"{what} knots give an empty domain [{lo:g}, {hi:g}]: knots {degree} and {n} must differ")
    inner = t[degree + 1 : n]
    if len(inner):
        _, counts = np.unique(inner, return_counts=True)
        if counts.max() > degree:
            raise NurbsError(
                f"{what} knots: an interior knot is repeated {int(counts.max())} times, more than the degree "
                f"({degree}), which breaks the curve apart; repeat interior knots at most {degree} times"
            )
    t.setflags(write=False)
    return t


def domain(knots: np.ndarray, degree: int) -> tuple[float, float]:
    """The parameter interval [knots[degree], knots[n]] where the spline is defined."""
    n = len(knots) - degree - 1
    return float(knots[degree]), float(knots[n])


def greville(knots: np.ndarray, degree: int) -> np.ndarray:
    """Greville abscissae: g_i = mean(knots[i + 1 : i + degree + 1]), where control point i has most pull.

    They lie in the domain for clamped vectors; for unclamped ones the end values are moved onto
    the domain's ends (the nearest place the spline exists).

    Returns
    -------
    (n,) float64, non-decreasing
    """
    n = len(knots) - degree - 1
    windows = np.lib.stride_tricks.sliding_window_view(knots[1:], degree)[:n]
    lo, hi = domain(knots, degree)
    return np.clip(windows.mean(axis=1), lo, hi)


def check_parameters(x: Any, knots: np.ndarray, degree: int, what: str) -> np.ndarray:
    """Parameters as float64, checked to lie in the domain (a hair outside is taken as the end)."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise NurbsError(f"{what} must be numbers") from None
    lo, hi = domain(knots, degree)
    tol = _DOMAIN_TOL * (hi - lo)
    if not np.isfinite(arr).all() or arr.min(initial=lo) < lo - tol or arr.max(initial=hi) > hi + tol:
        raise NurbsError(f"{what} must lie in the knots' domain [{lo:g}, {hi:g}]")
    return np.clip(arr, lo, hi)


def basis(x: np.ndarray, knots: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Non-zero basis values at each parameter.

    Parameters
    ----------
    x : (m,) float64
        Parameters in the domain (see :func:`check_parameters`).

    Returns
    -------
    columns : (m, degree + 1) int64
        Which control points each row's values belong to.
    values : (m, degree + 1) float64
        N_i(x); each row sums to 1.
    """
    x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1)
    k = degree + 1
    if not len(x):
        return np.zeros((0, k), dtype=np.int64), np.zeros((0, k))
    B = BSpline.design_matrix(x, np.asarray(knots), degree)
    counts = np.diff(B.indptr)
    if np.all(counts == k):
        return B.indices.reshape(-1, k).astype(np.int64), B.data.reshape(-1, k)
    # scipy drops no entries today; should a row come back short, take it densely.
    dense = B.toarray()
    start = np.clip(np.argmax(dense > 0, axis=1), 0, dense.shape[1] - k)
    cols = start[:, None] + np.arange(k)[None, :]
    return cols.astype(np.int64), np.take_along_axis(dense, cols, axis=1)


def dense_basis(x: np.ndarray, knots: np.ndarray, degree: int) -> np.ndarray:
    """(m, n) basis matrix N_i(x_j), dense (for tensor-product grids)."""
    x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1)
    return BSpline.design_matrix(x, np.asarray(knots), degree).toarray()
