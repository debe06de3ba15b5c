"""The lattice control: free-form deformation by a Bernstein (Bezier) lattice."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ControlError
from .base import BLOCK, Control, as_points, as_vec3


def _bernstein(degree: int, t: np.ndarray) -> np.ndarray:
    """Return the Bernstein basis B_i^degree(t) for i = 0..degree, shape (len(t), degree + 1)."""
    i = np.arange(degree + 1)
    binom = np.array([math.comb(degree, k) for k in i], dtype=np.float64)
    t = t[:, None]
    return binom * t**i * (1.0 - t) ** (degree - i)


class LatticeControl(Control):
    """Free-form deformation (Sederberg and Parry, 1986) with an l x m x n lattice.

    The lattice spans the box ``[lower, upper]``. Its control points start evenly spaced over
    the box; a point with local coordinates (s, t, u) in [0, 1]^3 goes to
    ``sum_ijk B_i(s) B_j(t) B_k(u) P_ijk`` with Bernstein polynomials of degree l-1, m-1, n-1.
    Bernstein polynomials reproduce linear functions, so the undeformed lattice is the identity
    and a translated lattice a translation.

    Parameters
    ----------
    lower, upper : (3,) array_like
        Opposite corners of the lattice box (upper > lower on every axis).
    shape : (int, int, int)
        Control points per axis, l, m, n >= 2.
    points : (l, m, n, 3) array_like, optional
        Deformed control points; the rest lattice when omitted.
    outside : {"rest", "clamp"}
        Points outside the box stay where they are ("rest", as Maya's "inside only"), or follow
        the displacement of the nearest point on the box ("clamp", continuous at the faces).
    """

    kind = "lattice"

    @classmethod
    def from_dict(cls, d: dict) -> LatticeControl:
        """Rebuild from :meth:`to_dict` output; ``ControlError`` when the points do not fill ``shape``."""
        shape = d["shape"]
        pts = d.get("points")
        if pts is not None:
            pts = np.asarray(pts, dtype=np.float64)
            if not isinstance(shape, list | tuple) or len(shape) != 3:
                raise ControlError(f"lattice shape must be three integers, got {shape!r}")
            if pts.size != 3 * int(np.prod([int(s) for s in shape])):
                raise ControlError(f"lattice has {pts.size // 3} points, shape {shape} needs more")
            pts = pts.reshape(*[int(s) for s in shape], 3)
        return cls(d["lower"], d["upper"], shape, pts, d.get("outside", "rest"))

    def __init__(
        self,
        lower: Any,
        upper: Any,
        shape: Sequence[int] = (2, 2, 2),
        points: Any = None,
        outside: str = "rest",
    ) -> None:
        self.lower = as_vec3(lower, "lattice lower corner")
        self.upper = as_vec3(upper, "lattice upper corner")
        if not np.all(self.upper > self.lower):
            raise ControlError(
                f"lattice box is empty: upper {self.upper.tolist()} must exceed lower "
                f"{self.lower.tolist()} on every axis"
            )
        try:
            shp = tuple(int(s) for s in shape)
        except (TypeError, ValueError):
            raise ControlError(f"lattice shape must be three integers, got {shape!r}") from None
        if len(shp) != 3 or min(shp) < 2 or max(shp) > 64:
            raise ControlError(f"lattice shape must be three integers in 2..64, got {shape!r}")
        self.shape = shp
        if outside not in ("rest", "clamp"):
            raise ControlError(f"outside must be 'rest' or 'clamp', got {outside!r}")
        self.outside = outside
        self.points = self.rest_points() if points is None else points

    @classmethod
    def around(cls, points: Any, shape: Sequence[int] = (2, 2, 2), margin: float = 0.05) -> LatticeControl:
        """A rest lattice enclosing ``points`` with a relative ``margin`` on every side."""
        p = as_points(points)
        lo, hi = p.min(axis=0), p.max(axis=0)
        pad = np.maximum((hi - lo) * margin, 1e-9 + 1e-6 * float(np.max(hi - lo, initial=0.0)))
        return cls(lo - pad, hi + pad, shape)

    @property
    def points(self) -> np.ndarray:
        """The (l, m, n, 3) control points (a copy; assign to change them)."""
        return self._points.copy()

    @points.setter
    def points(self, value: Any) -> None:
        try:
            p = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ControlError(f"lattice points must be numbers: {exc}") from None
        if p.shape != (*self.shape, 3):
            raise ControlError(f"lattice points must have shape {(*self.shape, 3)}, got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ControlError("lattice points contain NaN or infinite coordinates")
        self._points = p.copy()

    def rest_points(self) -> np.ndarray:
        """The undeformed control points, evenly spaced over the box, (l, m, n, 3)."""
        axes = [np.linspace(self.lower[a], self.upper[a], self.shape[a]) for a in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    @property
    def position(self) -> np.ndarray:
        """The centre of the lattice box, (3,) float64."""
        return (self.lower + self.upper) / 2.0

    def translate(self, offset: Any) -> LatticeControl:
        """Move every control point by ``offset``; returns self."""
        self._points = self._points + as_vec3(offset, "translation")
        return self

    def move_point(self, index: Sequence[int], offset: Any) -> LatticeControl:
        """Move control point ``(i, j, k)`` by ``offset``; returns self."""
        i, j, k = (int(v) for v in index)
        for v, s in zip((i, j, k), self.shape, strict=True):
            if not 0 <= v < s:
                raise ControlError(f"lattice index {tuple(index)} out of range for shape {self.shape}")
        self._points[i, j, k] += as_vec3(offset, "offset")
        return self

    def reset(self) -> LatticeControl:
        """Back to the rest lattice; returns self."""
        self._points = self.rest_points()
        return self

    def is_identity(self) -> bool:
        """True when every lattice point is at its rest position."""
        return bool(np.array_equal(self._points, self.rest_points()))

    def local_coordinates(self, points: Any) -> np.ndarray:
        """Return (s, t, u) of each point in the box, (n, 3), 0 at ``lower`` and 1 at ``upper``."""
        p = as_points(points)
        return (p - self.lower) / (self.upper - self.lower)

    def _evaluate(self, stu: np.ndarray) -> np.ndarray:
        l, m, n = self.shape
        bs = _bernstein(l - 1, stu[:, 0])
        bt = _bernstein(m - 1, stu[:, 1])
        bu = _bernstein(n - 1, stu[:, 2])
        # sum_ijk bs_i bt_j bu_k P_ijk, contracted one axis at a time.
        tmp = np.einsum("pk,ijkc->pijc", bu, self._points, optimize=True)
        tmp = np.einsum("pj,pijc->pic", bt, tmp, optimize=True)
        return np.einsum("pi,pic->pc", bs, tmp, optimize=True)

    def deform(self, points: Any) -> np.ndarray:
        """Move ``points`` (n, 3) by the Bernstein (Sederberg-Parry) lattice; points outside its box stay.

        Returns
        -------
        (n, 3) float64
        """
        p = as_points(points)
        out = p.copy()
        if len(p) == 0:
            return out
        stu = (p - self.lower) / (self.upper - self.lower)
        inside = np.all((stu >= 0.0) & (stu <= 1.0), axis=1)
        for start in range(0, len(p), BLOCK * 8):
            sl = slice(start, start + BLOCK * 8)
            blk_in = inside[sl]
            if np.any(blk_in):
                idx = np.nonzero(blk_in)[0] + start
                out[idx] = self._evaluate(stu[idx])
            if self.outside == "clamp" and not np.all(blk_in):
                idx = np.nonzero(~blk_in)[0] + start
                c = np.clip(stu[idx], 0.0, 1.0)
                anchor = self.lower + c * (self.upper - self.lower)
                out[idx] = p[idx] + (self._evaluate(c) - anchor)
        return out

    def to_dict(self) -> dict:
        """Plain data for :func:`control_from_dict` (JSON-safe)."""
        return {
            "kind": self.kind,
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "shape": list(self.shape),
            "points": self._points.reshape(-1, 3).tolist(),
            "outside": self.outside,
        }
