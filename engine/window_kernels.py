"""Kernels of the exact surface front: windows (intervals of straight rays) laid across faces.

A *window* lies on one edge of a face ``f`` and holds the rays that reach that edge straight
through the faces unfolded behind it, from one source: a point (a source vertex or a
pseudo-source, a vertex a geodesic bends round) or a boundary polyline segment (its rays leave
perpendicular to it, a plane wave). It is stored in the frame of its half-edge ``(f, k)``: the
edge's start vertex at the origin, its end at ``(L, 0)``, the source's side (face ``f``'s) at
``y > 0``. Its columns (``W``): ``b0, b1`` (the interval on the edge), ``sx, sy`` (the point
source, or a point of the plane wave's front), ``ux, uy`` (the plane wave's direction), ``sigma``
(the distance at the source), ``kind`` (0 point, 1 plane wave).

Popped from a heap by the least distance it holds, a window is laid across its edge into each
other face there; the ray through that face's far vertex ``D`` gives ``D`` a distance, and the
rays on each side of it continue as a child window on that side's edge (Chen and Han 1990). A
child is dropped when it can only give longer paths than known ones (Xin and Wang 2009, "ICH"):
longer at every point of its interval than a path through either end of its edge or through the
face's third vertex, or lying on the far side of a shorter ray through the same corner (one
angle, one split). Saddle, boundary and flat vertices start windows of their own once their
distance is final (pseudo-sources). Every window is a real path, and only windows that are
longer than another real path are dropped, so the distance a vertex ends with is the exact
polyhedral geodesic distance (to rounding; ties within ``TOL`` relative may be dropped).
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit

_INF = np.inf
#: Relative margin by which a window must be longer than another path before it is dropped.
TOL = 1e-12
_NCOL = 8


@njit(cache=True, nogil=True, inline="always")
def _edge_of(i, j):
    """Local edge index of face ``g`` joining its corners ``i`` and ``j``."""
    if (i + 1) % 3 == j:
        return i
    return j


@njit(cache=True, nogil=True, inline="always")
def _corner(F, g, v):
    for i in range(3):
        if F[g, i] == v:
            return i
    return -1


@njit(cache=True, nogil=True, inline="always")
def _value(kind, sx, sy, ux, uy, sigma, x):
    """Distance a window gives the point ``(x, 0)`` of its edge."""
    if kind == 0:
        return sigma + np.sqrt((x - sx) ** 2 + sy * sy)
    return sigma + (x - sx) * ux - sy * uy


@njit(cache=True, nogil=True, inline="always")
def _least(kind, sx, sy, ux, uy, sigma, b0, b1):
    """The least distance a window holds over its interval ``[b0, b1]``."""
    if kind == 0:
        x = min(max(sx, b0), b1)
        return sigma + np.sqrt((x - sx) ** 2 + sy * sy)
    return min(_value(kind, sx, sy, ux, uy, sigma, b0), _value(kind, sx, sy, ux, uy, sigma, b1))


@njit(cache=True, nogil=True)
def _useless(kind, sx, sy, ux, uy, sigma, b0, b1, L, dP, dQ, rx, ry, dR):
    """True when every point of the window is reached shorter through a vertex: the edge's start
    ``P`` (at 0), its end ``Q`` (at ``L``), or the face's third vertex ``R`` at ``(rx, ry)``."""
    # window minus the path along the edge from P: non-increasing in x, least at b1
    if _value(kind, sx, sy, ux, uy, sigma, b1) > (dP + b1) * (1.0 + TOL):
        return True
    # from Q: non-decreasing in x, least at b0
    if _value(kind, sx, sy, ux, uy, sigma, b0) > (dQ + (L - b0)) * (1.0 + TOL):
        return True
    if dR < _INF:
        # window minus (dR + |R x|): its least over [b0, b1] is at an end or where the line
        # from R through the source (point) or along the rays (plane wave) meets the edge
        m = min(_value(kind, sx, sy, ux, uy, sigma, b0) - np.sqrt((b0 - rx) ** 2 + ry * ry),
                _value(kind, sx, sy, ux, uy, sigma, b1) - np.sqrt((b1 - rx) ** 2 + ry * ry))
        if kind == 0:
            if abs(sy - ry) > 1e-300:
                x0 = rx + (sx - rx) * ry / (ry - sy)
                if b0 < x0 < b1:
                    m = min(m, _value(kind, sx, sy, ux, uy, sigma, x0) - np.sqrt((x0 - rx) ** 2 + ry * ry))
        elif uy < 0.0:
            x0 = rx - ry * ux / uy
            if b0 < x0 < b1:
                m = min(m, _value(kind, sx, sy, ux, uy, sigma, x0) - np.sqrt((x0 - rx) ** 2 + ry * ry))
        if m > dR + TOL * (dR + abs(m) + sigma):
            return True
    return False


