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
rays on each side of it continue as a child window on that side's edge (Chen and Han 1990). Rays
are dropped where they can only give longer paths than known ones: a window longer at every
point than a path through either end of its edge or the face's third vertex (Xin and Wang 2009,
"ICH"); rays past a shorter ray through the same corner (one angle, one split); and the ends of
a window where one of the ``SLOTS`` windows remembered on the same edge is shorter (Mitchell,
Mount and Papadimitriou's trimming, both ways). Saddle and boundary vertices start windows of
their own once their distance is final (pseudo-sources). Every window is a real path and only
rays longer than another real path are dropped, so a vertex ends with the exact polyhedral
geodesic distance (to rounding; ties within ``TOL`` relative may be dropped).
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit

_INF = np.inf
#: Relative margin by which a window must be longer than another path before it is dropped.
TOL = 1e-12
_NCOL = 9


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
def _child(F, Lh, g, ia, ib, pax, pay, pbx, pby, tx, ty, kind, sx, sy, ux, uy, sigma, ha, hb, W, WI, n_w, dist, he_e,
           slots, buf):
    """Build the window on the edge of face ``g`` between its corners ``ia`` and ``ib`` (2-D
    positions ``pa``, ``pb`` in the parent's frame; ``t`` the remaining corner's position),
    covering the rays whose hits on that edge lie at ``ha``, ``hb`` (distances from ``pa``).
    Returns the new count, or ``n_w`` when the child is empty or useless."""
    k = _edge_of(ia, ib)
    # the child's half-edge runs from corner k to corner k + 1
    if k == ia:
        px, py, qx, qy = pax, pay, pbx, pby
    else:
        px, py, qx, qy = pbx, pby, pax, pay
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
    W[n_w, 0] = lo
    W[n_w, 1] = hi
    W[n_w, 2] = csx
    W[n_w, 3] = csy
    W[n_w, 4] = cux
    W[n_w, 5] = cuy
    W[n_w, 6] = sigma
    W[n_w, 7] = kind
    W[n_w, 8] = 0.0
    WI[n_w, 0] = g
    WI[n_w, 1] = k
    e = he_e[3 * g + k]
    if not trim(F, Lh, W, WI, n_w, slots, e, buf):
        return n_w
    P = F[g, k]
    Q = F[g, (k + 1) % 3]
    R = F[g, (k + 2) % 3]
    rx = (tx - px) * ex + (ty - py) * ey
    ry = abs((tx - px) * nx + (ty - py) * ny)
    if _useless(kind, csx, csy, cux, cuy, sigma, W[n_w, 0], W[n_w, 1], L, dist[P], dist[Q], rx, ry, dist[R]):
        return n_w
    remember(F, Lh, W, WI, n_w, slots, e, buf)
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
        n_touched, pseudo, found, target, sd, spos, corners, n_c, he_e, slots, buf):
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
    W, WI = _grow(W, WI, n_w, 2)
    if left:
        ha = _hit(kind, sx, sy, ux, uy, b0, 0.0, 0.0, xd, -yd)
        hb = lad if lx == xs else _hit(kind, sx, sy, ux, uy, lx, 0.0, 0.0, xd, -yd)
        m = _child(F, Lh, g, ia, i_d, 0.0, 0.0, xd, -yd, L, 0.0, kind, sx, sy, ux, uy, sigma, ha, hb, W, WI, n_w, dist,
                   he_e, slots, buf)
        if m > n_w:
            heapq.heappush(heap, (_least(kind, W[n_w, 2], W[n_w, 3], W[n_w, 4], W[n_w, 5], sigma, W[n_w, 0],
                                         W[n_w, 1]), n_w))
            n_w = m
    if right:
        ha = 0.0 if rx == xs else _hit(kind, sx, sy, ux, uy, rx, xd, -yd, L, 0.0)
        hb = _hit(kind, sx, sy, ux, uy, b1, xd, -yd, L, 0.0)
        m = _child(F, Lh, g, i_d, ib, xd, -yd, L, 0.0, 0.0, 0.0, kind, sx, sy, ux, uy, sigma, ha, hb, W, WI, n_w, dist,
                   he_e, slots, buf)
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


# --- windows on the same edge: one window's paths beat another's (Mitchell, Mount and
# Papadimitriou's interval trimming, kept to a few windows per edge) ---------------------------

