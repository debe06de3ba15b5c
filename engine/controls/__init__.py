"""Deformation controls: the things that move (the patent's FIG. 6: matrix, lattice, curve, surface).

A control maps rest positions to fully-weighted deformed positions: ``control.deform(points)``
is where each point would go with weight 1. The Rig blends those results with the deformers'
weights (``P + sum_i w_i * (control_i(P) - P)``).

Every control has

- ``kind``: ``"matrix"``, ``"lattice"``, ``"curve"`` or ``"surface"``;
- ``position``: a (3,) float64 point, the place the control sits at rest; a Deformer with neither
  a focal nor an unaffected region grows its focal region from the vertices closest to it;
- ``deform(points) -> (n, 3)``;
- ``to_dict()`` (JSON-able) and the module function :func:`control_from_dict`;
- ``copy()`` and equality by value.

No pickle: a control is saved as its ``to_dict()``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any, Self

import numpy as np
from scipy.spatial import cKDTree

from .errors import ControlError

__all__ = [
    "CONTROL_KINDS",
    "Control",
    "CurveControl",
    "LatticeControl",
    "MatrixControl",
    "SurfaceControl",
    "closest_points_on_polyline",
    "closest_points_on_triangles",
    "control_from_dict",
]

CONTROL_KINDS = ("matrix", "lattice", "curve", "surface")

# Points processed per block in the brute-force closest-point searches (memory ~ block * items).
_BLOCK = 2048


def _as_points(points: Any, what: str = "points") -> np.ndarray:
    """Validate an (n, 3) array of finite coordinates and return it as float64."""
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ControlError(f"{what} must be an (n, 3) array of numbers: {exc}") from None
    if arr.ndim == 1 and arr.shape[0] == 3:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ControlError(f"{what} must have shape (n, 3), got {arr.shape}; pass one row per point")
    if not np.all(np.isfinite(arr)):
        raise ControlError(f"{what} contain NaN or infinite coordinates; fix or drop those rows")
    return arr


def _as_vec3(value: Any, what: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ControlError(f"{what} must be 3 numbers: {exc}") from None
    if arr.shape != (3,):
        raise ControlError(f"{what} must be 3 numbers (x, y, z), got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ControlError(f"{what} must be finite, got {arr.tolist()}")
    return arr


class Control:
    """Base class of the deformation controls (see the module docstring)."""

    kind: str = ""

    @property
    def position(self) -> np.ndarray:  # pragma: no cover - overridden
        """Where the control sits at rest, (3,) float64 (each kind says which point: pivot, box centre, midpoint)."""
        raise NotImplementedError

    def deform(self, points: Any) -> np.ndarray:  # pragma: no cover - overridden
        """Return where each point goes when fully weighted, (n, 3) float64."""
        raise NotImplementedError

    def to_dict(self) -> dict:  # pragma: no cover - overridden
        """Return a JSON-able description; :func:`control_from_dict` reads it back."""
        raise NotImplementedError

    def copy(self) -> Control:
        """Return an independent copy."""
        return control_from_dict(self.to_dict())

    def is_identity(self) -> bool:
        """True when the control leaves every point where it is."""
        raise NotImplementedError  # pragma: no cover

    def assign(self, other: Control) -> None:
        """Take over ``other``'s state in place (same kind), so references to ``self`` stay valid."""
        if type(other) is not type(self):
            raise ControlError(f"cannot assign a {other.kind} control to a {self.kind} control")
        fresh = other.copy()
        self.__dict__.clear()
        self.__dict__.update(fresh.__dict__)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Control):
            return NotImplemented
        return type(self) is type(other) and self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __repr__(self) -> str:
        p = ", ".join(f"{v:.4g}" for v in self.position)
        return f"{type(self).__name__}(position=({p}))"


# ----------------------------------------------------------------------------------- matrix


def rotation_matrix(angle: float, axis: Any, *, degrees: bool = True) -> np.ndarray:
    """Return the 3x3 rotation by ``angle`` about ``axis`` (right-handed, Rodrigues' formula)."""
    a = _as_vec3(axis, "rotation axis")
    norm = float(np.linalg.norm(a))
    if norm == 0.0:
        raise ControlError("rotation axis must not be the zero vector; pass e.g. (0, 0, 1)")
    x, y, z = a / norm
    theta = math.radians(angle) if degrees else float(angle)
    c, s = math.cos(theta), math.sin(theta)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


