"""Distance fronts over a triangle mesh: fast marching ("across surface") and Dijkstra ("along edges").

The surface front runs over an intrinsic Delaunay triangulation of the mesh (same surface, same
vertices, badly shaped faces flipped away: :mod:`falloff.engine.intrinsic`) and carries, with
every vertex's distance, where it came from: the nearest source feature (a point, or a segment
of the boundary polyline), the vertex's radii to the feature's one or two points and, at flat
fans, their angles in the vertex's fan. A settled vertex offers each neighbour, through each face:

- the edge update ``d_v + |uv|`` (a path may bend at a vertex);
- at a source vertex, the distance to a polyline segment that is an edge of the face (exact start);
- where both known corners carry the same feature, the feature placed in the face from their
  two radii (the point-source unfolding), used only where the line crosses the face;
- at a flat fan with an exact feature, the feature placed from that one corner by its angle:
  exact on a plane, no causality condition, so obtuse faces and meeting fronts do no harm.

Fronts from different features are never combined as if they were one, so no distance comes
from a source that does not exist: the old front's distances below the straight line near
painted boundaries are gone. docs/DISTANCES.md explains the choices and the measurements.

The march stops as soon as every target vertex is settled or the front passes ``limit``, and it
never enters the interior of its own source region: the cost of one query grows with the area
it covers, not with the mesh. A :class:`Marcher` precomputes per-incidence edge lengths and fan
angles once and keeps a pool of work arrays, reset after each query in O(touched); two queries
(the focal and the falloff front) run in parallel threads, since the march releases the GIL.
"""

from __future__ import annotations

import ctypes
import heapq
import threading

import numpy as np
from numba import njit

from .intrinsic import delaunay

_INF = np.inf
_PI = np.pi
_TWO_PI = 2.0 * np.pi


@njit(cache=True)
def _fans(ptr, other, alpha, dead):
    """Order each vertex's faces into fans and give every corner edge its angle coordinate.

    A fan is a run of faces around a vertex, each sharing an edge with the next one with
    consistent orientation (a manifold, oriented neighbourhood); a non-manifold edge, an
    orientation flip or a mesh boundary ends it. Returns ``th`` (m, 2): the angle of the
    incidence's edges ``v->o1`` and ``v->o2`` in its fan, ``wg`` (m,): the fan id (-1 for a
    degenerate face), and ``wrap`` (fans,): a closed fan's total angle (0 for an open fan).
    """
    m = other.shape[0]
    n = len(ptr) - 1
    th = np.zeros((m, 2))
    wg = np.full(m, -1, dtype=np.int32)
    nxt = np.full(m, -1, dtype=np.int64)
    has_prev = np.zeros(m, dtype=np.bool_)
    wrap = np.zeros(m)
    flat = np.zeros(m, dtype=np.bool_)
    nw = 0
    for v in range(n):
        lo, hi = ptr[v], ptr[v + 1]
        for j in range(lo, hi):
            if dead[j]:
                continue
            c = other[j, 1]
            n1 = 0
            n2 = 0
            kk = -1
            for k in range(lo, hi):
                if dead[k]:
                    continue
                if other[k, 0] == c:
                    n1 += 1
                    kk = k
                if other[k, 1] == c:
                    n2 += 1
            if n1 == 1 and n2 == 1 and kk != j:
                nxt[j] = kk
                has_prev[kk] = True
        for rnd in range(2):  # open fans from their first face, then the closed ones
            for j in range(lo, hi):
                if dead[j] or wg[j] >= 0 or (rnd == 0 and has_prev[j]):
                    continue
                t = 0.0
                k = j
                while k >= 0 and wg[k] < 0:
                    wg[k] = nw
                    th[k, 0] = t
                    th[k, 1] = t + alpha[k]
                    t += alpha[k]
                    k = nxt[k]
                wrap[nw] = t if rnd == 1 else 0.0
                # A fan is flat where its unfolding is the surface itself: a closed fan of
                # exactly 2 pi, or an open one of at most pi (a convex corner of a flat mesh).
                flat[nw] = abs(t - _TWO_PI) <= 1e-9 if rnd == 1 else t <= _PI + 1e-9
                nw += 1
    return th, wg, wrap[:nw].copy(), flat[:nw].copy()


@njit(cache=True, inline="always")
def _branch(delta, wrap):
    """An angle difference in a fan: the nearer way round a closed fan of total angle ``wrap``."""
    if wrap > 0.0:
        delta -= wrap * np.floor(delta / wrap + 0.5)
    return delta