#: Windows remembered per edge to trim newcomers against.
SLOTS = 4


@njit(cache=True, nogil=True, inline="always")
def _canon(F, Lh, W, WI, w):
    """Window ``w``'s distance along its edge in the edge's own parameter ``t`` (from its
    lower-numbered end): kind, three parameters (point: centre, height, sigma; plane wave:
    ``a + b t`` as ``a, b, 0``) and its interval."""
    f, k = WI[w, 0], WI[w, 1]
    L = Lh[f, k]
    flip = F[f, k] > F[f, (k + 1) % 3]
    kind = np.int64(W[w, 7])
    b0, b1, sx, sy, ux, uy, sg = W[w, 0], W[w, 1], W[w, 2], W[w, 3], W[w, 4], W[w, 5], W[w, 6]
    if kind == 0:
        p0, p1, p2 = (L - sx if flip else sx), abs(sy), sg
    else:
        a = sg - sx * ux - sy * uy
        p0, p1, p2 = (a + ux * L, -ux, 0.0) if flip else (a, ux, 0.0)
    if flip:
        return kind, p0, p1, p2, L - b1, L - b0
    return kind, p0, p1, p2, b0, b1


@njit(cache=True, nogil=True, inline="always")
def _val(kind, p0, p1, p2, t):
    if kind == 0:
        return p2 + np.sqrt((t - p0) ** 2 + p1 * p1)
    return p0 + p1 * t


@njit(cache=True, nogil=True)
def _beaten(kn, n0, n1, n2, ke, e0, e1, e2, lo, hi, eps, out, n_out):
    """Append to ``out`` the parts of ``[lo, hi]`` where window E is shorter than window N by
    more than ``eps``. N - E has at most one extremum inside (where the line through the two
    sources, or along the plane wave's rays, meets the edge): on each side it is monotone."""
    if not hi > lo:
        return n_out
    t0 = np.nan
    if kn == 0 and ke == 0:
        if abs(n1 - e1) > 1e-300:
            t0 = n0 + (e0 - n0) * n1 / (n1 - e1)
    elif kn == 0 and abs(e1) < 1.0:
        t0 = n0 + e1 * n1 / np.sqrt(1.0 - e1 * e1)
    elif ke == 0 and abs(n1) < 1.0:
        t0 = e0 + n1 * e1 / np.sqrt(1.0 - n1 * n1)
    if lo < t0 < hi:
        n_out = _piece(kn, n0, n1, n2, ke, e0, e1, e2, lo, t0, eps, out, n_out, hi - lo)
        return _piece(kn, n0, n1, n2, ke, e0, e1, e2, t0, hi, eps, out, n_out, hi - lo)
    return _piece(kn, n0, n1, n2, ke, e0, e1, e2, lo, hi, eps, out, n_out, hi - lo)


@njit(cache=True, nogil=True, inline="always")
def _piece(kn, n0, n1, n2, ke, e0, e1, e2, a, b, eps, out, n_out, width):
    """``_beaten`` on a part where N - E is monotone."""
    ha = _val(kn, n0, n1, n2, a) - _val(ke, e0, e1, e2, a) - eps
    hb = _val(kn, n0, n1, n2, b) - _val(ke, e0, e1, e2, b) - eps
    if ha > 0.0 and hb > 0.0:
        out[n_out, 0], out[n_out, 1] = a, b
        n_out += 1
    elif ha > 0.0 or hb > 0.0:
        # the crossing, roughly (a part beaten but not cut only costs time), by regula falsi
        # (Illinois) on the bracket; keep only the part known to be beaten
        pos, neg = (a, b) if ha > 0.0 else (b, a)
        hp, hn = (ha, hb) if ha > 0.0 else (hb, ha)
        side = 0
        for _ in range(16):
            mid = pos + (neg - pos) * hp / (hp - hn)
            if not (min(pos, neg) < mid < max(pos, neg)):
                mid = 0.5 * (pos + neg)
            hm = _val(kn, n0, n1, n2, mid) - _val(ke, e0, e1, e2, mid) - eps
            if hm > 0.0:
                pos, hp = mid, hm
                if side == 1:
                    hn *= 0.5
                side = 1
            else:
                neg, hn = mid, hm
                if side == -1:
                    hp *= 0.5
                side = -1
            if abs(pos - neg) <= 1e-7 * width:
                break
        if ha > 0.0:
            out[n_out, 0], out[n_out, 1] = a, pos
        else:
            out[n_out, 0], out[n_out, 1] = pos, b
        n_out += 1
    return n_out


