"""NURBS surfaces, weighed on their control points.

The patent names "polygonal meshes and parametric surfaces" as the two common model kinds, and
control points as the points a deformation acts on for the second. A :class:`NurbsSurface` (and a
:class:`~falloff.engine.spline.SplineCurve`) is evaluated with scipy's B-spline basis (:mod:`falloff.engine.bspline`) in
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
from typing import Any

import numpy as np
import scipy.sparse as sp

from . import bspline, rhino
from .cvnet import coincident_pairs, grid_edges
from .errors import NurbsError
from .greville import GrevilleMarcher, grid_mesh
from .mesh import Mesh
from .parametric import (
    Parametric,
    Tessellation,
    check_control_points,
    check_rational_weights,
    check_resolution,
    display_parameters,
    distance_parameters,
)

__all__ = ["NurbsSurface"]


class NurbsSurface(Parametric):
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
        P = check_control_points(control_points, 3, "control_points")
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
        self._w = check_rational_weights(weights, (nu, nv))
        self.name = name or "surface"

    # ------------------------------------------------------------------ description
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
        ru, rv = check_resolution(resolution)
        us = display_parameters(self._knots[0], self._degree[0], ru)
        vs = display_parameters(self._knots[1], self._degree[1], rv)
        pts = self.evaluate_grid(us, vs)
        U, V = np.meshgrid(us, vs, indexing="ij")
        u, v = U.ravel(), V.ravel()
        return Tessellation(grid_mesh(pts, self.name), u, v, self.basis(u, v))

    def tessellate(self, resolution: Any = 8) -> Mesh:
        """A triangle mesh of the surface, ``resolution`` quads per knot span (see :meth:`tessellation`)."""
        return self.tessellation(resolution).mesh

    def _surface_front(self) -> GrevilleMarcher:
        us, iu = distance_parameters(self._knots[0], self._degree[0])
        vs, iv = distance_parameters(self._knots[1], self._degree[1])
        return GrevilleMarcher(self.evaluate_grid(us, vs), iu, iv, name=self.name)

    def _exact_front(self) -> GrevilleMarcher:
        us, iu = distance_parameters(self._knots[0], self._degree[0])
        vs, iv = distance_parameters(self._knots[1], self._degree[1])
        return GrevilleMarcher(self.evaluate_grid(us, vs), iu, iv, name=self.name, exact=True)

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