@njit(cache=True, inline="always")
def _wrap_pi(x):
    return x - _TWO_PI * np.floor((x + _PI) / _TWO_PI)


@njit(cache=True, inline="always")
def _nearest(is_seg, ax, ay, bx, by, l):
    """Nearest point of a point (A) or segment (A, B) to u = (l, 0). Returns (x, y, which):
    which is 0 for A, 1 for B, 2 for a point inside the segment."""
    if not is_seg:
        return ax, ay, 0
    ex = bx - ax
    ey = by - ay
    e2 = ex * ex + ey * ey
    t = ((l - ax) * ex - ay * ey) / e2 if e2 > 0.0 else 0.0
    if t <= 0.0:
        return ax, ay, 0
    if t >= 1.0:
        return bx, by, 1
    return ax + t * ex, ay + t * ey, 2


@njit(cache=True, inline="always")
def _enters_face(k, l, qx, qy, x, y):
    """Does the line from u = (l, 0) towards (x, y) leave u through the face (v, u, w)?

    v is the origin, w - u = (qx, qy); the face lies on the +y side when ``k == 0``.
    """
    dx = x - l
    # both tests compare cross products (lengths squared): a scale-free slack for rounding
    tol = 1e-9 * (dx * dx + y * y + qx * qx + qy * qy + l * l)
    if k == 0:
        return qx * y - qy * dx >= -tol and y * l >= -tol
    return -l * y >= -tol and dx * qy - y * qx >= -tol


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
def _settled(touched, n_touched, state, dist, limit):
    """The settled vertices among ``touched`` (within ``limit``); the others are reset."""
    out = 0
    for i in range(n_touched):
        v = touched[i]
        if state[v] >= 2 and dist[v] <= limit:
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


@njit(cache=True, inline="always")
def _edge_length(ptr, other, ln, a, b):
    """The length of edge a-b, from a's incidences (inf if there is none)."""
    for j in range(ptr[a], ptr[a + 1]):
        if other[j, 0] == b:
            return ln[j, 0]
        if other[j, 1] == b:
            return ln[j, 1]
    return _INF


@njit(cache=True, inline="always")
def _better(cand, cex, csid, best, bex, bsid):
    """Does a candidate beat the best so far? Shorter wins; on a tie (to rounding) a fixed
    preference, not the order of evaluation: an exact feature, then the higher feature id (a
    polyline segment before a point: it still knows the boundary where its end stops being nearest)."""
    if cand < best * (1.0 - 1e-12):
        return True
    if cand > best * (1.0 + 1e-12):
        return False
    return (cex and not bex) or (cex == bex and csid > bsid)


@njit(cache=True, inline="always")
def _locate(ra, rb, wx, wy, lw, ux, uy, hint, hx, hy):
    """The point at distances ``ra`` from the origin (v) and ``rb`` from w: of the two, the one
    nearer (hx, hy) with ``hint`` (where v's fan angle puts it), else the one beyond vw from u.

    Returns (ok, x, y); not ok when the two circles do not meet (the radii do not fit the face).
    """
    ex = wx / lw
    ey = wy / lw
    s = (ra * ra - rb * rb + lw * lw) / (2.0 * lw)
    h2 = ra * ra - s * s
    if h2 < 0.0:
        if h2 < -1e-9 * ra * ra:
            return False, 0.0, 0.0
        h2 = 0.0
    h = np.sqrt(h2)
    # the normal of vw pointing away from u
    nx = -ey
    ny = ex
    if hint:
        if nx * (hx - s * ex) + ny * (hy - s * ey) < 0.0:
            nx = -nx
            ny = -ny
    elif nx * ux + ny * uy > 0.0:
        nx = -nx
        ny = -ny
    return True, s * ex + h * nx, s * ey + h * ny


@njit(cache=True, inline="always")
def _polar(ra, pa, thu, wr):
    """A feature point in polar coordinates of v's fan, in the frame of edge v->u (u on +x).
    Returns (ok, x, y): not ok when the point lies a half turn or more round the fan from u."""
    if ra == 0.0:
        return True, 0.0, 0.0
    da = _branch(pa - thu, wr)
    if abs(da) > _PI * (1.0 + 1e-12):  # exactly behind v (collinear) is still in the fan
        return False, 0.0, 0.0
    return True, ra * np.cos(da), ra * np.sin(da)


