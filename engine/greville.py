"""The ``"surface"`` metric on a NURBS surface's control points: fronts across the evaluated surface.

A control point has its most influence on the surface at its Greville point S(g_i, g_j), where
g are the Greville abscissae (knot averages). The distance between two control points "across
the surface" is the geodesic distance between their Greville points, measured on a fine
tessellation of the evaluated surface whose parameter grid contains every Greville line, so each
Greville point is a tessellation vertex. The fronts are the mesh's own fast marching
(:class:`falloff.engine.fmm.Marcher`), so the distance follows the surface, not the control net,
where the net cuts corners (a half cylinder's net is half a square around its circle).

A set of source control points (a region's boundary) is seeded as on a mesh, where a boundary is
its vertices and the edges joining them: each source's Greville point plus the tessellation
vertices on the iso-parameter segment between the Greville points of two sources next to each
other on the net. On a flat plane a straight row of boundary control points is then a straight
seed line, and the weights are exact (the patent's FIG. 5C).

With ``exact=True`` the same seeds go to the tessellation's exact solver
(:class:`falloff.engine.windows.WindowMarcher`, the ``"exact"`` metric) in place of fast
marching: the seed lines, iso-segments of the tessellation at zero start distance, are then
polyline sources, and the distance is the exact shortest path over the tessellation.

The fronts are not kept out of a region's interior (the ``regions``/``blocked`` arguments of a
mesh front): on a continuous surface a path into a region meets that region's boundary first,
so blocking changes only the cost, and the tessellation is small.
"""

from __future__ import annotations

import warnings

import numpy as np

from .cvnet import weld_labels
from .fmm import Marcher
from .mesh import DegenerateFacesWarning, Mesh
from .windows import WindowMarcher


def grid_faces(mu: int, mv: int) -> np.ndarray:
    """(2 (mu - 1)(mv - 1), 3) triangles of an (mu, mv) vertex grid numbered ``a * mv + b``."""
    a, b = np.meshgrid(np.arange(mu - 1), np.arange(mv - 1), indexing="ij")
    p = (a * mv + b).ravel()
    q = p + mv
    return np.concatenate([np.stack([p, q, q + 1], axis=1), np.stack([p, q + 1, p + 1], axis=1)]).astype(np.int64)


def grid_mesh(points: np.ndarray, name: str) -> Mesh:
    """A Mesh of an (mu, mv, 3) grid of surface points (collapsed rows at poles are kept)."""
    mu, mv, _ = points.shape
    with warnings.catch_warnings():
        # A pole (a sphere's collapsed row of CVs) gives zero-area triangles; the front uses their edges.
        warnings.simplefilter("ignore", DegenerateFacesWarning)
        return Mesh(points.reshape(-1, 3), grid_faces(mu, mv), name=name)


