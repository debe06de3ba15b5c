"""THE SURFACE FRONT BEFORE ISSUE 11, kept verbatim so the benchmarks can show before and after in one run.

Not used by falloff. Its original docstring follows.

Distance fronts over a triangle mesh: fast marching ("across surface") and Dijkstra ("along edges").

The front starts at a set of source vertices (a focal or falloff boundary) and advances in order
of distance, as the patent describes ("iteratively expand the focal boundary across the
surface"). Each vertex takes the smallest of:

- a triangle update from a face whose other two corners are settled. Fronts carry a radius (the
  distance to their virtual point source, "source tracking"): two round fronts give the
  point-source update, with the source unfolded into the triangle's plane (exact on flat
  geometry; 0.07% mean error on a 41k sphere, 0.2% on the Stanford bunny); straight fronts, as
  next to a boundary polyline, give the plane-wave update of Kimmel & Sethian (exact for a
  straight boundary on flat geometry: the patent's FIG. 5C). Both cut through faces, so the
  distance follows the surface, not its edges;
- the edge update ``d_v + |uv|``, which keeps the front going where no triangle update applies.

The march stops as soon as every target vertex is settled or the front passes ``limit``, and it
never enters the interior of its own source region: the cost of one query grows with the area
it covers, not with the mesh. A :class:`Marcher` precomputes per-incidence edge lengths once and
keeps a pool of work arrays, reset after each query in O(touched); two queries (the focal and the
falloff front) run in parallel threads, since the march releases the GIL.
"""

from __future__ import annotations

import heapq
import threading

import numpy as np
from numba import njit

_INF = np.inf


@njit(cache=True, inline="always")
def _tri_update(a, c, L2, dp, dq, rp, rq):
    """Arrival time at corner ``u`` of a triangle from its known corners ``p`` and ``q``.

    ``a = |p - u|^2``, ``c = |q - u|^2``, ``L2 = |p - q|^2``; ``dp``, ``dq`` the corners' times;
    ``rp``, ``rq`` their front radii: the distance to their virtual point source (+inf for a
    straight front, as next to a boundary polyline). Two round fronts give a point-source
    update: the source is unfolded into the triangle's plane, exact on flat geometry. Otherwise
    the plane-wave update (Kimmel-Sethian), exact for straight fronts.
    Returns (distance, radius); (inf, inf) when the wave does not cross the triangle.
    """
    b = 0.5 * (a + c - L2)
    det = a * c - b * b
    if det <= 1e-12 * a * c:
        return _INF, _INF
    if rp < _INF and rq < _INF:
        # The front's offset from its point source (0 for a real point source).
        off = 0.5 * ((dp - rp) + (dq - rq))
        r1 = dp - off
        r2 = dq - off
        if r1 >= 0.0 and r2 >= 0.0:
            # Unfold: p at the origin, q on the +x axis, u above; S on the far side of pq.
            L = np.sqrt(L2)
            ux = (a - c + L2) / (2.0 * L)
            uy2 = a - ux * ux
            sx = (r1 * r1 - r2 * r2 + L2) / (2.0 * L)
            sy2 = r1 * r1 - sx * sx
            if uy2 > 0.0 and sy2 >= 0.0:
                uy = np.sqrt(uy2)
                sy = -np.sqrt(sy2)
                xc = sx + (ux - sx) * (-sy) / (uy - sy)
                if xc >= 0.0 and xc <= L:
                    r = np.sqrt((ux - sx) ** 2 + (uy - sy) ** 2)
                    return r + off, r
    aa = L2
    bb = (c - b) * dp + (a - b) * dq
    cc = c * dp * dp - 2.0 * b * dp * dq + a * dq * dq - det
    disc = bb * bb - aa * cc
    if disc < 0.0:
        return _INF, _INF
    d = (bb + np.sqrt(disc)) / aa
    t1 = dp - d
    t2 = dq - d
    # Upwind: the wave reaching u must come through the triangle, i.e. -grad lies in the cone of
    # (p - u, q - u). With t = (dp - d, dq - d) that is (E^T E)^-1 t <= 0 componentwise.
    tol = 1e-12 * det / np.sqrt(aa)  # c * t1 is a length cubed, det a length to the fourth: scale-free
    if c * t1 - b * t2 > tol or a * t2 - b * t1 > tol:
        return _INF, _INF
    if rp < _INF and rq < _INF:
        return d, 0.5 * (rp + rq) + d - 0.5 * (dp + dq)
    return d, _INF