class MatrixControl(Control):
    """A joint: a 4x4 affine transform applied about a pivot.

    A point ``p`` goes to ``pivot + A (p - pivot) + t`` where ``matrix = [[A, t], [0, 1]]``; so
    the identity matrix leaves every point in place and a pure translation moves every point by
    ``t``. ``world_matrix()`` is the same map as one 4x4 (``T(pivot) @ matrix @ T(-pivot)``), the
    skinning matrix of linear blend skinning.

    Parameters
    ----------
    matrix : (4, 4) array_like, optional
        Local transform about the pivot; identity when omitted. The last row must be (0, 0, 0, 1).
    pivot : (3,) array_like, optional
        The joint's rest position (``.position``); the origin when omitted.
    """

    kind = "matrix"

    def __init__(self, matrix: Any = None, pivot: Any = (0.0, 0.0, 0.0)) -> None:
        self.pivot = pivot
        self.matrix = np.eye(4) if matrix is None else matrix

    @property
    def pivot(self) -> np.ndarray:
        """The joint's rest position, (3,) float64 (checked on every assignment)."""
        return self._pivot

    @pivot.setter
    def pivot(self, value: Any) -> None:
        self._pivot = _as_vec3(value, "pivot")

    @property
    def matrix(self) -> np.ndarray:
        """The (4, 4) local transform about the pivot (a copy; assign to change it)."""
        return self._matrix.copy()

    @matrix.setter
    def matrix(self, value: Any) -> None:
        try:
            m = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ControlError(f"matrix must be a 4x4 array of numbers: {exc}") from None
        if m.shape != (4, 4):
            raise ControlError(f"matrix must have shape (4, 4), got {m.shape}")
        if not np.all(np.isfinite(m)):
            raise ControlError("matrix contains NaN or infinite entries")
        if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
            raise ControlError("matrix must be affine: its last row must be (0, 0, 0, 1)")
        self._matrix = m.copy()

    @property
    def position(self) -> np.ndarray:
        """The pivot, (3,) float64."""
        return self.pivot.copy()

    def world_matrix(self) -> np.ndarray:
        """Return the 4x4 map from rest to deformed positions, ``T(pivot) @ matrix @ T(-pivot)``."""
        t = np.eye(4)
        t[:3, 3] = self.pivot
        ti = np.eye(4)
        ti[:3, 3] = -self.pivot
        return t @ self._matrix @ ti

    def _compose(self, m3: np.ndarray | None = None, t: np.ndarray | None = None) -> MatrixControl:
        step = np.eye(4)
        if m3 is not None:
            step[:3, :3] = m3
        if t is not None:
            step[:3, 3] = t
        self._matrix = step @ self._matrix
        return self

    def translate(self, offset: Any) -> MatrixControl:
        """Move by ``offset`` (applied after the current transform); returns self."""
        return self._compose(t=_as_vec3(offset, "translation"))

    def rotate(self, angle: float, axis: Any = (0.0, 0.0, 1.0), *, degrees: bool = True) -> MatrixControl:
        """Rotate about the pivot by ``angle`` around ``axis`` (after the current transform)."""
        return self._compose(m3=rotation_matrix(angle, axis, degrees=degrees))

    def scale(self, factor: float | Sequence[float]) -> MatrixControl:
        """Scale about the pivot by a number or per-axis (sx, sy, sz) factors; returns self."""
        f = np.broadcast_to(np.asarray(factor, dtype=np.float64), (3,))
        if not np.all(np.isfinite(f)):
            raise ControlError(f"scale factors must be finite, got {f.tolist()}")
        return self._compose(m3=np.diag(f))

    def reset(self) -> MatrixControl:
        """Back to the identity transform; returns self."""
        self._matrix = np.eye(4)
        return self

    def is_identity(self) -> bool:
        """True when the matrix is exactly the identity (the control is at rest)."""
        return bool(np.array_equal(self._matrix, np.eye(4)))

    def deform(self, points: Any) -> np.ndarray:
        """Move ``points`` (n, 3) by the matrix about the pivot: ``pivot + A (p - pivot) + t``.

        Returns
        -------
        (n, 3) float64
            A new array (a copy at rest).
        """
        p = _as_points(points)
        if self.is_identity():
            return p.copy()
        a = self._matrix[:3, :3]
        return self.pivot + (p - self.pivot) @ a.T + self._matrix[:3, 3]

    def to_dict(self) -> dict:
        """Plain data for :func:`control_from_dict` (JSON-safe)."""
        return {"kind": self.kind, "matrix": self._matrix.tolist(), "pivot": self.pivot.tolist()}