@njit(cache=True, nogil=True)
def _left_over(out, n_out, lo, hi):
    """The hull of what the beaten parts ``out[:n_out]`` leave of ``[lo, hi]`` (lo >= hi: none)."""
    # sort by start (a handful of parts)
    for i in range(1, n_out):
        j = i
        while j > 0 and out[j - 1, 0] > out[j, 0]:
            out[j - 1, 0], out[j, 0] = out[j, 0], out[j - 1, 0]
            out[j - 1, 1], out[j, 1] = out[j, 1], out[j - 1, 1]
            j -= 1
    a = lo
    for i in range(n_out):
        if out[i, 0] <= a and out[i, 1] > a:
            a = out[i, 1]
    b = hi
    for i in range(n_out - 1, -1, -1):
        if out[i, 1] >= b and out[i, 0] < b:
            b = out[i, 0]
    # an end reached from the other side through overlapping parts
    changed = True
    while changed:
        changed = False
        for i in range(n_out):
            if out[i, 1] >= b and out[i, 0] < b:
                b = out[i, 0]
                changed = True
            if out[i, 0] <= a and out[i, 1] > a:
                a = out[i, 1]
                changed = True
    return a, b


@njit(cache=True, nogil=True)
def trim(F, Lh, W, WI, w, slots, e, buf):
    """Cut window ``w`` down to the part of its interval no remembered window on its edge
    ``e`` beats (the hull of it). Returns False when nothing is left."""
    kn, n0, n1, n2, lo, hi = _canon(F, Lh, W, WI, w)
    eps = TOL * _val(kn, n0, n1, n2, lo)
    n_out = 0
    for s in range(SLOTS):
        o = slots[e, s]
        if o < 0 or o == w:
            continue
        ke, e0, e1, e2, c0, c1 = _canon(F, Lh, W, WI, o)
        n_out = _beaten(kn, n0, n1, n2, ke, e0, e1, e2, max(lo, c0), min(hi, c1), eps, buf, n_out)
    if n_out == 0:
        return True
    a, b = _left_over(buf, n_out, lo, hi)
    f, k = WI[w, 0], WI[w, 1]
    L = Lh[f, k]
    if not b - a > 1e-14 * L:
        return False
    if F[f, k] > F[f, (k + 1) % 3]:
        a, b = L - b, L - a
    W[w, 0] = max(W[w, 0], a)
    W[w, 1] = min(W[w, 1], b)
    return True


@njit(cache=True, nogil=True)
def remember(F, Lh, W, WI, w, slots, e, buf):
    """Put window ``w`` among edge ``e``'s remembered windows, first cutting the queued ones it
    beats (a queued window beaten everywhere is marked dead: column 8 set to 2)."""
    kn, n0, n1, n2, lo, hi = _canon(F, Lh, W, WI, w)
    free = -1
    victim = -1
    shortest = _INF
    for s in range(SLOTS):
        o = slots[e, s]
        if o < 0:
            if free < 0:
                free = s
            continue
        if W[o, 8] == 0.0:
            # the queued window o, against w
            ke, e0, e1, e2, c0, c1 = _canon(F, Lh, W, WI, o)
            eps = TOL * _val(ke, e0, e1, e2, c0)
            n_out = _beaten(ke, e0, e1, e2, kn, n0, n1, n2, max(lo, c0), min(hi, c1), eps, buf, 0)
            if n_out:
                a, b = _left_over(buf, n_out, c0, c1)
                f, k = WI[o, 0], WI[o, 1]
                L = Lh[f, k]
                if not b - a > 1e-14 * L:
                    W[o, 8] = 2.0
                    slots[e, s] = -1
                    if free < 0:
                        free = s
                    continue
                if F[f, k] > F[f, (k + 1) % 3]:
                    a, b = L - b, L - a
                W[o, 0] = max(W[o, 0], a)
                W[o, 1] = min(W[o, 1], b)
        width = W[o, 1] - W[o, 0]
        if width < shortest:
            shortest = width
            victim = s
    if free < 0:
        if not W[w, 1] - W[w, 0] > shortest:
            return
        free = victim
    slots[e, free] = w
