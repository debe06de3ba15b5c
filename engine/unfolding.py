"""Placing a source feature in a face laid flat: the geometry of one surface-front update.

A face (v, u, w) is laid in the plane with v at the origin and u on +x. A feature (a point, or a
polyline segment A-B) is placed there from its radii to v and w (:func:`locate`: the unfolding
across the shared edge) or from its angle in v's flat fan (:func:`polar`); :func:`nearest` gives
the feature's point nearest u, and :func:`enters_face` whether the straight line from it reaches
u through the face, the condition for the unfolded distance to be a path on the surface.
All are numba kernels inlined into the march (:mod:`falloff.engine.march`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_INF = np.inf
_PI = np.pi
_TWO_PI = 2.0 * np.pi


@njit(cache=True, inline="always")
def branch(delta, wrap):
    """An angle difference in a fan: the nearer way round a closed fan of total angle ``wrap``."""
    if wrap > 0.0:
        delta -= wrap * np.floor(delta / wrap + 0.5)
    return delta


@njit(cache=True, inline="always")
def wrap_pi(x):
    """An angle brought into [-pi, pi)."""
    return x - _TWO_PI * np.floor((x + _PI) / _TWO_PI)


@njit(cache=True, inline="always")
def nearest(is_seg, ax, ay, bx, by, l):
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
def enters_face(k, l, qx, qy, x, y):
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
def edge_length(ptr, other, ln, a, b):
    """The length of edge a-b, from a's incidences (inf if there is none)."""
    for j in range(ptr[a], ptr[a + 1]):
        if other[j, 0] == b:
            return ln[j, 0]
        if other[j, 1] == b:
            return ln[j, 1]
    return _INF


@njit(cache=True, inline="always")
def better(cand, cex, csid, best, bex, bsid):
    """Does a candidate beat the best so far? Shorter wins; on a tie (to rounding) a fixed
    preference, not the order of evaluation: an exact feature, then the higher feature id (a
    polyline segment before a point: it still knows the boundary where its end stops being nearest)."""
    if cand < best * (1.0 - 1e-12):
        return True
    if cand > best * (1.0 + 1e-12):
        return False
    return (cex and not bex) or (cex == bex and csid > bsid)


@njit(cache=True, inline="always")
def locate(ra, rb, wx, wy, lw, ux, uy, hint, hx, hy):
    """The point at distances ``ra`` from the origin (v) and ``rb`` from w: of the two, the one
    nearer (hx, hy) with ``hint`` (where v's fan angle puts it), else the one beyond vw from u.

    Returns (ok, x, y); not ok when the two circles do not meet (the radii do not fit the face)
    or v and w coincide (a zero-length edge places nothing).
    """
    if not lw > 0.0:
        return False, 0.0, 0.0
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
def polar(ra, pa, thu, wr):
    """A feature point in polar coordinates of v's fan, in the frame of edge v->u (u on +x).
    Returns (ok, x, y): not ok when the point lies a half turn or more round the fan from u."""
    if ra == 0.0:
        return True, 0.0, 0.0
    da = branch(pa - thu, wr)
    if abs(da) > _PI * (1.0 + 1e-12):  # exactly behind v (collinear) is still in the fan
        return False, 0.0, 0.0
    return True, ra * np.cos(da), ra * np.sin(da)




@njit(cache=True, inline="always")
def straight_line(xyz, u, f, n):
    """The straight-line distance from vertex ``u`` to feature ``f``: the vertex ``f`` (f < n) or
    the segment a-b (f = n + a * n + b), over ``xyz`` (n, 3). No path on the surface is shorter."""
    if f < n:
        return np.sqrt((xyz[u, 0] - xyz[f, 0]) ** 2 + (xyz[u, 1] - xyz[f, 1]) ** 2 + (xyz[u, 2] - xyz[f, 2]) ** 2)
    a = (f - n) // n
    b = (f - n) % n
    e0 = xyz[b, 0] - xyz[a, 0]
    e1 = xyz[b, 1] - xyz[a, 1]
    e2 = xyz[b, 2] - xyz[a, 2]
    p0 = xyz[u, 0] - xyz[a, 0]
    p1 = xyz[u, 1] - xyz[a, 1]
    p2 = xyz[u, 2] - xyz[a, 2]
    ee = e0 * e0 + e1 * e1 + e2 * e2
    t = (p0 * e0 + p1 * e1 + p2 * e2) / ee if ee > 0.0 else 0.0
    t = min(1.0, max(0.0, t))
    return np.sqrt((p0 - t * e0) ** 2 + (p1 - t * e1) ** 2 + (p2 - t * e2) ** 2)