# ---------------------------------------------------------------------------------- lattice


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

    def __init__(
        self,
        lower: Any,
        upper: Any,
        shape: Sequence[int] = (2, 2, 2),
        points: Any = None,
        outside: str = "rest",
    ) -> None:
        self.lower = _as_vec3(lower, "lattice lower corner")
        self.upper = _as_vec3(upper, "lattice upper corner")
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
        p = _as_points(points)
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
        self._points = self._points + _as_vec3(offset, "translation")
        return self

    def move_point(self, index: Sequence[int], offset: Any) -> LatticeControl:
        """Move control point ``(i, j, k)`` by ``offset``; returns self."""
        i, j, k = (int(v) for v in index)
        for v, s in zip((i, j, k), self.shape, strict=True):
            if not 0 <= v < s:
                raise ControlError(f"lattice index {tuple(index)} out of range for shape {self.shape}")
        self._points[i, j, k] += _as_vec3(offset, "offset")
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
        p = _as_points(points)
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
        p = _as_points(points)
        out = p.copy()
        if len(p) == 0:
            return out
        stu = (p - self.lower) / (self.upper - self.lower)
        inside = np.all((stu >= 0.0) & (stu <= 1.0), axis=1)
        for start in range(0, len(p), _BLOCK * 8):
            sl = slice(start, start + _BLOCK * 8)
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


# ------------------------------------------------------------------------------------ curve


def closest_points_on_polyline(points: Any, polyline: Any) -> tuple[np.ndarray, np.ndarray]:
    """Find each point's closest point on a polyline.

    Parameters
    ----------
    points : (n, 3) array_like
    polyline : (k, 3) array_like, k >= 2

    Returns
    -------
    segment : (n,) int64
        Index s of the closest segment (between polyline[s] and polyline[s + 1]).
    t : (n,) float64
        Parameter in [0, 1] along that segment.
    """
    p = _as_points(points)
    c = _as_points(polyline, "polyline")
    a = c[:-1]
    d = c[1:] - a
    dd = np.einsum("ij,ij->i", d, d)
    safe = np.where(dd > 0.0, dd, 1.0)
    seg = np.empty(len(p), dtype=np.int64)
    tt = np.empty(len(p), dtype=np.float64)
    for start in range(0, len(p), _BLOCK):
        q = p[start : start + _BLOCK]
        rel = q[:, None, :] - a[None, :, :]
        t = np.clip(np.einsum("psc,sc->ps", rel, d) / safe, 0.0, 1.0)
        t[:, dd == 0.0] = 0.0
        diff = rel - t[:, :, None] * d[None, :, :]
        dist = np.einsum("psc,psc->ps", diff, diff)
        best = np.argmin(dist, axis=1)
        seg[start : start + len(q)] = best
        tt[start : start + len(q)] = t[np.arange(len(q)), best]
    return seg, tt


class _MovedPoints(Control):
    """A control given by rest points and their moved copy (a wire's polyline, a patch's vertices).

    Subclasses set ``_rest`` (the name of the rest-points attribute) and ``_what`` (how messages
    name the moved points).
    """

    _rest = ""
    _what = ""

    @property
    def deformed(self) -> np.ndarray:
        """The moved points, (k, 3) (a copy; assign to change them)."""
        return self._deformed.copy()

    @deformed.setter
    def deformed(self, value: Any) -> None:
        rest = getattr(self, self._rest)
        d = _as_points(value, f"deformed {self._what}")
        if d.shape != rest.shape:
            raise ControlError(f"deformed {self._what} must have shape {rest.shape}, got {d.shape}")
        self._deformed = d.copy()

    def translate(self, offset: Any) -> Self:
        """Move all the moved points by ``offset`` (3,); returns ``self``."""
        self._deformed = self._deformed + _as_vec3(offset, "translation")
        return self

    def reset(self) -> Self:
        """Put the moved points back at rest; returns ``self``."""
        self._deformed = getattr(self, self._rest).copy()
        return self

    def is_identity(self) -> bool:
        """True when the moved points equal the rest points."""
        return bool(np.array_equal(self._deformed, getattr(self, self._rest)))