class GrevilleMarcher:
    """Surface-metric fronts between control points, on a tessellation through their Greville points.

    It answers the same queries as a mesh's :class:`~falloff.engine.fmm.Marcher`, with control
    point indices for sources and targets.

    Parameters
    ----------
    points : (mu, mv, 3) float64
        The evaluated surface on a parameter grid containing every Greville line.
    iu, iv : (nu,), (nv,) int64
        Grid row and column of each control point's Greville point.
    name : str
    exact : bool
        Exact distances over the tessellation (window propagation) in place of fast marching.
    """

    def __init__(self, points: np.ndarray, iu: np.ndarray, iv: np.ndarray, name: str = "surface",
                 exact: bool = False) -> None:
        mu, mv, _ = points.shape
        flat = points.reshape(-1, 3)
        # A closed surface (seam) or a pole evaluates to the same place from several grid vertices:
        # weld them so the fronts cross the seam and meet at the pole.
        self._label = weld_labels(flat)
        m = int(self._label.max()) + 1
        welded = np.zeros((m, 3))
        welded[self._label] = flat
        faces = self._label[grid_faces(mu, mv)]
        keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DegenerateFacesWarning)
            self.mesh = Mesh(welded, faces[keep], name=f"{name} (distance tessellation)")
        self._mv = mv
        self._iu = np.asarray(iu, dtype=np.int64)
        self._iv = np.asarray(iv, dtype=np.int64)
        self._nu, self._nv = len(self._iu), len(self._iv)
        self._n = self._nu * self._nv
        # tessellation vertex of each control point's Greville point, C order
        self.cv_vertex = self._label[(self._iu[:, None] * self._mv + self._iv[None, :]).ravel()]
        self._marcher: Marcher | WindowMarcher = self.mesh.window_marcher if exact else self.mesh.marcher

    def seeds(self, sources: np.ndarray, initial: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Tessellation vertices (and start distances) standing for a set of source control points.

        The sources' Greville points, and the tessellation vertices on the iso-segments between
        the Greville points of two sources that are neighbours on the net; start distances are
        interpolated along a segment.

        Returns
        -------
        vertices : (s,) int64, unique
        distances : (s,) float64
        """
        src = np.asarray(sources, dtype=np.int64).reshape(-1)
        d_src = np.zeros(len(src)) if initial is None else np.asarray(initial, dtype=np.float64).reshape(-1)
        is_src = np.zeros(self._n, dtype=bool)
        is_src[src] = True
        d_cv = np.full(self._n, np.inf)
        np.minimum.at(d_cv, src, d_src)
        verts = [self.cv_vertex[src]]  # welded indices; the lines below are mapped through the weld
        dists = [d_src]
        i, j = np.divmod(src, self._nv)
        for di, dj in ((1, 0), (0, 1)):
            ok = (i + di < self._nu) & (j + dj < self._nv)
            a = src[ok]
            b = a + di * self._nv + dj
            both = is_src[b]
            a, b = a[both], b[both]
            for p, q in zip(a.tolist(), b.tolist(), strict=True):
                pi, pj = divmod(p, self._nv)
                qi, qj = divmod(q, self._nv)
                if di:  # along u: rows iu[pi]..iu[qi] at column iv[pj]
                    rows = np.arange(self._iu[pi], self._iu[qi] + 1)
                    line = rows * self._mv + self._iv[pj]
                else:
                    cols = np.arange(self._iv[pj], self._iv[qj] + 1)
                    line = self._iu[pi] * self._mv + cols
                f = np.linspace(0.0, 1.0, len(line))
                verts.append(self._label[line])
                dists.append((1.0 - f) * d_cv[p] + f * d_cv[q])
        v = np.concatenate(verts)
        d = np.concatenate(dists)
        out = np.full(self.mesh.n_vertices, np.inf)
        np.minimum.at(out, v, d)
        uniq = np.unique(v)
        return uniq, out[uniq]

    def sparse(
        self,
        sources: np.ndarray,
        initial: np.ndarray | None = None,
        targets: np.ndarray | None = None,
        limit: float = np.inf,
        regions: tuple[np.ndarray, np.ndarray] | None = None,
        blocked: int = -1,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distances from source control points to the target control points (all when None).

        ``regions`` and ``blocked`` are accepted for the mesh front's signature and not used
        (see the module docstring).

        Returns
        -------
        indices : (k,) int64
            Control points reached within ``limit``.
        distances : (k,) float64
        """
        del regions, blocked
        seeds, d0 = self.seeds(sources, initial)
        cand = np.arange(self._n) if targets is None else np.unique(np.asarray(targets, dtype=np.int64))
        tv = None if targets is None else self.cv_vertex[cand]
        idx, vals = self._marcher.sparse(seeds, d0, tv, float(limit))
        full = np.full(self.mesh.n_vertices, np.inf)
        full[idx] = vals
        d = full[self.cv_vertex[cand]]
        ok = np.isfinite(d)
        return cand[ok], d[ok]

    def at(
        self,
        sources: np.ndarray,
        targets: np.ndarray,
        limit: float = np.inf,
        regions: tuple[np.ndarray, np.ndarray] | None = None,
        blocked: int = -1,
    ) -> np.ndarray:
        """Distances from source control points at the ``targets`` (t,) (+inf where unreached).

        :meth:`sparse` read at the targets, as the mesh front's ``at``.
        """
        targets = np.asarray(targets, dtype=np.int64)
        idx, vals = self.sparse(sources, None, targets, limit, regions, blocked)
        out = np.full(len(targets), np.inf)
        if len(idx):  # idx is sorted (a subset of the sorted unique targets)
            pos = np.minimum(np.searchsorted(idx, targets), len(idx) - 1)
            hit = idx[pos] == targets
            out[hit] = vals[pos[hit]]
        return out

    def field(self, sources: np.ndarray, initial: np.ndarray | None = None, limit: float = np.inf) -> np.ndarray:
        """(n,) distances from ``sources`` to every control point (+inf where unreached)."""
        idx, vals = self.sparse(sources, initial, None, limit)
        out = np.full(self._n, np.inf)
        out[idx] = vals
        return out
