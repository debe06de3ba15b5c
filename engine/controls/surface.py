"""The surface control: points follow their closest point on a triangulated control surface."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..errors import ControlError
from .base import BLOCK, MovedPoints, as_points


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
    p = as_points(points)
    tri = np.asarray(triangles, dtype=np.float64)
    if tri.ndim != 3 or tri.shape[1:] != (3, 3) or len(tri) == 0:
        raise ControlError(f"triangles must have shape (m, 3, 3) with m >= 1, got {tri.shape}")
    if len(p) * len(tri) > _BRUTE_FORCE_PAIRS:
        return _closest_with_tree(p, tri)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    face = np.empty(len(p), dtype=np.int64)
    bary = np.empty((len(p), 3), dtype=np.float64)
    for start in range(0, len(p), BLOCK):
        q = p[start : start + BLOCK][:, None, :]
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
    for start in range(0, len(p), BLOCK):
        q = p[start : start + BLOCK]
        lists = tree.query_ball_point(q, reach[start : start + BLOCK])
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


class SurfaceControl(MovedPoints):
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

    @classmethod
    def from_dict(cls, d: dict) -> SurfaceControl:
        """Rebuild from :meth:`to_dict` output."""
        return cls(d["vertices"], d["faces"], d.get("deformed"))
    _rest = "vertices"
    _what = "patch vertices"

    def __init__(self, vertices: Any, faces: Any, deformed: Any = None) -> None:
        v = as_points(vertices, "patch vertices")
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
        p = as_points(points)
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
