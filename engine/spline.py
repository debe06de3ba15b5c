"""Spline curves (rational B-splines), weighed on their control points.

A :class:`SplineCurve` is evaluated with scipy's B-spline basis (:mod:`falloff.engine.bspline`) in
homogeneous coordinates, so rational curves (exact circles) are exact; :meth:`SplineCurve.tube` is
the thin tube a skinned export writes. See :mod:`falloff.engine.parametric` for what it shares
with :class:`~falloff.engine.nurbs.NurbsSurface`.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import BSpline

from . import bspline, rhino
from .cvnet import path_marcher, polygon_edges
from .errors import NurbsError
from .mesh import Mesh
from .parametric import (
    Parametric,
    Tessellation,
    check_control_points,
    check_rational_weights,
    check_resolution,
    display_parameters,
)

__all__ = ["SplineCurve"]


class SplineCurve(Parametric):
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
        P = check_control_points(control_points, 2, "control_points")
        self._P = P
        self._degree = bspline.check_degree(degree, len(P), "curve")
        self._knots = bspline.check_knots(knots, len(P), self._degree, "curve")
        self._w = check_rational_weights(weights, (len(P),))
        self.name = name or "curve"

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
        ru, _ = check_resolution(resolution)
        ts = display_parameters(self._knots, self._degree, ru)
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