@njit(cache=True, nogil=True, inline="always")
def _hit(kind, sx, sy, ux, uy, b, px, py, qx, qy):
    """Where the ray through ``(b, 0)`` meets the line P-Q: its distance from P along P-Q."""
    if kind == 0:
        rx, ry = b - sx, -sy
        ox, oy = sx, sy
    else:
        rx, ry = ux, uy
        ox, oy = b, 0.0
    ex, ey = qx - px, qy - py
    den = ex * ry - ey * rx
    le = np.sqrt(ex * ex + ey * ey)
    if den == 0.0 or le == 0.0:
        return np.nan
    s = ((ox - px) * ry - (oy - py) * rx) / den
    return s * le


@njit(cache=True, nogil=True)
def _child(F, Lh, g, ia, ib, pa, pb, third, kind, sx, sy, ux, uy, sigma, ha, hb, W, WI, n_w, dist):
    """Build the window on the edge of face ``g`` between its corners ``ia`` and ``ib`` (2-D
    positions ``pa``, ``pb`` in the parent's frame; ``third`` the remaining corner's position),
    covering the rays whose hits on that edge lie at ``ha``, ``hb`` (distances from ``pa``).
    Returns the new count, or ``n_w`` when the child is empty or useless."""
    k = _edge_of(ia, ib)
    # the child's half-edge runs from corner k to corner k + 1
    if k == ia:
        px, py, qx, qy = pa[0], pa[1], pb[0], pb[1]
    else:
        px, py, qx, qy = pb[0], pb[1], pa[0], pa[1]
    L = Lh[g, k]
    ex, ey = qx - px, qy - py
    le = np.sqrt(ex * ex + ey * ey)
    if le <= 0.0 or L <= 0.0 or not (ha == ha) or not (hb == hb):
        return n_w
    c0, c1 = ha, hb
    if k != ia:
        c0, c1 = le - ha, le - hb
    ex /= le
    ey /= le
    nx, ny = -ey, ex
    # the source's side is y > 0 in the child's frame
    if kind == 0:
        side = (sx - px) * nx + (sy - py) * ny
    else:
        side = -(ux * nx + uy * ny)
    if side < 0.0:
        nx, ny = -nx, -ny
    lo = min(c0, c1) * (L / le)
    hi = max(c0, c1) * (L / le)
    lo = min(max(lo, 0.0), L)
    hi = min(max(hi, 0.0), L)
    if not hi - lo > 1e-14 * L:
        return n_w
    csx = (sx - px) * ex + (sy - py) * ey
    csy = (sx - px) * nx + (sy - py) * ny
    cux = ux * ex + uy * ey
    cuy = ux * nx + uy * ny
    if kind == 0 and csy < 0.0:
        csy = 0.0
    P = F[g, k]
    Q = F[g, (k + 1) % 3]
    R = F[g, (k + 2) % 3]
    rx = (third[0] - px) * ex + (third[1] - py) * ey
    ry = abs((third[0] - px) * nx + (third[1] - py) * ny)
    if _useless(kind, csx, csy, cux, cuy, sigma, lo, hi, L, dist[P], dist[Q], rx, ry, dist[R]):
        return n_w
    W[n_w, 0] = lo
    W[n_w, 1] = hi
    W[n_w, 2] = csx
    W[n_w, 3] = csy
    W[n_w, 4] = cux
    W[n_w, 5] = cuy
    W[n_w, 6] = sigma
    W[n_w, 7] = kind
    WI[n_w, 0] = g
    WI[n_w, 1] = k
    return n_w + 1


@njit(cache=True, nogil=True, inline="always")
def _grow(W, WI, n_w, extra):
    if n_w + extra > len(W):
        cap = max(2 * len(W), n_w + extra)
        W2 = np.empty((cap, _NCOL))
        W2[:n_w] = W[:n_w]
        WI2 = np.empty((cap, 2), dtype=np.int64)
        WI2[:n_w] = WI[:n_w]
        return W2, WI2
    return W, WI


@njit(cache=True, nogil=True, inline="always")
def _relax(v, d, dist, state, touched, n_touched, pseudo, heap, found, target):
    """Offer vertex ``v`` the distance ``d``; queue it as a pseudo-source where one starts."""
    if d < dist[v]:
        if state[v] & 1 == 0:
            state[v] |= 1
            if n_touched == len(touched):
                touched = np.concatenate((touched, np.empty(len(touched), dtype=np.int64)))
            touched[n_touched] = v
            n_touched += 1
            if target[v]:
                found += 1
        dist[v] = d
        if pseudo[v] or state[v] & 4:
            heapq.heappush(heap, (d, -v - 1))
    return touched, n_touched, found