@njit(cache=True, nogil=True)
def _march(ptr, other, ln, orig, th, wg, peer, cs, wrap, hmax, hall, flat, sources, source_d,
           dist, off, sid, ra, pa, rb, pb, wv, ex, state, target, n_targets, limit, code, blocked):
    """Run one front. Returns the settled vertex indices; their distances are left in ``dist``.

    ``state``: 0 far, 1 trial, 2 settled, 3 settled but queued again. Per vertex the front keeps its nearest feature:
    ``sid`` (a vertex index for a point, ``n + a * n + b`` for the polyline segment a-b),
    ``off`` (the distance at the point: a start offset, or a pseudo-source's own distance),
    the radii ``ra``, ``rb`` to the feature's points A and B (B = A for a point), and their
    angles ``pa``, ``pb`` in fan ``wv`` of the vertex. ``target``: vertices the caller needs;
    the march ends once ``n_targets`` of them are settled (0: run to ``limit`` or to the end).
    """
    n = len(ptr) - 1
    heap, touched, n_touched = _seed(sources, source_d, dist, state)
    for i in range(n_touched):
        v = touched[i]
        off[v] = dist[v]
        sid[v] = v
        ex[v] = True
        ra[v] = 0.0
        rb[v] = 0.0
        pa[v] = 0.0
        pb[v] = 0.0
        wv[v] = -1
    stop = limit + hall if limit < _INF else _INF
    remaining = n_targets
    tmargin = 0.0
    reopened = False
    while len(heap) > 0:
        d, v = heapq.heappop(heap)
        s = state[v]
        if s == 2 or d > dist[v]:
            continue  # a stale entry (the vertex was queued again with a smaller distance)
        if d > stop:
            break
        state[v] = 2
        if s == 1 and target[v]:
            tmargin = max(tmargin, hmax[v])
            remaining -= 1
            if n_targets > 0 and remaining == 0:
                # Where a vertex was ever queued again (exact features on flat fans), a neighbour
                # up to one edge farther may still offer a target a shorter path: go on that far.
                stop = min(stop, d + tmargin) if reopened else d
        on_line = d == 0.0
        sv = sid[v]
        fv = wv[v]
        for j in range(ptr[v], ptr[v + 1]):
            wj = wg[j]
            for k in range(2):
                u = np.int64(other[j, k])
                w = np.int64(other[j, 1 - k])
                su = state[u]
                if u == v or (su == 0 and code[u] == blocked) or (su != 0 and dist[u] == 0.0):
                    continue
                ju = peer[j, k]
                l = ln[j, k]
                # The pseudo-source v: a shortest path may always bend at a vertex.
                best = d + l
                bsid = v
                boff = d
                bex = True
                bax = 0.0
                bay = 0.0
                bbx = 0.0
                bby = 0.0
                seg = False
                fl = wj >= 0 and flat[wj]
                if not (fl and ex[v]):
                    # The edge update keeps v's feature, a little farther (straight on past v).
                    bex = False
                    bsid = sv
                    boff = off[v]
                    bax = -ra[v]
                    bbx = -rb[v]
                    seg = sv >= n
                if ju >= 0 and w != v and w != u:
                    lw = ln[j, 1 - k]
                    wx = lw * cs[j, 0]
                    wy = lw * cs[j, 1] if k == 0 else -lw * cs[j, 1]
                    qx = wx - l
                    qy = wy
                    wset = state[w] >= 2
                    if lw > 0.0 and l > 0.0:
                        sw = sid[w]
                        if wset and on_line and dist[w] == 0.0 and orig[j, 1 - k]:
                            # Exact start: the polyline segment v-w is an edge of this face.
                            # It stays a segment even where its end is nearest, so that the
                            # vertices beyond, nearer its middle, still learn of it.
                            cx, cy, _ = _nearest(True, 0.0, 0.0, wx, wy, l)
                            cand = np.sqrt((cx - l) ** 2 + cy * cy)
                            if cand <= best * (1.0 + 1e-12):
                                best = cand
                                a_ = min(v, w)
                                b_ = max(v, w)
                                bsid = n + a_ * n + b_
                                bex = True
                                boff = 0.0
                                seg = True
                                if a_ == v:
                                    bax, bay, bbx, bby = 0.0, 0.0, wx, wy
                                else:
                                    bax, bay, bbx, bby = wx, wy, 0.0, 0.0
                        elif wset and sw == sv and off[w] == off[v]:
                            # Both corners carry the same feature: place it from their radii.
                            is_seg = sv >= n
                            seg_end = False
                            sv_end = sv
                            # v's fan angle tells on which side of vw the feature lies
                            hint = fv == wj and fv >= 0 and ex[v]
                            ha, hax, hay = _polar(ra[v], pa[v], th[j, k], wrap[wj]) if hint else (False, 0.0, 0.0)
                            ok, ax, ay = _locate(ra[v], ra[w], wx, wy, lw, l, 0.0, ha, hax, hay)
                            bx, by = ax, ay
                            if ok and is_seg:
                                hb, hbx, hby = _polar(rb[v], pb[v], th[j, k], wrap[wj]) if hint else (False, 0.0, 0.0)
                                ok, bx, by = _locate(rb[v], rb[w], wx, wy, lw, l, 0.0, hb, hbx, hby)
                            if ok and is_seg:
                                # Radii that drifted apart (curvature) can stretch the unfolded
                                # segment; a longer one would come too near: keep its nearer end.
                                ea = (sv - n) // n
                                eb = (sv - n) % n
                                true_len = _edge_length(ptr, other, ln, ea, eb)
                                if (ax - bx) ** 2 + (ay - by) ** 2 > true_len * true_len * (1.0 + 1e-9):
                                    if (ax - l) ** 2 + ay * ay > (bx - l) ** 2 + by * by:
                                        ax, ay = bx, by
                                        sv_end = eb
                                    else:
                                        bx, by = ax, ay
                                        sv_end = ea
                                    is_seg = False
                                    seg_end = True
                            crossed = False
                            if ok:
                                cx, cy, which = _nearest(is_seg, ax, ay, bx, by, l)
                                crossed = _enters_face(k, l, qx, qy, cx, cy)
                            if crossed:
                                cand = np.sqrt((cx - l) ** 2 + cy * cy) + off[v]
                                jw = peer[j, 1 - k]
                                # exact where both radii are, and both corners' fans flat
                                cex = fl and ex[v] and ex[w] and jw >= 0 and wg[jw] >= 0 and flat[wg[jw]]
                                if _better(cand, cex, sv, best, bex, bsid):
                                    best = cand
                                    boff = off[v]
                                    bex = cex
                                    bsid = sv_end if seg_end else sv
                                    seg = is_seg
                                    bax, bay, bbx, bby = ax, ay, bx, by
                                    if is_seg and which != 2 and not bex:
                                        # Off a flat patch a segment's two radii drift apart: its
                                        # nearest end, a point, is the sturdier feature.
                                        seg = False
                                        bsid = (sv - n) // n if which == 0 else (sv - n) % n
                                        bax, bay = cx, cy
                        if fl and ex[v] and fv == wj and d > 0.0:
                            # v's own feature, placed by its angle in v's flat fan: exact on a
                            # plane, and it needs no second corner, so fronts of different
                            # features meet without a gap and obtuse faces do no harm.
                            is_seg = sv >= n
                            ok, ax, ay = _polar(ra[v], pa[v], th[j, k], wrap[wj])
                            bx, by = ax, ay
                            if ok and is_seg:
                                ok, bx, by = _polar(rb[v], pb[v], th[j, k], wrap[wj])
                            if ok:
                                cx, cy, which = _nearest(is_seg, ax, ay, bx, by, l)
                                if _enters_face(k, l, qx, qy, cx, cy):
                                    cand = np.sqrt((cx - l) ** 2 + cy * cy) + off[v]
                                    if _better(cand, True, sv, best, bex, bsid):
                                        best = cand
                                        boff = off[v]
                                        bex = True
                                        bsid = sv
                                        seg = is_seg
                                        bax, bay, bbx, bby = ax, ay, bx, by
                if su >= 2:
                    # A settled vertex offered a shorter path is queued again, but only for an exact
                    # feature (placed through flat fans): on a curved surface two vertices could
                    # otherwise keep shortening each other's approximate unfolding.
                    if not bex or not best < dist[u] * (1.0 - 1e-12):
                        continue
                    state[u] = 3
                    reopened = True
                elif best < dist[u] * (1.0 - 1e-12):
                    touched, n_touched = _touch(touched, n_touched, state, u)
                elif not (best <= dist[u] * (1.0 + 1e-12) and (bex > ex[u] or (bex == ex[u] and bsid > sid[u]))):
                    # On a tie (to rounding) a fixed preference, not the order of arrival, picks the
                    # feature (as in _better). So a mesh scaled by 1e6 gives the same.
                    continue
                dist[u] = best
                off[u] = boff
                ex[u] = bex
                sid[u] = bsid
                ra[u] = np.sqrt((bax - l) ** 2 + bay * bay)
                if seg:
                    rb[u] = np.sqrt((bbx - l) ** 2 + bby * bby)
                else:
                    rb[u] = ra[u]
                    bbx = bax
                    bby = bay
                # The fan angles are read only at flat fans (one-corner placement) and for exact
                # features (the side hint): spare the arctangents elsewhere.
                if ju >= 0 and wg[ju] >= 0 and (bex or flat[wg[ju]]):
                    thuv = th[ju, 1 - k]
                    wv[u] = wg[ju]
                    angA = np.arctan2(bay, bax - l)
                    pa[u] = thuv + _wrap_pi(angA - _PI)
                    pb[u] = pa[u] + _wrap_pi(np.arctan2(bby, bbx - l) - angA) if seg else pa[u]
                else:
                    wv[u] = -1
                heapq.heappush(heap, (best, u))
    # Trial vertices never settled are beyond the stop: they are not part of the answer.
    return _settled(touched, n_touched, state, dist, limit), n


