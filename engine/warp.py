"""Warp curves: functions that reshape the raw weight W in [0, 1] (the patent's FIG. 6).

``Warp.linear()`` keeps W; ``Warp.cubic()`` is the smooth ease 3W^2 - 2W^3 (zero slope at both
ends, so the deformation blends in without a crease); ``Warp.bspline(points)`` is a clamped
B-spline over a control polygon; ``Warp.custom(points)`` interpolates user points with a
monotone-preserving cubic (PCHIP), so a rising set of points gives a rising curve with no
overshoot. Every warp maps [0, 1] into [0, 1], evaluates on arrays and round-trips through a
plain dict for saving.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.interpolate import BSpline, PchipInterpolator

from .errors import WarpError

KINDS = ("linear", "cubic", "bspline", "custom")

_DEFAULT_POINTS = {
    "linear": [(0.0, 0.0), (1.0, 1.0)],
    "cubic": [(0.0, 0.0), (1.0, 1.0)],
    # a cubic Bezier ease: the same end slopes (zero) as the cubic warp, editable
    "bspline": [(0.0, 0.0), (1 / 3, 0.0), (2 / 3, 1.0), (1.0, 1.0)],
    "custom": [(0.0, 0.0), (0.25, 0.1), (0.5, 0.5), (0.75, 0.9), (1.0, 1.0)],
}

_MIN_GAP = 1e-6  # custom points closer than this in x would make the interpolant's slopes overflow
_SAMPLES = 4097  # bspline: x(t) is inverted by dense sampling (error ~1e-7 for smooth curves)


def _check_points(points: Any, kind: str, min_points: int) -> np.ndarray:
    try:
        p = np.array(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise WarpError(f"{kind} warp points must be (k, 2) numbers (x, y)") from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise WarpError(f"{kind} warp points must have shape (k, 2), got {p.shape}")
    if len(p) < min_points:
        raise WarpError(f"a {kind} warp needs at least {min_points} points, got {len(p)}")
    if not np.isfinite(p).all():
        raise WarpError(f"{kind} warp points must be finite")
    if (p < 0).any() or (p > 1).any():
        raise WarpError(f"{kind} warp points must lie in [0, 1] x [0, 1]; move the points inside the grid")
    dx = np.diff(p[:, 0])
    if kind == "custom" and (dx < _MIN_GAP).any():
        raise WarpError(
            f"custom warp points need strictly increasing x (at least {_MIN_GAP:g} apart); sort them or merge "
            "points that sit on top of each other"
        )
    if kind == "bspline" and (dx < 0).any():
        raise WarpError("B-spline control points need non-decreasing x so the curve is a function of W")
    if kind == "bspline" and (p[0, 0] != 0.0 or p[-1, 0] != 1.0):
        raise WarpError("B-spline control polygon must start at x = 0 and end at x = 1")
    return p


class Warp:
    """A warp curve mapping the raw weight W in [0, 1] to [0, 1].

    Build one with :meth:`linear`, :meth:`cubic`, :meth:`bspline` or :meth:`custom`.
    Call it on a float or an array: ``Warp.cubic()(np.linspace(0, 1, 5))``.
    """

    __slots__ = ("_kind", "_points", "_fn")

    def __init__(self, kind: str = "linear", points: Any = None) -> None:
        if kind not in KINDS:
            raise WarpError(f"unknown warp {kind!r}; choose one of {', '.join(KINDS)}")
        self._kind = kind
        if kind in ("linear", "cubic"):
            self._points = np.array(_DEFAULT_POINTS[kind])
            self._fn = None
        elif kind == "bspline":
            p = _check_points(_DEFAULT_POINTS[kind] if points is None else points, kind, 2)
            self._points = p
            self._fn = self._bspline_fn(p)
        else:
            p = _check_points(_DEFAULT_POINTS[kind] if points is None else points, kind, 2)
            self._points = p
            self._fn = PchipInterpolator(p[:, 0], p[:, 1], extrapolate=False)
        self._points.setflags(write=False)

    # ---------------------------------------------------------------- constructors
    @classmethod
    def linear(cls) -> Warp:
        """W unchanged: the patent's preliminary weight (FIG. 5C)."""
        return cls("linear")

    @classmethod
    def cubic(cls) -> Warp:
        """Smooth ease 3W^2 - 2W^3: zero slope at both ends."""
        return cls("cubic")

    @classmethod
    def bspline(cls, points: Any = None) -> Warp:
        """Clamped B-spline (degree up to 3) over a control polygon from (0, y0) to (1, yk).

        Parameters
        ----------
        points : (k, 2) array_like, optional
            Control polygon, x non-decreasing from 0 to 1, all coordinates in [0, 1].
            The curve starts at the first point, ends at the last and stays inside the polygon's hull.
        """
        return cls("bspline", points)

    @classmethod
    def custom(cls, points: Any = None) -> Warp:
        """Freeform curve through user points (monotone-preserving PCHIP interpolation).

        Parameters
        ----------
        points : (k, 2) array_like, optional
            Points with strictly increasing x in [0, 1] and y in [0, 1]. Left of the first point
            and right of the last the curve holds the end values.
        """
        return cls("custom", points)

    @staticmethod
    def default_points(kind: str) -> np.ndarray:
        """Editable starting points for a warp of ``kind`` (for a curve editor)."""
        if kind not in KINDS:
            raise WarpError(f"unknown warp {kind!r}; choose one of {', '.join(KINDS)}")
        return np.array(_DEFAULT_POINTS[kind])

    @staticmethod
    def _bspline_fn(p: np.ndarray):
        k = min(3, len(p) - 1)
        n = len(p)
        inner = np.linspace(0, 1, n - k + 1)[1:-1]
        knots = np.r_[np.zeros(k + 1), inner, np.ones(k + 1)]
        curve = BSpline(knots, p, k)
        t = np.linspace(0.0, 1.0, _SAMPLES)
        xy = curve(t)
        xs = np.maximum.accumulate(xy[:, 0])  # guard against round-off making x dip
        xs[0], xs[-1] = 0.0, 1.0
        ys = np.clip(xy[:, 1], 0.0, 1.0)
        y0, y1 = float(p[0, 1]), float(p[-1, 1])
        # Control points stacked at x = 0 or 1 make x(t) flat there; the curve still starts at the
        # first point and ends at the last (np.interp on repeated xs would pick any of them).
        return lambda w: np.where(w <= 0.0, y0, np.where(w >= 1.0, y1, np.interp(w, xs, ys)))

    # ---------------------------------------------------------------- evaluation
    def __call__(self, w: Any) -> Any:
        x = np.clip(np.asarray(w, dtype=np.float64), 0.0, 1.0)
        if self._kind == "linear":
            y = x.copy()
        elif self._kind == "cubic":
            y = x * x * (3.0 - 2.0 * x)
        elif self._kind == "bspline":
            y = self._fn(x)
        else:
            p = self._points
            y = self._fn(np.clip(x, p[0, 0], p[-1, 0]))
        y = np.clip(y, 0.0, 1.0)
        return float(y) if np.ndim(w) == 0 else y

    @property
    def kind(self) -> str:
        """The warp's name: one of :data:`falloff.engine.warp.KINDS`."""
        return self._kind

    @property
    def points(self) -> np.ndarray:
        """(k, 2) control points (read-only); the end points for linear and cubic."""
        return self._points

    def with_points(self, points: Any) -> Warp:
        """A copy of this warp's kind with new control points (linear/cubic become custom)."""
        kind = self._kind if self._kind in ("bspline", "custom") else "custom"
        return Warp(kind, points)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able description: ``{"kind": ..., "points": [[x, y], ...]}``."""
        d: dict[str, Any] = {"kind": self._kind}
        if self._kind in ("bspline", "custom"):
            d["points"] = self._points.tolist()
        return d

    @classmethod
    def from_dict(cls, d: Any) -> Warp:
        """Rebuild a warp from :meth:`to_dict` output (validated)."""
        if not isinstance(d, dict) or not isinstance(d.get("kind"), str):
            raise WarpError("a saved warp must be a dict with a 'kind' string")
        return cls(d["kind"], d.get("points"))

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Warp)
            and self._kind == other._kind
            and self._points.shape == other._points.shape
            and bool(np.array_equal(self._points, other._points))
        )

    def __hash__(self) -> int:
        return hash((self._kind, self._points.tobytes()))

    def __repr__(self) -> str:
        if self._kind in ("linear", "cubic"):
            return f"Warp.{self._kind}()"
        return f"Warp.{self._kind}({self._points.tolist()})"
