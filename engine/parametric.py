"""What NURBS surfaces and spline curves share: control points and rational weights checked, the
parameters a model is sampled at, :class:`Tessellation`, and the :class:`Parametric` base (points,
control net, Greville picking, ``.3dm`` files, equality).

The patent names "polygonal meshes and parametric surfaces" as the two common model kinds, and
control points as the points a deformation acts on for the second. A parametric model's
``points`` are its control points, and ``net`` is the :class:`~falloff.engine.cvnet.ControlNet` a
:class:`~falloff.engine.Deformer` weighs: ``Deformer(...).weights(srf)`` has one weight per
control point. The models themselves: :mod:`falloff.engine.nurbs` (:class:`NurbsSurface`) and
:mod:`falloff.engine.spline` (:class:`SplineCurve`); the metrics on control points are in
``docs/PARAMETRIC.md``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from . import bspline, rhino
from .cvnet import ControlNet
from .errors import NurbsError
from .mesh import MAX_COORDINATE, Mesh

__all__ = [
    "DISTANCE_SAMPLES",
    "Parametric",
    "Tessellation",
    "check_control_points",
    "check_rational_weights",
    "check_resolution",
    "display_parameters",
    "distance_parameters",
    "interval_samples",
]

# Distance tessellation: each interval between neighbouring Greville or knot parameters is cut
# into enough pieces for about this many samples per direction (at least 2 pieces, at most 32).
DISTANCE_SAMPLES = 256


def check_control_points(value: Any, ndim: int, what: str) -> np.ndarray:
    """Control points as a read-only float64 array of ``ndim`` dimensions ((nu, nv, 3) or (k, 3)):
    finite, within ``MAX_COORDINATE``; :class:`NurbsError` naming the fix otherwise."""
    try:
        P = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise NurbsError(f"{what} must be numbers of shape {'(nu, nv, 3)' if ndim == 3 else '(k, 3)'}") from None
    if P.ndim != ndim or P.shape[-1] != 3:
        want = "(nu, nv, 3)" if ndim == 3 else "(k, 3)"
        raise NurbsError(f"{what} must have shape {want} (x, y, z per control point), got {P.shape}")
    if not np.isfinite(P).all():
        raise NurbsError(f"{what} have NaN or infinite coordinates; fix them before building weights")
    if P.size and np.abs(P).max() > MAX_COORDINATE:
        raise NurbsError(f"{what} reach {np.abs(P).max():.3g}; rescale the model below {MAX_COORDINATE:g} units")
    P.setflags(write=False)
    return P


def check_rational_weights(value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """Rational weights of ``shape`` (one per control point; all 1 when None), read-only, finite
    and positive; :class:`NurbsError` otherwise."""
    if value is None:
        w = np.ones(shape)
    else:
        try:
            w = np.array(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise NurbsError(f"rational weights must be numbers of shape {shape}") from None
        if w.shape != shape:
            raise NurbsError(f"rational weights must have shape {shape}, one per control point, got {w.shape}")
        if not np.isfinite(w).all() or w.min() <= 0:
            raise NurbsError(
                "rational weights must be finite and positive (1 for a plain B-spline; "
                "e.g. cos(45 deg) for the middle point of a quarter circle); got "
                f"min {np.nanmin(w) if np.isfinite(w).any() else w.ravel()[0]:g}"
            )
    w.setflags(write=False)
    return w


def interval_samples(breaks: np.ndarray, per_interval: int) -> tuple[np.ndarray, np.ndarray]:
    """Parameters cutting each interval between sorted unique ``breaks`` into ``per_interval`` pieces.

    Returns the (m,) parameters and the position of each break among them.
    """
    pieces = [np.linspace(a, b, per_interval + 1)[:-1] for a, b in zip(breaks[:-1], breaks[1:], strict=True)]
    x = np.r_[np.concatenate(pieces), breaks[-1]]
    return x, np.arange(len(breaks)) * per_interval


def distance_parameters(knots: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Distance-tessellation parameters along one direction, and the index of each Greville value."""
    g = bspline.greville(knots, degree)
    lo, hi = bspline.domain(knots, degree)
    inner = knots[(knots > lo) & (knots < hi)]
    breaks = np.unique(np.r_[g, inner, lo, hi])
    per = int(np.clip(np.ceil(DISTANCE_SAMPLES / max(len(breaks) - 1, 1)), 2, 32))
    x, at = interval_samples(breaks, per)
    return x, at[np.searchsorted(breaks, g)]


def display_parameters(knots: np.ndarray, degree: int, resolution: int) -> np.ndarray:
    """(m,) parameters cutting each knot span of the domain into ``resolution`` pieces (for display)."""
    lo, hi = bspline.domain(knots, degree)
    spans = np.unique(np.r_[knots[(knots > lo) & (knots < hi)], lo, hi])
    return interval_samples(spans, resolution)[0]


def check_resolution(resolution: Any) -> tuple[int, int]:
    """Quads per knot span in u and v from one whole number >= 1 or a pair; :class:`NurbsError` otherwise."""
    r = np.atleast_1d(np.asarray(resolution)).reshape(-1)
    if r.size not in (1, 2) or not np.issubdtype(r.dtype, np.number) or np.any(r != np.round(r)) or r.min() < 1:
        raise NurbsError(
            f"resolution must be a whole number >= 1 of quads per knot span (or a pair), got {resolution!r}"
        )
    ru, rv = (int(r[0]), int(r[-1]))
    if ru * rv > 4096:
        raise NurbsError(f"resolution {resolution!r} is too fine (more than 4096 quads per span); use 64 or less")
    return ru, rv