class _Workspace:
    """Per-query work arrays, reset after each query in O(touched)."""

    __slots__ = ("dist", "off", "sid", "ra", "pa", "rb", "pb", "wv", "ex", "state", "target", "code")

    def __init__(self, n: int) -> None:
        self.dist = np.full(n, np.inf)
        # The nearest feature per vertex; written whenever a vertex is reached, so never reset.
        self.off = np.zeros(n)
        self.ra = np.zeros(n)
        self.pa = np.zeros(n)
        self.rb = np.zeros(n)
        self.pb = np.zeros(n)
        self.wv = np.zeros(n, dtype=np.int32)
        self.sid = np.zeros(n, dtype=np.int64)
        self.ex = np.zeros(n, dtype=np.bool_)
        self.state = np.zeros(n, dtype=np.int8)
        self.target = np.zeros(n, dtype=np.bool_)
        self.code = np.zeros(n, dtype=np.int8)


#: Region codes for ``blocked``: a front never enters the interior of its own source region.
UNAFFECTED, FALLOFF, FOCAL = 0, 1, 2


def incidences(faces: np.ndarray, lengths: np.ndarray, original: np.ndarray, n: int) -> dict:
    """Per-incidence geometry (vertex v in face f) that the march reads instead of coordinates.

    Parameters
    ----------
    faces : (m, 3) int64
    lengths : (m, 3) float64
        ``lengths[f, i]``: length of edge ``faces[f, i] -> faces[f, (i + 1) % 3]`` (intrinsic).
    original : (m, 3) bool
        Whether that edge is an edge of the mesh (only those join a boundary polyline).
    n : int
        Number of vertices.

    Returns
    -------
    dict
        ``ptr`` (n + 1,) CSR offsets of each vertex's incidences; ``other`` (k, 2) the other two
        corners (o1, o2 in the face's order after v); ``ln`` (k, 2) the lengths |v o1|, |v o2|;
        ``orig`` (k, 2) whether those edges are mesh edges; ``th`` (k, 2) their angles in v's
        fan; ``wg`` (k,) the fan id; ``peer`` (k, 2) the incidences (o1, f) and (o2, f);
        ``cs`` (k, 2) cos and sin of the corner angle at v; ``wrap`` (fans,) a closed fan's total
        angle (0: open); ``flat`` (fans,) whether the fan is flat; ``hmax`` (n,) the longest
        edge at each vertex; ``hall`` the longest edge.
    """
    f = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
    L = np.asarray(lengths, dtype=np.float64).reshape(-1, 3)
    O = np.asarray(original, dtype=bool).reshape(-1, 3)
    vid = f.ravel()
    order = np.argsort(vid, kind="stable")
    fid = order // 3
    corner = order % 3
    owner = vid[order]
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(vid, minlength=n), out=ptr[1:])
    rows = np.arange(len(order))
    o1 = f[fid, (corner + 1) % 3]
    o2 = f[fid, (corner + 2) % 3]
    a = L[fid, corner]
    b = L[fid, (corner + 2) % 3]
    c = L[fid, (corner + 1) % 3]
    # A face with a repeated corner carries only its edges: no fan, no unfolding through it.
    dead = (o1 == owner) | (o2 == owner) | (o1 == o2)
    # The corner angle from the three lengths, in a form that keeps its digits at small angles
    # (a fan's angle sum decides whether it is flat, which must not depend on the mesh's scale).
    with np.errstate(invalid="ignore", divide="ignore"):
        x = (c - a + b) * (c + a - b)
        y = (c + a + b) * (-c + a + b)
        half = np.arctan(np.sqrt(x / np.where(y > 0, y, 1.0)))
        alpha = np.where(x <= 0, 0.0, np.where(y <= 0, np.pi, 2.0 * half))
    alpha = np.where((a > 0) & (b > 0), alpha, 0.0)
    # (face, corner) -> incidence, for the peer incidences (each corner's view of the same face)
    inc = np.full((len(f), 3), -1, dtype=np.int64)
    inc[fid[~dead], corner[~dead]] = rows[~dead]
    peer = np.stack([inc[fid, (corner + 1) % 3], inc[fid, (corner + 2) % 3]], axis=1)
    peer[dead] = -1
    # int32 vertex and incidence indices: half the memory of the largest per-incidence arrays
    other = np.ascontiguousarray(np.stack([o1, o2], axis=1).astype(np.int32))
    th, wg, wrap, flat = _fans(ptr, other, alpha, dead)
    hmax = np.zeros(n)
    if len(owner):
        np.maximum.at(hmax, owner, np.maximum(a, b))
    return {
        "ptr": ptr, "other": other, "ln": np.ascontiguousarray(np.stack([a, b], axis=1)),
        "orig": np.ascontiguousarray(np.stack([O[fid, corner], O[fid, (corner + 2) % 3]], axis=1)),
        "th": th, "wg": wg, "peer": np.ascontiguousarray(peer.astype(np.int32)),
        "cs": np.ascontiguousarray(np.stack([np.cos(alpha), np.sin(alpha)], axis=1)), "wrap": wrap,
        "flat": flat, "hmax": hmax, "hall": float(hmax.max()) if len(hmax) else 0.0,
    }