class CurveControl(_MovedPoints):
    """A wire-like control: each point follows the displacement of its closest rest-curve point.

    The closest point on the rest polyline (segment s, parameter t) is found for each point; the
    point moves by ``(1 - t) * (deformed[s] - rest[s]) + t * (deformed[s+1] - rest[s+1])``. The
    falloff with distance from the wire comes from the deformer's weights.

    Parameters
    ----------
    rest : (k, 3) array_like, k >= 2
        The control polyline at rest.
    deformed : (k, 3) array_like, optional
        The moved polyline; the rest polyline when omitted.
    """

    kind = "curve"
    _rest = "rest"
    _what = "polyline"

    def __init__(self, rest: Any, deformed: Any = None) -> None:
        r = _as_points(rest, "rest polyline")
        if len(r) < 2:
            raise ControlError(f"a curve control needs at least 2 points, got {len(r)}")
        self.rest = r
        self.deformed = r.copy() if deformed is None else deformed

    @property
    def position(self) -> np.ndarray:
        """The midpoint (by arc length) of the rest polyline, (3,) float64."""
        seg = np.linalg.norm(np.diff(self.rest, axis=0), axis=1)
        total = float(seg.sum())
        if total == 0.0:
            return self.rest[0].copy()
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        half = total / 2.0
        s = int(np.clip(np.searchsorted(cum, half, side="right") - 1, 0, len(seg) - 1))
        t = (half - cum[s]) / seg[s] if seg[s] > 0 else 0.0
        return self.rest[s] + t * (self.rest[s + 1] - self.rest[s])

    def deform(self, points: Any) -> np.ndarray:
        """Move ``points`` (n, 3) with the closest point of the rest polyline (a wire deformer).

        Returns
        -------
        (n, 3) float64
        """
        p = _as_points(points)
        if len(p) == 0:
            return p.copy()
        seg, t = closest_points_on_polyline(p, self.rest)
        disp = self._deformed - self.rest
        return p + (1.0 - t)[:, None] * disp[seg] + t[:, None] * disp[seg + 1]

    def to_dict(self) -> dict:
        """Plain data for :func:`control_from_dict` (JSON-safe)."""
        return {"kind": self.kind, "rest": self.rest.tolist(), "deformed": self._deformed.tolist()}


# ---------------------------------------------------------------------------------- surface


def closest_points_on_triangles(points: Any, triangles: Any) -> tuple[np.ndarray, np.ndarray]:
    """Find each point's closest point on a set of triangles.

    Small problems are solved by brute force over every (point, triangle) pair; large ones first
    narrow the candidates with a KD-tree of triangle centroids. Both give the same answer (the
    nearest triangle, the lowest index among exact ties).

    Parameters
    ----------
    points : (n, 3) array_like
    triangles : (m, 3, 3) array_like

    Returns
    -------
    face : (n,) int64
        Index of the closest triangle.
    bary : (n, 3) float64
        Barycentric coordinates of the closest point in that triangle (sum to 1, each >= 0).
    """
    p = _as_points(points)
    tri = np.asarray(triangles, dtype=np.float64)
    if tri.ndim != 3 or tri.shape[1:] != (3, 3) or len(tri) == 0:
        raise ControlError(f"triangles must have shape (m, 3, 3) with m >= 1, got {tri.shape}")
    if len(p) * len(tri) > _BRUTE_FORCE_PAIRS:
        return _closest_with_tree(p, tri)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    face = np.empty(len(p), dtype=np.int64)
    bary = np.empty((len(p), 3), dtype=np.float64)
    for start in range(0, len(p), _BLOCK):
        q = p[start : start + _BLOCK][:, None, :]
        v, w = _closest_on_triangle(q, a, b, c)
        closest = a + v[..., None] * (b - a) + w[..., None] * (c - a)
        dist = _sqdist(q - closest)
        best = np.argmin(dist, axis=1)
        rows = np.arange(len(best))
        face[start : start + len(best)] = best
        bary[start : start + len(best)] = _bary(v[rows, best], w[rows, best])
    return face, bary


# Above this many (point, triangle) pairs the candidates are narrowed with a KD-tree first.
_BRUTE_FORCE_PAIRS = 2_000_000


def _bary(v: np.ndarray, w: np.ndarray) -> np.ndarray:
    bc = np.clip(np.stack([1.0 - v - w, v, w], axis=1), 0.0, 1.0)
    return bc / bc.sum(axis=1, keepdims=True)


def _sqdist(diff: np.ndarray) -> np.ndarray:
    return diff[..., 0] ** 2 + diff[..., 1] ** 2 + diff[..., 2] ** 2


