"""Boundary segments the intrinsic triangulation flipped away: where their fronts start.

A boundary polyline is made of mesh edges (the straight-line metric measures to them). The
march starts a segment a-b at the far corner p of each face (a, b, p) that has it (the distance
from p to the segment in that face, exact, with p's radii to a and b) and from its two ends'
fans. Where the intrinsic Delaunay triangulation (:mod:`falloff.engine.intrinsic`) flipped the
edge away, no face of the march has it, and the front would know only its two ends: distances
next to it came out long (up to 5x on a square with 94% obtuse faces). :class:`FlippedEdges`
lists, once per mesh, the same starts for every such edge from the mesh's own faces: each face
is flat, so p's distance to the segment in it is the straight line, a path on the surface however
many flips crossed it; and an angle in a vertex's own fan is one in its intrinsic fan plus a
constant (the same cone laid out from another edge), read off an edge no flip took.
"""

from __future__ import annotations

import numpy as np

from .fans import incidences


class _Lookup:
    """Sorted integer keys: ``find(keys)`` gives the row each key came from (-1: absent)."""

    def __init__(self, keys: np.ndarray) -> None:
        self.order = np.argsort(keys, kind="stable")
        self.keys = keys[self.order]

    def find(self, want: np.ndarray) -> np.ndarray:
        if len(self.keys) == 0:
            return np.full(len(want), -1, dtype=np.int64)
        pos = np.minimum(np.searchsorted(self.keys, want), len(self.keys) - 1)
        return np.where(self.keys[pos] == want, self.order[pos], -1)


def _edge_angles(g: dict, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every directed edge v->o of the incidences ``g``: key ``v * n + o``, its angle in v's fan
    and the fan's id, (2k,) each."""
    owner = np.repeat(np.arange(n, dtype=np.int64), np.diff(g["ptr"]))
    keys = np.concatenate([owner * n + g["other"][:, 0], owner * n + g["other"][:, 1]])
    return keys, np.concatenate([g["th"][:, 0], g["th"][:, 1]]), np.concatenate([g["wg"], g["wg"]])


class FlippedEdges:
    """The mesh edges that the intrinsic triangulation ``tri`` flipped away, and their starts.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
        The mesh's own faces.
    tri : (m, 3) int64
        The intrinsic triangulation (:func:`falloff.engine.intrinsic.delaunay`).
    g : dict
        Its incidences (:func:`falloff.engine.fans.incidences`).

    With no faces (no flips), there is nothing to look up and every list is empty.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, tri: np.ndarray, g: dict) -> None:
        self.V = np.asarray(vertices, dtype=np.float64)
        self.F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        n = self.n = len(self.V)
        if len(self.F) == 0:  # nothing flipped (the caller passes no faces): nothing to look up
            self.p = self.A = self.B = np.zeros(0, dtype=np.int64)
            self.edges = np.zeros((0, 2), dtype=np.int64)
            self._mesh = _Lookup(np.zeros(0, dtype=np.int64))
            self._th0 = np.zeros(0)
            self._offset = np.zeros(n)
            self._fan_of = np.full(n, -1, dtype=np.int64)
            return
        keys, self._th, self._fan = _edge_angles(g, n)
        self._intr = _Lookup(keys)
        F = self.F
        a, b, p = F.ravel(), F[:, [1, 2, 0]].ravel(), F[:, [2, 0, 1]].ravel()
        A, B = np.minimum(a, b), np.maximum(a, b)
        lost = (self._intr.find(A * n + B) < 0) & (A != B) & (p != A) & (p != B)
        # per mesh face with a lost edge: its far corner p and the edge's ends A < B
        self.p, self.A, self.B = p[lost], A[lost], B[lost]
        self.edges = np.unique(np.stack([self.A, self.B], axis=1), axis=0).reshape(-1, 2)
        # the mesh's own fans at every vertex concerned, and each one's offset to its intrinsic fan
        near = np.unique(np.concatenate([self.p, self.A, self.B]))
        sub = F[np.isin(F, near).any(axis=1)]
        g0 = incidences(sub, np.linalg.norm(self.V[sub[:, [1, 2, 0]]] - self.V[sub], axis=2),
                        np.ones(sub.shape, bool), n)
        keys0, self._th0, fan0 = _edge_angles(g0, n)
        self._mesh = _Lookup(np.where(fan0 >= 0, keys0, -1))
        hit = self._intr.find(keys0)
        ref = np.flatnonzero((fan0 >= 0) & (hit >= 0))
        verts, first = np.unique(keys0[ref] // n, return_index=True)
        self._offset = np.full(n, np.nan)
        self._fan_of = np.full(n, -1, dtype=np.int64)
        self._offset[verts] = self._th[hit[ref[first]]] - self._th0[ref[first]]
        self._fan_of[verts] = self._fan[hit[ref[first]]]

    def angle(self, v: np.ndarray, o: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The angle of mesh edge v->o in v's intrinsic fan, and that fan (-1: unknown), (k,)."""
        row = self._mesh.find(v * self.n + o)
        ok = (row >= 0) & (self._fan_of[v] >= 0)
        return (np.where(ok, self._th0[np.maximum(row, 0)] + self._offset[v], 0.0),
                np.where(ok, self._fan_of[v], -1))

    def starts(self) -> tuple[np.ndarray, np.ndarray]:
        """Where each lost edge's front starts: the far corner p of each mesh face with it.

        Returns
        -------
        ints : (k, 5) int64
            p, the edge's ends A < B, the segment's feature id ``n + A * n + B``, and the fan of
            p the angles below are in (-1: unknown, no angles).
        floats : (k, 5) float64
            p's distance to the segment in that face, its radii to A and B, and their angles.
        """
        p, A, B, V, n = self.p, self.A, self.B, self.V, self.n
        e = V[B] - V[A]
        w = V[p] - V[A]
        s = np.clip(np.einsum("ij,ij->i", w, e) / np.maximum(np.einsum("ij,ij->i", e, e), 1e-300), 0.0, 1.0)
        ta, fa = self.angle(p, A)
        tb, fb = self.angle(p, B)
        ok = (fa == fb) & (fa >= 0)
        ints = np.stack([p, A, B, n + A * n + B, np.where(ok, fa, -1)], axis=1)
        floats = np.stack([np.linalg.norm(w - s[:, None] * e, axis=1), np.linalg.norm(w, axis=1),
                           np.linalg.norm(V[p] - V[B], axis=1), np.where(ok, ta, 0.0), np.where(ok, tb, 0.0)], axis=1)
        return np.ascontiguousarray(ints), np.ascontiguousarray(floats)

    def ends(self) -> tuple[np.ndarray, ...]:
        """Per vertex, its lost edges, for the start from an end's fan.

        Returns ``ptr`` (n + 1,) CSR offsets and per row (k,): the other end, the length, its
        angle in the vertex's intrinsic fan, and that fan (-1: unknown).
        """
        v = np.concatenate([self.edges[:, 0], self.edges[:, 1]]).astype(np.int64)
        o = np.concatenate([self.edges[:, 1], self.edges[:, 0]]).astype(np.int64)
        order = np.argsort(v, kind="stable")
        v, o = v[order], o[order]
        ptr = np.zeros(self.n + 1, dtype=np.int64)
        np.cumsum(np.bincount(v, minlength=self.n), out=ptr[1:])
        angle, fan = self.angle(v, o)
        return ptr, o, np.linalg.norm(self.V[v] - self.V[o], axis=1), angle, fan.astype(np.int64)