@njit(cache=True, inline="always")
def _touch(touched, n_touched, state, u):
    """Make ``u`` a trial vertex, listing it in ``touched`` (grown as needed) the first time."""
    if state[u] == 0:
        state[u] = 1
        if n_touched == len(touched):
            touched = np.concatenate((touched, np.empty(len(touched), dtype=np.int64)))
        touched[n_touched] = u
        n_touched += 1
    return touched, n_touched


@njit(cache=True)
def _settled(touched, n_touched, state, dist):
    """The settled vertices among ``touched``; trial ones (beyond an early stop) are reset."""
    out = 0
    for i in range(n_touched):
        v = touched[i]
        if state[v] == 2:
            touched[out] = v
            out += 1
        else:
            dist[v] = _INF
            state[v] = 0
    return touched[:out]


@njit(cache=True)
def _seed(sources, source_d, dist, state):
    """Start a front: the sources as trial vertices, in a heap of (distance, vertex).

    numba's typed heapq with lazy deletion: faster here than an indexed heap with decrease-key
    (measured: 43 vs 67 ms for Dijkstra over 164k vertices). Returns (heap, touched, n_touched).
    """
    heap = [(0.0, np.int64(0))]
    heap.pop()
    touched = np.empty(max(64, 2 * len(sources)), dtype=np.int64)
    n_touched = 0
    for s in range(len(sources)):
        v = sources[s]
        d = source_d[s]
        if d < dist[v]:
            touched, n_touched = _touch(touched, n_touched, state, v)
            dist[v] = d
            heapq.heappush(heap, (d, v))
    return heap, touched, n_touched


@njit(cache=True, nogil=True)
def _march(vf_ptr, other, sq, sources, source_d, dist, rad, state, target, n_targets, limit, code, blocked):
    """Run one front. Returns the touched vertex indices; their distances are left in ``dist``.

    ``state``: 0 far, 1 trial, 2 settled. ``target``: vertices the caller needs; the march ends
    once ``n_targets`` of them are settled (pass 0 to run to ``limit`` or to the end).
    """
    n = len(vf_ptr) - 1
    heap, touched, n_touched = _seed(sources, source_d, dist, state)
    for i in range(n_touched):
        rad[touched[i]] = dist[touched[i]]  # a source is a point (its start distance is its radius)
    # A source at distance 0 that shares a face with another such source lies on a boundary
    # polyline: its front is straight (radius inf). Isolated sources are points.
    for s in range(len(sources)):
        v = sources[s]
        if dist[v] != 0.0:
            continue
        for j in range(vf_ptr[v], vf_ptr[v + 1]):
            for k in range(2):
                o = other[j, k]
                if o != v and state[o] == 1 and dist[o] == 0.0:
                    rad[v] = _INF
    remaining = n_targets
    while len(heap) > 0:
        d, v = heapq.heappop(heap)
        if state[v] == 2 or d > dist[v]:
            continue  # a stale entry (the vertex was queued again with a smaller distance)
        if d > limit:
            break
        state[v] = 2
        if target[v]:
            remaining -= 1
            if n_targets > 0 and remaining == 0:
                break
        for j in range(vf_ptr[v], vf_ptr[v + 1]):
            for side in range(2):
                if side == 0:
                    u = other[j, 0]
                    w = other[j, 1]
                    a = sq[j, 0]  # |v - u|^2
                    c = sq[j, 2]  # |w - u|^2
                else:
                    u = other[j, 1]
                    w = other[j, 0]
                    a = sq[j, 1]
                    c = sq[j, 2]
                if u == v or state[u] == 2 or (state[u] == 0 and code[u] == blocked):
                    continue
                step = np.sqrt(a)
                cand = d + step
                crad = rad[v] + step
                if w != u and w != v and state[w] == 2:
                    L2 = sq[j, 1] if side == 0 else sq[j, 0]  # |v - w|^2
                    if d == 0.0 and dist[w] == 0.0:
                        # Both corners on the source set: a boundary segment, a straight front.
                        t, tr = _tri_update(a, c, L2, 0.0, 0.0, _INF, _INF)
                    else:
                        t, tr = _tri_update(a, c, L2, d, dist[w], rad[v], rad[w])
                    if t <= cand * (1.0 + 1e-12):  # on a tie the straighter front is the truer one
                        cand = t
                        crad = tr
                if cand < dist[u]:
                    touched, n_touched = _touch(touched, n_touched, state, u)
                    dist[u] = cand
                    rad[u] = crad
                    heapq.heappush(heap, (cand, u))
    # Trial vertices never settled are beyond the stop: they are not part of the answer.
    return _settled(touched, n_touched, state, dist), n


