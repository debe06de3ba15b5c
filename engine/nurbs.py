"""Parametric models: NURBS surfaces and spline curves, weighed on their control points.

The patent names "polygonal meshes and parametric surfaces" as the two common model kinds, and
control points as the points a deformation acts on for the second. A :class:`NurbsSurface` or
:class:`SplineCurve` is evaluated with scipy's B-spline basis (:mod:`falloff.engine.bspline`) in
homogeneous coordinates, so rational models (exact circles, cylinders) are exact. Their
``points`` are their control points, and ``net`` is the :class:`~falloff.engine.cvnet.ControlNet`
a :class:`~falloff.engine.Deformer` weighs: ``Deformer(...).weights(srf)`` has one weight per
control point. The metrics on control points are in ``docs/PARAMETRIC.md``.

>>> srf = NurbsSurface(cvs, degree=(3, 3))       # cvs: (nu, nv, 3)
>>> srf.evaluate(0.5, 1.0)                       # a point, u and v in the knots' own domain
>>> mesh = srf.tessellate(8)                     # 8 quads per knot span, for display
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import BSpline
from scipy.spatial import cKDTree

from . import bspline, rhino
from .cvnet import ControlNet, coincident_pairs, grid_edges, path_marcher, polygon_edges
from .errors import NurbsError
from .greville import GrevilleMarcher, grid_mesh
from .mesh import MAX_COORDINATE, Mesh

__all__ = ["NurbsSurface", "SplineCurve", "Tessellation"]

# Distance tessellation: each interval between neighbouring Greville or knot parameters is cut
# into enough pieces for about this many samples per direction (at least 2 pieces, at most 32).
_DISTANCE_SAMPLES = 256


def _control_points(value: Any, ndim: int, what: str) -> np.ndarray:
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


def _rational_weights(value: Any, shape: tuple[int, ...]) -> np.ndarray:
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


def _samples(breaks: np.ndarray, per_interval: int) -> tuple[np.ndarray, np.ndarray]:
    """Parameters cutting each interval between sorted unique ``breaks`` into ``per_interval`` pieces.

    Returns the (m,) parameters and the position of each break among them.
    """
    pieces = [np.linspace(a, b, per_interval + 1)[:-1] for a, b in zip(breaks[:-1], breaks[1:], strict=True)]
    x = np.r_[np.concatenate(pieces), breaks[-1]]
    return x, np.arange(len(breaks)) * per_interval


def _distance_parameters(knots: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Distance-tessellation parameters along one direction, and the index of each Greville value."""
    g = bspline.greville(knots, degree)
    lo, hi = bspline.domain(knots, degree)
    inner = knots[(knots > lo) & (knots < hi)]
    breaks = np.unique(np.r_[g, inner, lo, hi])
    per = int(np.clip(np.ceil(_DISTANCE_SAMPLES / max(len(breaks) - 1, 1)), 2, 32))
    x, at = _samples(breaks, per)
    return x, at[np.searchsorted(breaks, g)]


def _display_parameters(knots: np.ndarray, degree: int, resolution: int) -> np.ndarray:
    lo, hi = bspline.domain(knots, degree)
    spans = np.unique(np.r_[knots[(knots > lo) & (knots < hi)], lo, hi])
    return _samples(spans, resolution)[0]


def _check_resolution(resolution: Any) -> tuple[int, int]:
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


class _Parametric:
    """What NurbsSurface and SplineCurve share: points, net, copies, files."""

    name: str

    @property
    def points(self) -> np.ndarray:
        """(n, 3) control points in C order: the points a deformer weighs."""
        return self.control_points.reshape(-1, 3)  # type: ignore[attr-defined]

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def is_rational(self) -> bool:
        """True if the rational weights are not all equal."""
        w = self.weights  # type: ignore[attr-defined]
        return bool(np.ptp(w) > 0)

    @cached_property
    def net(self) -> ControlNet:
        """The control points with their net, as a Deformer weighs them (:class:`ControlNet`)."""
        return ControlNet(self.points, self._net_edges(), self._net_cells(), self._surface_front, name=self.name)

    def _net_edges(self) -> np.ndarray:
        raise NotImplementedError

    def _net_cells(self) -> int:
        raise NotImplementedError

    def _surface_front(self) -> Any:
        raise NotImplementedError

    def with_points(self, points: Any) -> Any:
        """The same model (degree, knots, rational weights) with new control points (n, 3)."""
        raise NotImplementedError

    def greville_points(self) -> np.ndarray:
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