def _release_freed_memory() -> None:
    """Hand the building's temporaries back to the system (glibc keeps freed mid-sized arrays).

    The precompute makes a few dozen temporaries of one entry per face corner; glibc's malloc
    raises its mmap threshold after the first frees, so later ones stay in the heap and the
    process keeps ~0.8 KB per vertex it no longer uses (measured on ogre). Elsewhere a no-op.
    """
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


class Marcher:
    """A reusable surface-distance solver for one mesh (build once, query fast).

    Queries may run from several threads at once (the march releases the GIL); each takes a
    work-array set from a pool, so two fronts (focal and falloff) run in parallel.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
    vertex_faces : tuple, optional
        Unused (the incidences are rebuilt over the faces marched); kept for callers that pass it.
    intrinsic : bool
        March over the intrinsic Delaunay triangulation of the same surface (default; see
        :mod:`falloff.engine.intrinsic`), or over the mesh's own faces.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray,
                 vertex_faces: tuple[np.ndarray, np.ndarray] | None = None, intrinsic: bool = True):
        V = np.ascontiguousarray(vertices, dtype=np.float64)
        F = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
        if intrinsic:
            F, L, original, self.flips = delaunay(V, F)
        else:
            L = np.linalg.norm(V[F[:, [1, 2, 0]]] - V[F], axis=2)
            original, self.flips = np.ones(F.shape, dtype=bool), 0
        self._g = incidences(F, L, original, len(V))
        del F, L, original
        _release_freed_memory()
        self._ptr = self._g["ptr"]
        self._n = len(V)
        self._pool: list[_Workspace] = [_Workspace(self._n)]
        self._pool_lock = threading.Lock()

    def _run(self, ws: _Workspace, src, d0, n_t, limit, blocked):
        g = self._g
        return _march(
            self._ptr, g["other"], g["ln"], g["orig"], g["th"], g["wg"], g["peer"], g["cs"], g["wrap"], g["hmax"],
            g["hall"], g["flat"], src, d0, ws.dist, ws.off, ws.sid, ws.ra, ws.pa, ws.rb, ws.pb, ws.wv, ws.ex, ws.state,
            ws.target, n_t, limit, ws.code, blocked,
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
    return _settled(touched, n_touched, state, dist, limit), n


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