class _Workspace:
    """Per-query work arrays, reset after each query in O(touched)."""

    __slots__ = ("dist", "rad", "state", "target", "code")

    def __init__(self, n: int) -> None:
        self.dist = np.full(n, np.inf)
        self.rad = np.full(n, np.inf)
        self.state = np.zeros(n, dtype=np.int8)
        self.target = np.zeros(n, dtype=np.bool_)
        self.code = np.zeros(n, dtype=np.int8)


#: Region codes for ``blocked``: a front never enters the interior of its own source region.
UNAFFECTED, FALLOFF, FOCAL = 0, 1, 2


class Marcher:
    """A reusable surface-distance solver for one mesh (build once, query fast).

    Queries may run from several threads at once (the march releases the GIL); each takes a
    work-array set from a pool, so two fronts (focal and falloff) run in parallel.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
    vertex_faces : tuple of (n + 1,) and (k,) int64
        CSR vertex-to-face incidence (``Mesh.vertex_faces``).
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, vertex_faces: tuple[np.ndarray, np.ndarray]):
        V = np.ascontiguousarray(vertices, dtype=np.float64)
        f = np.ascontiguousarray(faces, dtype=np.int64)
        ptr, fid = (np.ascontiguousarray(a, dtype=np.int64) for a in vertex_faces)
        # Per incidence (vertex v in face f): the other two corners and the three squared edge
        # lengths |v-o1|^2, |v-o2|^2, |o1-o2|^2, so the march does arithmetic, not geometry.
        owner = np.repeat(np.arange(len(ptr) - 1), np.diff(ptr))
        tri = f[fid]
        corner = np.argmax(tri == owner[:, None], axis=1)
        o1 = tri[np.arange(len(tri)), (corner + 1) % 3]
        o2 = tri[np.arange(len(tri)), (corner + 2) % 3]
        self._other = np.ascontiguousarray(np.stack([o1, o2], axis=1))
        self._sq = np.ascontiguousarray(np.stack([
            ((V[owner] - V[o1]) ** 2).sum(axis=1),
            ((V[owner] - V[o2]) ** 2).sum(axis=1),
            ((V[o1] - V[o2]) ** 2).sum(axis=1),
        ], axis=1))
        self._ptr = ptr
        self._n = len(V)
        self._pool: list[_Workspace] = [_Workspace(self._n)]
        self._pool_lock = threading.Lock()

    def _run(self, ws: _Workspace, src, d0, n_t, limit, blocked):
        return _march(
            self._ptr, self._other, self._sq, src, d0,
            ws.dist, ws.rad, ws.state, ws.target, n_t, limit, ws.code, blocked,
        )

    def _take(self) -> _Workspace:
        with self._pool_lock:
            return self._pool.pop() if self._pool else _Workspace(self._n)

    def _give(self, ws: _Workspace) -> None:
        with self._pool_lock:
            self._pool.append(ws)

    def sparse(
        self,
        sources: np.ndarray,
        initial: np.ndarray | None = None,
        targets: np.ndarray | None = None,
        limit: float = np.inf,
        regions: tuple[np.ndarray, np.ndarray] | None = None,
        blocked: int = -1,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distances from ``sources`` to the vertices the front settled.

        Parameters
        ----------
        sources : (s,) int64
            Source vertex indices.
        initial : (s,) float64, optional
            Start distance of each source (default 0).
        targets : (t,) int64, optional
            Stop once all of these are settled (default: run until ``limit`` or the end).
        limit : float
            Stop once the front passes this distance.
        regions : (focal indices, falloff indices), optional
            With ``blocked``: the region the front must not enter (apart from its sources).
        blocked : int
            ``FOCAL`` or ``UNAFFECTED`` (every vertex in neither index set), or -1 for none.
            A shortest path to a region's boundary never crosses that region's interior, so
            the front skips it and its cost stays with the falloff region.

        Returns
        -------
        indices : (k,) int64
            Settled vertices, in the order the front reached them.
        distances : (k,) float64
        """
        src = np.ascontiguousarray(sources, dtype=np.int64)
        d0 = np.zeros(len(src)) if initial is None else np.ascontiguousarray(initial, dtype=np.float64)
        ws = self._take()
        tg = None
        try:
            n_t = 0
            if targets is not None and len(targets):
                tg = np.unique(np.asarray(targets, dtype=np.int64))
                ws.target[tg] = True
                n_t = len(tg)
            if regions is not None:
                # code: FOCAL / FALLOFF on the painted sets, UNAFFECTED (0) everywhere else
                ws.code[regions[0]] = FOCAL
                ws.code[regions[1]] = FALLOFF
            idx, _ = self._run(ws, src, d0, n_t, float(limit), blocked if regions is not None else -1)
            vals = ws.dist[idx].copy()
            # Reset only what this query touched, so the next one starts clean in O(touched).
            ws.dist[idx] = np.inf
            ws.state[idx] = 0
        finally:
            if tg is not None:
                ws.target[tg] = False
            if regions is not None:
                ws.code[regions[0]] = 0
                ws.code[regions[1]] = 0
            self._give(ws)
        return idx.copy(), vals

    def field(self, sources: np.ndarray, initial: np.ndarray | None = None, limit: float = np.inf) -> np.ndarray:
        """(n,) distances from ``sources`` to every vertex (+inf where unreached)."""
        idx, vals = self.sparse(sources, initial, None, limit)
        out = np.full(self._n, np.inf)
        out[idx] = vals
        return out