@dataclass(frozen=True)
class Tessellation:
    """A triangle mesh of an evaluated model, with the parameters of its vertices.

    Attributes
    ----------
    mesh : Mesh
    u, v : (m,) float64
        Parameters of each mesh vertex (``v`` is all zeros for a curve's samples).
    basis : (m, nu * nv) scipy CSR
        Rational basis R_k(u, v) at each vertex: ``mesh.vertices == basis @ model.points``.
    """

    mesh: Mesh
    u: np.ndarray
    v: np.ndarray
    basis: Any

    def interpolate(self, values: Any) -> np.ndarray:
        """Per-control-point values (n,) or (n, k) carried to the vertices with the rational basis.

        A weight so interpolated moves each surface point as the control points move it: for a
        translation ``d`` of the control points scaled by their weights ``w``, the surface point
        moves by ``(basis @ w) * d``.
        """
        return np.asarray(self.basis @ np.asarray(values, dtype=np.float64))


class Parametric:
    """What NurbsSurface and SplineCurve share: points, net, copies, files."""

    name: str
    _P: np.ndarray
    _w: np.ndarray
    _degree: Any
    _knots: Any

    @property
    def control_points(self) -> np.ndarray:
        """The control points, read-only: (nu, nv, 3) on a surface, (k, 3) on a curve."""
        return self._P

    @property
    def weights(self) -> np.ndarray:
        """The rational weights, read-only: (nu, nv) on a surface, (k,) on a curve."""
        return self._w

    @property
    def degree(self) -> Any:
        """The polynomial degree: ``(p, q)`` in u and v on a surface, an int on a curve."""
        return self._degree

    @property
    def knots(self) -> Any:
        """Full knot vectors: ``((nu + p + 1,), (nv + q + 1,))`` on a surface, ``(k + degree + 1,)`` on a curve."""
        return self._knots

    @property
    def points(self) -> np.ndarray:
        """(n, 3) control points in C order: the points a deformer weighs."""
        return self._P.reshape(-1, 3)

    @property
    def n_points(self) -> int:
        """Number of control points (n)."""
        return len(self.points)

    @property
    def is_rational(self) -> bool:
        """True if the rational weights are not all equal."""
        w = self._w
        return bool(np.ptp(w) > 0)

    @cached_property
    def net(self) -> ControlNet:
        """The control points with their net, as a Deformer weighs them (:class:`ControlNet`)."""
        return ControlNet(self.points, self._net_edges(), self._net_cells(), self._surface_front, name=self.name,
                          exact_marcher=self._exact_front)

    def _net_edges(self) -> np.ndarray:
        raise NotImplementedError

    def _net_cells(self) -> int:
        raise NotImplementedError

    def _surface_front(self) -> Any:
        raise NotImplementedError

    #: Builds the "exact" front (None: the "surface" front is already exact, as a curve's arc length).
    _exact_front: Any = None

    def with_points(self, points: Any) -> Any:
        """The same model (degree, knots, rational weights) with new control points (n, 3)."""
        raise NotImplementedError

    def greville_points(self) -> np.ndarray:
        """(n, 3): the model's point at each control point's Greville parameters (where a pick lands)."""
        raise NotImplementedError

    @cached_property
    def _greville_tree(self) -> cKDTree:
        return cKDTree(self.greville_points())

    def nearest_cv(self, point: Any) -> int:
        """The control point whose Greville point is nearest to ``point`` (a point picked on the model)."""
        return int(self._greville_tree.query(np.asarray(point, dtype=np.float64).reshape(3))[1])

    def cv_profile(self, point: Any, radius: float, *, softness: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
        """The control points under a soft brush at a point on the model, and how strongly it acts:
        1 out to ``(1 - softness) * radius`` from their Greville point, then a smoothstep to 0 at
        ``radius`` (the mesh brush's profile, :func:`falloff.engine.paint.brush_profile`).

        Returns
        -------
        indices : (k,) int64
        factor : (k,) float64 in (0, 1]
        """
        s = float(softness)
        if not 0.0 <= s <= 1.0:
            raise NurbsError(f"brush softness must lie in [0, 1], got {softness}")
        p = np.asarray(point, dtype=np.float64).reshape(3)
        idx = np.flatnonzero(self.cvs_near(p, radius))
        d = np.linalg.norm(self.greville_points()[idx] - p, axis=1)
        r = max(float(radius), 1e-300)
        inner = (1.0 - s) * r
        t = np.clip((d - inner) / max(r - inner, 1e-300), 0.0, 1.0)
        f = 1.0 - t * t * (3.0 - 2.0 * t)
        f[d <= inner] = 1.0
        return idx.astype(np.int64), np.maximum(f, 1e-6)

    def cvs_near(self, point: Any, radius: float) -> np.ndarray:
        """(n,) bool: the control points whose Greville point lies within ``radius`` of ``point``
        (straight line), and always the nearest one: what a brush dab on the model selects."""
        p = np.asarray(point, dtype=np.float64).reshape(3)
        out = np.zeros(self.n_points, dtype=bool)
        out[self._greville_tree.query_ball_point(p, float(radius))] = True
        out[self.nearest_cv(p)] = True
        return out

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write an OpenNURBS ``.3dm`` file (Rhino's format) through rhino3dm."""
        rhino.write_3dm(path, [self.to_dict()])

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        a, b = self.to_dict(), other.to_dict()  # type: ignore[attr-defined]
        a.pop("name"), b.pop("name")
        return a == b

    __hash__ = None  # type: ignore[assignment]