class NurbsSurface(_Parametric):
    """A (rational) B-spline surface; its control points are the points a deformer weighs.

    Parameters
    ----------
    control_points : (nu, nv, 3) array_like
        The control net; ``points`` lists it in C order (index ``i * nv + j``).
    degree : int or (int, int)
        Degree in u and v (3: bicubic).
    knots : (ku, kv), optional
        Knot vectors of nu + degree_u + 1 and nv + degree_v + 1 values (or Rhino's form, 2 fewer
        each); None, or None for one direction, gives a clamped uniform vector on [0, spans].
    weights : (nu, nv) array_like, optional
        Rational weights, positive; 1 (a plain B-spline surface) when None.
    name : str, optional

    Raises
    ------
    NurbsError
        Wrong shapes, too few control points for the degree, a bad knot vector, non-positive
        weights.
    """

    def __init__(
        self,
        control_points: Any,
        degree: Any = (3, 3),
        knots: Any = None,
        weights: Any = None,
        name: str | None = None,
    ) -> None:
        P = _control_points(control_points, 3, "control_points")
        nu, nv, _ = P.shape
        deg = np.atleast_1d(np.asarray(degree, dtype=object)).reshape(-1)
        if deg.size not in (1, 2):
            raise NurbsError(f"degree must be an int or a pair (degree_u, degree_v), got {degree!r}")
        p = bspline.check_degree(deg[0], nu, "u")
        q = bspline.check_degree(deg[-1], nv, "v")
        if knots is None:
            ku = kv = None
        else:
            try:
                ku, kv = knots
            except (TypeError, ValueError):
                raise NurbsError("knots must be a pair (knots_u, knots_v) or None") from None
            if any(k is not None and np.ndim(k) != 1 for k in (ku, kv)):
                raise NurbsError("knots must be a pair (knots_u, knots_v) of lists (or None for each), not numbers")
        self._P = P
        self._degree = (p, q)
        self._knots = (bspline.check_knots(ku, nu, p, "u"), bspline.check_knots(kv, nv, q, "v"))
        self._w = _rational_weights(weights, (nu, nv))
        self.name = name or "surface"

    # ------------------------------------------------------------------ description
    @property
    def control_points(self) -> np.ndarray:
        """(nu, nv, 3) control net, read-only."""
        return self._P

    @property
    def weights(self) -> np.ndarray:
        """(nu, nv) rational weights, read-only."""
        return self._w

    @property
    def degree(self) -> tuple[int, int]:
        """The polynomial degrees ``(p, q)`` in u and v."""
        return self._degree

    @property
    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """Full knot vectors (nu + p + 1,), (nv + q + 1,)."""
        return self._knots

    @property
    def shape(self) -> tuple[int, int]:
        """(nu, nv) control points along u and v."""
        return self._P.shape[:2]  # type: ignore[return-value]

    @property
    def domain(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """((u0, u1), (v0, v1)): where the surface is defined."""
        return (bspline.domain(self._knots[0], self._degree[0]), bspline.domain(self._knots[1], self._degree[1]))

    def __repr__(self) -> str:
        nu, nv = self.shape
        return (
            f"NurbsSurface({self.name!r}, {nu}x{nv} control points, degree={self._degree}, "
            f"rational={self.is_rational})"
        )

    # ------------------------------------------------------------------ evaluation
    def greville(self) -> tuple[np.ndarray, np.ndarray]:
        """Greville abscissae (nu,), (nv,): where each row and column of control points pulls most."""
        return bspline.greville(self._knots[0], self._degree[0]), bspline.greville(self._knots[1], self._degree[1])

    def greville_points(self) -> np.ndarray:
        """(nu * nv, 3) surface points at the control points' Greville parameters, C order."""
        gu, gv = self.greville()
        return self.evaluate_grid(gu, gv).reshape(-1, 3)

    def evaluate(self, u: Any, v: Any) -> np.ndarray:
        """Surface points S(u, v) for broadcastable parameter arrays, in the knots' own domain.

        Returns
        -------
        (..., 3) float64
        """
        uu, vv = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        R = self.basis(uu.reshape(-1), vv.reshape(-1))
        return np.asarray(R @ self.points).reshape(*uu.shape, 3)

    def basis(self, u: Any, v: Any) -> Any:
        """Rational basis R_k(u, v) at m parameter pairs: an (m, nu * nv) scipy CSR matrix.

        ``basis(u, v) @ points`` are the surface points; each row sums to 1.
        """
        ku, kv = self._knots
        p, q = self._degree
        uu = bspline.check_parameters(np.asarray(u).reshape(-1), ku, p, "u")
        vv = bspline.check_parameters(np.asarray(v).reshape(-1), kv, q, "v")
        if uu.shape != vv.shape:
            raise NurbsError(f"u and v must have the same length, got {len(uu)} and {len(vv)}")
        cu, bu = bspline.basis(uu, ku, p)
        cv, bv = bspline.basis(vv, kv, q)
        nv = self.shape[1]
        cols = (cu[:, :, None] * nv + cv[:, None, :]).reshape(len(uu), -1)
        vals = (bu[:, :, None] * bv[:, None, :]).reshape(len(uu), -1) * self._w.reshape(-1)[cols]
        vals /= vals.sum(axis=1, keepdims=True)
        k = cols.shape[1]
        return sp.csr_matrix(
            (vals.ravel(), cols.ravel(), np.arange(0, len(uu) * k + 1, k)), shape=(len(uu), self.n_points)
        )

    def evaluate_grid(self, us: Any, vs: Any) -> np.ndarray:
        """Surface points on the tensor grid of parameters ``us`` (mu,) x ``vs`` (mv,): (mu, mv, 3)."""
        ku, kv = self._knots
        p, q = self._degree
        Bu = bspline.dense_basis(bspline.check_parameters(us, ku, p, "u").reshape(-1), ku, p)
        Bv = bspline.dense_basis(bspline.check_parameters(vs, kv, q, "v").reshape(-1), kv, q)
        w = self._w
        den = Bu @ w @ Bv.T
        num = np.einsum("ai,ijc,bj->abc", Bu, self._P * w[..., None], Bv, optimize=True)
        return num / den[..., None]

    def tessellation(self, resolution: Any = 8) -> Tessellation:
        """A triangle mesh of the surface with ``resolution`` quads per knot span in each direction
        (an int, or a pair for u and v), and each vertex's parameters and rational basis."""
        ru, rv = _check_resolution(resolution)
        us = _display_parameters(self._knots[0], self._degree[0], ru)
        vs = _display_parameters(self._knots[1], self._degree[1], rv)
        pts = self.evaluate_grid(us, vs)
        U, V = np.meshgrid(us, vs, indexing="ij")
        u, v = U.ravel(), V.ravel()
        return Tessellation(grid_mesh(pts, self.name), u, v, self.basis(u, v))

    def tessellate(self, resolution: Any = 8) -> Mesh:
        """A triangle mesh of the surface, ``resolution`` quads per knot span (see :meth:`tessellation`)."""
        return self.tessellation(resolution).mesh

    def _surface_front(self) -> GrevilleMarcher:
        us, iu = _distance_parameters(self._knots[0], self._degree[0])
        vs, iv = _distance_parameters(self._knots[1], self._degree[1])
        return GrevilleMarcher(self.evaluate_grid(us, vs), iu, iv, name=self.name)

    def _net_edges(self) -> np.ndarray:
        # the net's rows and columns, and zero-length links between CVs at the same place (a seam)
        return np.concatenate([grid_edges(*self.shape), coincident_pairs(self.points)])

    def _net_cells(self) -> int:
        nu, nv = self.shape
        return (nu - 1) * (nv - 1)

    # ------------------------------------------------------------------ copies and files
    def with_points(self, points: Any) -> NurbsSurface:
        """The same surface (degree, knots, rational weights) with control points ``points``
        of shape (nu * nv, 3) or (nu, nv, 3)."""
        nu, nv = self.shape
        P = np.asarray(points, dtype=np.float64)
        if P.size != nu * nv * 3:
            raise NurbsError(f"new control points must be ({nu * nv}, 3) or ({nu}, {nv}, 3), got {P.shape}")
        return NurbsSurface(P.reshape(nu, nv, 3), self._degree, self._knots, self._w, name=self.name)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able description (for the project file)."""
        return {
            "kind": "nurbs_surface",
            "name": self.name,
            "degree": list(self._degree),
            "control_points": self._P.tolist(),
            "knots": [self._knots[0].tolist(), self._knots[1].tolist()],
            "weights": self._w.tolist(),
        }

    @classmethod
    def from_dict(cls, d: Any) -> NurbsSurface:
        """Rebuild from :meth:`to_dict` output (validated)."""
        if not isinstance(d, dict) or d.get("kind") != "nurbs_surface":
            raise NurbsError("a saved NURBS surface must be a dict with kind 'nurbs_surface'")
        return cls(d.get("control_points"), d.get("degree", (3, 3)), d.get("knots"), d.get("weights"),
                   name=d.get("name") if isinstance(d.get("name"), str) else None)

    @classmethod
    def load(cls, path: str | os.PathLike[str], name: str | None = None) -> NurbsSurface:
        """The first NURBS surface (or the one called ``name``) in a ``.3dm`` file.

        Any surface Rhino can convert (planes, revolutions, a Brep's faces untrimmed) is read
        as its NURBS form.
        """
        return NurbsSurface.from_dict(rhino.read_3dm(path, kind="surface", name=name))


class SplineCurve(_Parametric):
    """A (rational) B-spline curve; its control points are the points a deformer weighs.

    Parameters
    ----------
    control_points : (k, 3) array_like
    degree : int
    knots : (k + degree + 1,) array_like, optional
        None gives a clamped uniform vector on [0, spans] (Rhino's form with 2 fewer is accepted).
    weights : (k,) array_like, optional
        Positive rational weights; 1 when None.
    name : str, optional
    """

    def __init__(
        self, control_points: Any, degree: int = 3, knots: Any = None, weights: Any = None, name: str | None = None
    ) -> None:
        P = _control_points(control_points, 2, "control_points")
        self._P = P
        self._degree = bspline.check_degree(degree, len(P), "curve")
        self._knots = bspline.check_knots(knots, len(P), self._degree, "curve")
        self._w = _rational_weights(weights, (len(P),))
        self.name = name or "curve"

    @property
    def control_points(self) -> np.ndarray:
        """(k, 3) control polygon, read-only."""
        return self._P

    @property
    def weights(self) -> np.ndarray:
        """(k,) rational weights, read-only."""
        return self._w

    @property
    def degree(self) -> int:
        """The polynomial degree."""
        return self._degree

    @property
    def knots(self) -> np.ndarray:
        """Full knot vector (k + degree + 1,)."""
        return self._knots

    @property
    def domain(self) -> tuple[float, float]:
        """The parameter interval ``(t_min, t_max)`` the curve is defined on."""
        return bspline.domain(self._knots, self._degree)

    def __repr__(self) -> str:
        return f"SplineCurve({self.name!r}, {len(self._P)} control points, degree={self._degree})"

    def greville(self) -> np.ndarray:
        """(k,) Greville abscissae."""
        return bspline.greville(self._knots, self._degree)

    def greville_points(self) -> np.ndarray:
        """(k, 3) curve points at the Greville abscissae."""
        return self.evaluate(self.greville())

    def basis(self, t: Any) -> Any:
        """Rational basis R_i(t) at m parameters: an (m, k) scipy CSR matrix."""
        tt = bspline.check_parameters(np.asarray(t).reshape(-1), self._knots, self._degree, "t")
        cols, vals = bspline.basis(tt, self._knots, self._degree)
        vals = vals * self._w[cols]
        vals /= vals.sum(axis=1, keepdims=True)
        k = cols.shape[1]
        return sp.csr_matrix((vals.ravel(), cols.ravel(), np.arange(0, len(tt) * k + 1, k)),
                             shape=(len(tt), len(self._P)))

    def evaluate(self, t: Any) -> np.ndarray:
        """Curve points C(t), t in the knots' own domain: (..., 3)."""
        tt = np.asarray(t, dtype=np.float64)
        return np.asarray(self.basis(tt.reshape(-1)) @ self._P).reshape(*tt.shape, 3)

    def derivative(self, t: Any) -> np.ndarray:
        """First derivative C'(t): (..., 3) (quotient rule on the homogeneous curve)."""
        tt = bspline.check_parameters(np.asarray(t, dtype=np.float64), self._knots, self._degree, "t")
        hom = np.c_[self._P * self._w[:, None], self._w]
        s = BSpline(self._knots, hom, self._degree)
        A, dA = s(tt), s.derivative()(tt)
        w, dw = A[..., 3:], dA[..., 3:]
        return (dA[..., :3] - dw * (A[..., :3] / w)) / w

    def arc_length(self, a: float, b: float) -> float:
        """Length of the curve between parameters ``a`` and ``b`` (Gauss-Legendre on each knot span)."""
        lo, hi = sorted((float(a), float(b)))
        knots = self._knots[(self._knots > lo) & (self._knots < hi)]
        breaks = np.unique(np.r_[lo, knots, hi])
        x, wq = np.polynomial.legendre.leggauss(16)
        total = 0.0
        for s, e in zip(breaks[:-1], breaks[1:], strict=True):
            t = 0.5 * (e - s) * x + 0.5 * (e + s)
            total += 0.5 * (e - s) * float(wq @ np.linalg.norm(self.derivative(t), axis=1))
        return total

    def tessellation(self, resolution: Any = 16) -> Tessellation:
        """Samples along the curve, ``resolution`` segments per knot span: a face-less Mesh of
        the polyline's points, with their parameters and basis (the widget draws the line)."""
        ru, _ = _check_resolution(resolution)
        ts = _display_parameters(self._knots, self._degree, ru)
        pts = self.evaluate(ts)
        return Tessellation(Mesh(pts, name=self.name), ts, np.zeros_like(ts), self.basis(ts))

    def tessellate(self, resolution: Any = 16) -> Mesh:
        """The curve sampled at ``resolution`` points per knot span (a Mesh without faces)."""
        return self.tessellation(resolution).mesh

    def tube(self, radius: float | None = None, sides: int = 8, resolution: Any = 16) -> Tessellation:
        """A thin closed-profile tube around the curve, for exports that need triangles (glTF, USD).

        Rings of ``sides`` vertices at the samples of :meth:`tessellation`, framed by parallel
        transport (no twist); each ring vertex carries the basis of its curve point, so weights
        interpolated onto the tube are those of the curve.

        Parameters
        ----------
        radius : float, optional
            Default: 0.5 % of the control points' bounding-box diagonal.
        sides : int
            Vertices per ring (>= 3).
        """
        if int(sides) < 3:
            raise NurbsError(f"a tube needs at least 3 sides, got {sides}")
        line = self.tessellation(resolution)
        C = line.mesh.vertices
        r = 0.005 * self.net.scale if radius is None else float(radius)
        if not np.isfinite(r) or r <= 0:
            raise NurbsError(f"tube radius must be a positive number, got {radius!r}")
        T = self.derivative(line.u)
        T /= np.maximum(np.linalg.norm(T, axis=1, keepdims=True), 1e-300)
        seed = np.eye(3)[np.argmin(np.abs(T[0]))]
        N = np.zeros_like(T)
        N[0] = np.cross(T[0], seed)
        for i in range(len(T)):  # parallel transport: keep the previous normal, minus its tangent part
            prev = N[i - 1] if i else N[0]
            n = prev - (prev @ T[i]) * T[i]
            N[i] = n / max(np.linalg.norm(n), 1e-300)
        B = np.cross(T, N)
        phi = 2 * np.pi * np.arange(int(sides)) / int(sides)
        ring = np.cos(phi)[None, :, None] * N[:, None, :] + np.sin(phi)[None, :, None] * B[:, None, :]
        pts = C[:, None, :] + r * ring
        m, k = len(C), int(sides)
        a, b = np.meshgrid(np.arange(m - 1), np.arange(k), indexing="ij")
        p0 = (a * k + b).ravel()
        p1 = (a * k + (b + 1) % k).ravel()
        faces = np.concatenate([np.stack([p0, p0 + k, p1 + k], 1), np.stack([p0, p1 + k, p1], 1)])
        rows = np.repeat(np.arange(m), k)
        mesh = Mesh(pts.reshape(-1, 3), faces, name=self.name)
        return Tessellation(mesh, line.u[rows], line.v[rows], line.basis[rows])

    def _surface_front(self) -> Any:
        g = self.greville()
        steps = [self.arc_length(a, b) for a, b in zip(g[:-1], g[1:], strict=True)]
        return path_marcher(len(g), np.asarray(steps))

    def _net_edges(self) -> np.ndarray:
        return polygon_edges(len(self._P))

    def _net_cells(self) -> int:
        return len(self._P) - 1

    def with_points(self, points: Any) -> SplineCurve:
        """The same curve with control points ``points`` (k, 3)."""
        P = np.asarray(points, dtype=np.float64)
        if P.size != self._P.size:
            raise NurbsError(f"new control points must be ({len(self._P)}, 3), got {P.shape}")
        return SplineCurve(P.reshape(-1, 3), self._degree, self._knots, self._w, name=self.name)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (control points, weights, knots, degree, name) for :meth:`from_dict` and project files."""
        return {
            "kind": "spline_curve",
            "name": self.name,
            "degree": self._degree,
            "control_points": self._P.tolist(),
            "knots": self._knots.tolist(),
            "weights": self._w.tolist(),
        }

    @classmethod
    def from_dict(cls, d: Any) -> SplineCurve:
        """Rebuild a curve from :meth:`to_dict` output (validated; :class:`NurbsError` on bad data)."""
        if not isinstance(d, dict) or d.get("kind") != "spline_curve":
            raise NurbsError("a saved spline curve must be a dict with kind 'spline_curve'")
        return cls(d.get("control_points"), d.get("degree", 3), d.get("knots"), d.get("weights"),
                   name=d.get("name") if isinstance(d.get("name"), str) else None)

    @classmethod
    def load(cls, path: str | os.PathLike[str], name: str | None = None) -> SplineCurve:
        """The first NURBS curve (or the one called ``name``) in a ``.3dm`` file."""
        return SplineCurve.from_dict(rhino.read_3dm(path, kind="curve", name=name))


def model_from_dict(d: Any) -> NurbsSurface | SplineCurve:
    """A parametric model from its :meth:`to_dict` form."""
    kind = d.get("kind") if isinstance(d, dict) else None
    if kind == "nurbs_surface":
        return NurbsSurface.from_dict(d)
    if kind == "spline_curve":
        return SplineCurve.from_dict(d)
    raise NurbsError(f"unknown parametric model kind {kind!r}; expected 'nurbs_surface' or 'spline_curve'")