@njit(cache=True, nogil=True)
def lay(F, Lh, A, B, L, g, kind, sx, sy, ux, uy, sigma, b0, b1, W, WI, n_w, heap, dist, state, touched,
        n_touched, pseudo, found, target, sd, spos, corners, n_c):
    """Lay a window (in the frame of edge A-B, source side ``y > 0``) across into face ``g``.

    The ray through ``g``'s far corner ``D`` gives ``D`` a distance; the rays on each side become
    child windows (pushed on ``heap``). Returns the updated counters and (grown) arrays.
    """
    ia = _corner(F, g, A)
    ib = _corner(F, g, B)
    i_d = 3 - ia - ib
    D = F[g, i_d]
    lad = Lh[g, _edge_of(ia, i_d)]
    lbd = Lh[g, _edge_of(ib, i_d)]
    xd = (L * L + lad * lad - lbd * lbd) / (2.0 * L)
    yd = np.sqrt(max(lad * lad - xd * xd, 0.0))
    if kind == 0:
        if not sy > 0.0:
            return W, WI, n_w, touched, n_touched, found, corners, n_c
        xs = sx + (xd - sx) * sy / (sy + yd)
        dd = sigma + np.sqrt((xd - sx) ** 2 + (yd + sy) ** 2)
    else:
        if not uy < 0.0:
            return W, WI, n_w, touched, n_touched, found, corners, n_c
        xs = xd + yd * ux / uy
        dd = sigma + (xd - sx) * ux + (-yd - sy) * uy
    left = xs > b0
    right = xs < b1
    # the left child holds the rays through [b0, lx] and ends at D when lx == xs; the right
    # one holds [rx, b1]
    lx = min(xs, b1)
    rx = max(xs, b0)
    # D's distance comes from the ray through it when that ray lies in the window, to 1e-9 of
    # the edge: a ray through a vertex is an end of the windows on either side of it, and
    # rounding must not lose it between them (on a grid, vertices line up exactly)
    if b0 - 1e-9 * L <= xs <= b1 + 1e-9 * L:
        # one angle, one split: where a shorter ray through D in this face crosses the edge
        # at x1, the rays of this window between x1 and xs cross it inside the face, and it
        # reaches each of their points first: those rays are cut off
        c = 3 * g + i_d
        x_here = xs if A < B else L - xs
        if dd > sd[c] * (1.0 + TOL):
            x1 = spos[c] if A < B else L - spos[c]
            if x1 < xs:
                lx = x1
                left = x1 > b0
            elif x1 > xs:
                rx = x1
                right = x1 < b1
        elif dd < sd[c]:
            if sd[c] == _INF:
                if n_c == len(corners):
                    corners = np.concatenate((corners, np.empty(len(corners), dtype=np.int64)))
                corners[n_c] = c
                n_c += 1
            sd[c] = dd
            spos[c] = x_here
        touched, n_touched, found = _relax(D, dd, dist, state, touched, n_touched, pseudo, heap, found, target)
    pa = np.array((0.0, 0.0))
    pb = np.array((L, 0.0))
    pd = np.array((xd, -yd))
    W, WI = _grow(W, WI, n_w, 2)
    if left:
        ha = _hit(kind, sx, sy, ux, uy, b0, 0.0, 0.0, xd, -yd)
        hb = lad if lx == xs else _hit(kind, sx, sy, ux, uy, lx, 0.0, 0.0, xd, -yd)
        m = _child(F, Lh, g, ia, i_d, pa, pd, pb, kind, sx, sy, ux, uy, sigma, ha, hb, W, WI, n_w, dist)
        if m > n_w:
            heapq.heappush(heap, (_least(kind, W[n_w, 2], W[n_w, 3], W[n_w, 4], W[n_w, 5], sigma, W[n_w, 0],
                                         W[n_w, 1]), n_w))
            n_w = m
    if right:
        ha = 0.0 if rx == xs else _hit(kind, sx, sy, ux, uy, rx, xd, -yd, L, 0.0)
        hb = _hit(kind, sx, sy, ux, uy, b1, xd, -yd, L, 0.0)
        m = _child(F, Lh, g, i_d, ib, pd, pb, pa, kind, sx, sy, ux, uy, sigma, ha, hb, W, WI, n_w, dist)
        if m > n_w:
            heapq.heappush(heap, (_least(kind, W[n_w, 2], W[n_w, 3], W[n_w, 4], W[n_w, 5], sigma, W[n_w, 0],
                                         W[n_w, 1]), n_w))
            n_w = m
    return W, WI, n_w, touched, n_touched, found, corners, n_c


@njit(cache=True, nogil=True, inline="always")
def apex(Lh, f, k):
    """Position of face ``f``'s corner opposite its edge ``k`` in that edge's frame (``y >= 0``)."""
    L = Lh[f, k]
    la = Lh[f, (k + 2) % 3]  # from the apex to the edge's start
    lb = Lh[f, (k + 1) % 3]  # from the edge's end to the apex
    x = (L * L + la * la - lb * lb) / (2.0 * L)
    return x, np.sqrt(max(la * la - x * x, 0.0))