@njit(cache=True, nogil=True)
def _dijkstra(indptr, indices, weights, sources, source_d, dist, state, target, n_targets, limit, code, blocked):
    """Multi-source Dijkstra over a CSR graph with the same stop rules and workspace as ``_march``."""
    n = len(indptr) - 1
    heap, touched, n_touched = _seed(sources, source_d, dist, state)
    remaining = n_targets
    while len(heap) > 0:
        d, v = heapq.heappop(heap)
        if state[v] == 2 or d > dist[v]:
            continue  # a stale entry (the vertex was queued again with a smaller distance)
        if d > limit:
            break
        state[v] = 2
        if target[v]:
            remaining -= 1
            if n_targets > 0 and remaining == 0:
                break
        for j in range(indptr[v], indptr[v + 1]):
            u = indices[j]
            if state[u] == 2 or (state[u] == 0 and code[u] == blocked):
                continue
            cand = d + weights[j]
            if cand < dist[u]:
                touched, n_touched = _touch(touched, n_touched, state, u)
                dist[u] = cand
                heapq.heappush(heap, (cand, u))
    return _settled(touched, n_touched, state, dist), n


class EdgeMarcher(Marcher):
    """The "along edges" front: Dijkstra over the mesh's edge graph, with Marcher's stop rules."""

    def __init__(self, graph):  # graph: scipy.sparse CSR of edge lengths
        g = graph.tocsr()
        self._indptr = np.ascontiguousarray(g.indptr, dtype=np.int64)
        self._indices = np.ascontiguousarray(g.indices, dtype=np.int64)
        self._weights = np.ascontiguousarray(g.data, dtype=np.float64)
        self._n = g.shape[0]
        self._pool = [_Workspace(self._n)]
        self._pool_lock = threading.Lock()

    def _run(self, ws, src, d0, n_t, limit, blocked):
        return _dijkstra(
            self._indptr, self._indices, self._weights, src, d0,
            ws.dist, ws.state, ws.target, n_t, limit, ws.code, blocked,
        )
