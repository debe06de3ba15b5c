"""Warp curves: endpoints, monotonicity, range, the closed forms, and saving."""

from __future__ import annotations

import json

import numpy as np
import pytest
from falloff.engine import Warp, WarpError
from hypothesis import given, settings
from hypothesis import strategies as st

X = np.linspace(0, 1, 1001)


def test_linear_is_identity():
    assert np.allclose(Warp.linear()(X), X)


def test_cubic_is_smoothstep_with_flat_ends():
    w = Warp.cubic()
    assert np.allclose(w(X), 3 * X**2 - 2 * X**3)
    assert w(0.25) == pytest.approx(0.15625) and w(0.5) == pytest.approx(0.5)
    slope = np.gradient(w(X), X)
    assert abs(slope[0]) < 1e-2 and abs(slope[-1]) < 1e-2 and slope[500] == pytest.approx(1.5, abs=1e-3)


def test_bspline_has_linear_precision_and_clamped_ends():
    # control points on the diagonal: a B-spline reproduces straight lines exactly
    line = Warp.bspline([(0, 0), (1 / 3, 1 / 3), (2 / 3, 2 / 3), (1, 1)])
    assert np.allclose(line(X), X, atol=1e-6)
    ease = Warp.bspline()  # default: the cubic Bezier ease (0,0),(1/3,0),(2/3,1),(1,1)
    assert ease(0.0) == 0.0 and ease(1.0) == 1.0
    # Bezier with these points: x(t) = t, y(t) = 3t^2 - 2t^3, the same curve as the cubic warp
    assert np.allclose(ease(X), 3 * X**2 - 2 * X**3, atol=1e-6)
    bump = Warp.bspline([(0, 0.2), (0.5, 1.0), (1, 0.4)])
    assert bump(0.0) == pytest.approx(0.2) and bump(1.0) == pytest.approx(0.4)
    # quadratic Bezier: at t = 1/2, x = 0.5 and y = (0.2 + 2 * 1.0 + 0.4) / 4
    assert bump(0.5) == pytest.approx(0.65, abs=1e-6)


def test_custom_passes_through_points_without_overshoot():
    pts = [(0, 0), (0.2, 0.05), (0.5, 0.5), (0.6, 0.95), (1, 1)]
    w = Warp.custom(pts)
    for x, y in pts:
        assert w(x) == pytest.approx(y)
    vals = w(X)
    assert (np.diff(vals) >= -1e-12).all()  # monotone data -> monotone curve (PCHIP)
    assert vals.min() >= 0 and vals.max() <= 1


def test_custom_holds_end_values_outside_its_points():
    w = Warp.custom([(0.2, 0.1), (0.8, 0.9)])
    assert w(0.0) == pytest.approx(0.1) and w(1.0) == pytest.approx(0.9)


@pytest.mark.parametrize("kind", ["linear", "cubic", "bspline", "custom"])
def test_round_trip_through_json(kind):
    w = getattr(Warp, kind)()
    back = Warp.from_dict(json.loads(json.dumps(w.to_dict())))
    assert back == w and np.array_equal(back(X), w(X))


@pytest.mark.parametrize(
    "maker, points, words",
    [
        (Warp.custom, [(0, 0), (0.5, 1.5), (1, 1)], r"\[0, 1\]"),
        (Warp.custom, [(0, 0), (0.5, 0.5), (0.5, 0.6), (1, 1)], "increasing"),
        (Warp.bspline, [(0.1, 0), (1, 1)], "x = 0"),
        (Warp.custom, [(0, 0)], "at least 2"),
        (Warp.custom, [[0, 0, 0]], "shape"),
        (Warp.custom, [(0, np.nan), (1, 1)], "finite"),
    ],
)
def test_bad_points_are_clear_errors(maker, points, words):
    with pytest.raises(WarpError, match=words):
        maker(points)


def test_unknown_kind():
    with pytest.raises(WarpError, match="choose one of"):
        Warp("spline")
    with pytest.raises(WarpError):
        Warp.from_dict({"points": []})


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1)), min_size=2, max_size=8),
    st.sampled_from(["bspline", "custom"]),
)
def test_every_warp_maps_unit_interval_into_itself(raw, kind):
    pts = sorted(raw)
    if kind == "custom":
        xs = np.unique([p[0] for p in pts])
        xs = xs[np.r_[True, np.diff(xs) >= 1e-6]]
        if len(xs) < 2:
            return
        pts = [(x, dict(pts)[x]) for x in xs]
    else:
        pts = [(0.0, pts[0][1]), *pts[1:-1], (1.0, pts[-1][1])]
    w = Warp(kind, pts)
    vals = w(np.r_[X, -0.5, 1.5])
    assert np.isfinite(vals).all() and vals.min() >= 0 and vals.max() <= 1