def _closest_with_tree(p: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact closest triangles via a KD-tree of triangle centroids.

    The nearest centroid's distance ``u`` bounds the closest distance from above (the centroid is
    on its triangle); a triangle with centroid c and circumradius-like radius r is at least
    ``|p - c| - r`` away, so only centroids within ``u + max r`` can hold the closest point. Those
    candidates are evaluated exactly, like the brute force (same formulas, same tie-breaking).
    """
    centers = tri.mean(axis=1)
    radius = float(np.sqrt(_sqdist(tri - centers[:, None, :])).max())
    tree = cKDTree(centers)
    upper, _ = tree.query(p)
    reach = upper + radius
    reach = reach + 1e-9 * (1.0 + reach)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    face = np.empty(len(p), dtype=np.int64)
    bary = np.empty((len(p), 3), dtype=np.float64)
    for start in range(0, len(p), _BLOCK):
        q = p[start : start + _BLOCK]
        lists = tree.query_ball_point(q, reach[start : start + _BLOCK])
        counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
        pi = np.repeat(np.arange(len(q)), counts)
        fi = np.fromiter(itertools.chain.from_iterable(lists), dtype=np.int64, count=int(counts.sum()))
        qa, fa, fb, fc = q[pi], a[fi], b[fi], c[fi]
        v, w = _closest_on_triangle(qa, fa, fb, fc)
        closest = fa + v[:, None] * (fb - fa) + w[:, None] * (fc - fa)
        dist = _sqdist(qa - closest)
        order = np.lexsort((fi, dist, pi))
        first = order[np.r_[0, np.flatnonzero(np.diff(pi[order])) + 1]]
        face[start : start + len(q)] = fi[first]
        bary[start : start + len(q)] = _bary(v[first], w[first])
    return face, bary


def _closest_on_triangle(q, a, b, c):
    """Vectorized closest point on triangle (Ericson, Real-Time Collision Detection 5.1.5).

    ``q`` and the corners ``a``, ``b``, ``c`` broadcast against each other (shape ``(..., 3)``).
    Returns the barycentric weights (v, w) of b and c, of the broadcast shape without the last axis.
    """
    ab = b - a
    ac = c - a
    ap = q - a
    bp = q - b
    cp = q - c
    d1 = np.sum(ap * ab, axis=-1)
    d2 = np.sum(ap * ac, axis=-1)
    d3 = np.sum(bp * ab, axis=-1)
    d4 = np.sum(bp * ac, axis=-1)
    d5 = np.sum(cp * ab, axis=-1)
    d6 = np.sum(cp * ac, axis=-1)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v = np.where(denom != 0.0, vb / denom, 0.0)
        w = np.where(denom != 0.0, vc / denom, 0.0)
        # Edge regions.
        t_ab = np.where(d1 - d3 != 0.0, d1 / (d1 - d3), 0.0)
        t_ac = np.where(d2 - d6 != 0.0, d2 / (d2 - d6), 0.0)
        t_bc = np.where((d4 - d3) + (d5 - d6) != 0.0, (d4 - d3) / ((d4 - d3) + (d5 - d6)), 0.0)
    # Apply Ericson's tests in reverse priority so the first matching region wins.
    in_bc = (va <= 0.0) & (d4 - d3 >= 0.0) & (d5 - d6 >= 0.0)
    v = np.where(in_bc, 1.0 - t_bc, v)
    w = np.where(in_bc, t_bc, w)
    in_ac = (vb <= 0.0) & (d2 >= 0.0) & (d6 <= 0.0)
    v = np.where(in_ac, 0.0, v)
    w = np.where(in_ac, t_ac, w)
    in_c = (d6 >= 0.0) & (d5 <= d6)
    v = np.where(in_c, 0.0, v)
    w = np.where(in_c, 1.0, w)
    in_ab = (vc <= 0.0) & (d1 >= 0.0) & (d3 <= 0.0)
    v = np.where(in_ab, t_ab, v)
    w = np.where(in_ab, 0.0, w)
    in_b = (d3 >= 0.0) & (d4 <= d3)
    v = np.where(in_b, 1.0, v)
    w = np.where(in_b, 0.0, w)
    in_a = (d1 <= 0.0) & (d2 <= 0.0)
    v = np.where(in_a, 0.0, v)
    w = np.where(in_a, 0.0, w)
    return np.clip(v, 0.0, 1.0), np.clip(w, 0.0, 1.0)


class SurfaceControl(_MovedPoints):
    """Points follow the displacement of their closest point on a control surface (a patch mesh).

    The closest point on the rest patch (triangle f, barycentric b) is found for each point; the
    point moves by the barycentric blend of that triangle's corner displacements.

    Parameters
    ----------
    vertices : (k, 3) array_like
        The patch at rest.
    faces : (f, 3) array_like of int
        Its triangles.
    deformed : (k, 3) array_like, optional
        The moved patch vertices; the rest patch when omitted.
    """

    kind = "surface"
    _rest = "vertices"
    _what = "patch vertices"

    def __init__(self, vertices: Any, faces: Any, deformed: Any = None) -> None:
        v = _as_points(vertices, "patch vertices")
        try:
            f = np.asarray(faces)
        except (TypeError, ValueError) as exc:
            raise ControlError(f"patch faces must be an (f, 3) integer array: {exc}") from None
        if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
            raise ControlError(f"patch faces must have shape (f, 3) with f >= 1, got {f.shape}")
        if f.dtype.kind not in "iu":
            if f.dtype.kind == "f" and np.all(np.isfinite(f)) and np.array_equal(f, np.round(f)):
                f = f.astype(np.int64)
            else:
                raise ControlError(f"patch faces must be integers, got dtype {f.dtype}")
        f = f.astype(np.int64)
        if f.min() < 0 or f.max() >= len(v):
            raise ControlError(f"patch faces index vertices 0..{len(v) - 1}, found {int(f.min())}..{int(f.max())}")
        self.vertices = v
        self.faces = f
        self.deformed = v.copy() if deformed is None else deformed

    @property
    def position(self) -> np.ndarray:
        """The area-weighted centroid of the rest patch, (3,) float64."""
        tri = self.vertices[self.faces]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        centers = tri.mean(axis=1)
        if float(area.sum()) == 0.0:
            return self.vertices[np.unique(self.faces)].mean(axis=0)
        return (centers * area[:, None]).sum(axis=0) / area.sum()

    def deform(self, points: Any) -> np.ndarray:
        """Move ``points`` (n, 3) with the closest point of the rest patch (barycentric displacement).

        Returns
        -------
        (n, 3) float64
        """
        p = _as_points(points)
        if len(p) == 0:
            return p.copy()
        face, bary = closest_points_on_triangles(p, self.vertices[self.faces])
        disp = (self._deformed - self.vertices)[self.faces[face]]  # (n, 3 corners, 3)
        return p + np.einsum("pk,pkc->pc", bary, disp)

    def to_dict(self) -> dict:
        """Plain data for :func:`control_from_dict` (JSON-safe)."""
        return {
            "kind": self.kind,
            "vertices": self.vertices.tolist(),
            "faces": self.faces.tolist(),
            "deformed": self._deformed.tolist(),
        }


# ------------------------------------------------------------------------------ from_dict


def control_from_dict(d: Any) -> Control:
    """Rebuild a control from its ``to_dict()``.

    Raises
    ------
    ControlError
        When ``d`` is not a dict, names an unknown kind, or holds malformed values.
    """
    if isinstance(d, Control):
        return d.copy()
    if not isinstance(d, dict):
        raise ControlError(f"a control description must be a dict, got {type(d).__name__}")
    kind = d.get("kind")
    try:
        if kind == "matrix":
            return MatrixControl(d.get("matrix"), d.get("pivot", (0.0, 0.0, 0.0)))
        if kind == "lattice":
            shape = d["shape"]
            pts = d.get("points")
            if pts is not None:
                pts = np.asarray(pts, dtype=np.float64)
                if not isinstance(shape, list | tuple) or len(shape) != 3:
                    raise ControlError(f"lattice shape must be three integers, got {shape!r}")
                if pts.size != 3 * int(np.prod([int(s) for s in shape])):
                    raise ControlError(f"lattice has {pts.size // 3} points, shape {shape} needs more")
                pts = pts.reshape(*[int(s) for s in shape], 3)
            return LatticeControl(d["lower"], d["upper"], shape, pts, d.get("outside", "rest"))
        if kind == "curve":
            return CurveControl(d["rest"], d.get("deformed"))
        if kind == "surface":
            return SurfaceControl(d["vertices"], d["faces"], d.get("deformed"))
    except ControlError:
        raise
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise ControlError(f"malformed {kind} control description ({type(exc).__name__}: {exc})") from None
    raise ControlError(f"unknown control kind {kind!r}; expected one of {', '.join(CONTROL_KINDS)}")
