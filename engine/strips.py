"""Strip updates: a settled vertex's fan laid flat, for a straight line across several faces.

A face update (:mod:`falloff.engine.march`) places a vertex u's source feature from the radii
of two corners of one face of u. Where the straight line from the feature to u crosses two or
more faces of a neighbour c's fan before it meets a second known vertex, that update is not
available or is placed from two corners close together (where the radii's errors weigh most),
and the front falls back on the bent path through c, a little long, and passes the error on.
:func:`strip_pull` lays c's fan flat from edge c-u, places the feature from the radii of c and
of a vertex z farther round, and keeps the straight line from u where it stays inside the fan's
faces (:func:`crosses_rays`): a real path on the surface. It is Kimmel and Sethian's unfolding
of obtuse corners (1998), carried round the fan. Measured in docs/DISTANCES.md.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .unfolding import locate, straight_line

_INF = np.inf


@njit(cache=True, inline="always")
def crosses_rays(ux, uy, sx, sy, rc, rs, rl, lo, hi):
    """Does the segment from u to S cross each ray ``lo..hi-1`` of a fan laid flat (``rc``, ``rs``
    (r,): cos and sin of each ray's angle, ``rl`` (r,): its length) within the ray's length?
    Then it runs inside the fan's faces, which those rays bound, up to the last one."""
    dx = sx - ux
    dy = sy - uy
    for i in range(lo, hi):
        den = rc[i] * dy - rs[i] * dx
        if den == 0.0:
            return False
        t = (ux * dy - uy * dx) / den
        s = (ux * rs[i] - uy * rc[i]) / den
        if t < -1e-12 * rl[i] or t > rl[i] * (1.0 + 1e-9) or s < -1e-12 or s > 1.0 + 1e-12:
            return False
    return True


# No reference counting (_nrt=False): it only reads the march's arrays, and counting the 19 it is
# passed, once per vertex settled, was ~10% of a 655k-vertex front (bench/README.md).
@njit(cache=True, nogil=True, _nrt=False)
def strip_pull(u, c, du, xyz, ptr, other, ln, cs, c2, wg, peer, flat, nxt, prv, sid, off, ra, ex, state, rc, rs, rl):
    """The shortest strip update to ``u`` round its settled neighbour ``c``, below ``du`` (else inf).

    c's fan is laid flat from edge c-u (ray 0, along +x) both ways round, each face adding the
    ray to its next corner at the summed corner angle, up to a half turn. Every settled vertex z
    of it, two faces away or more, that carries u's point feature places the feature from the
    radii ``ra[c]`` and ``ra[z]``; the straight line from u to it counts where it crosses the
    rays inside their lengths (:func:`crosses_rays`). A walk ends once even the straight line
    round c at the next ray's angle could not beat the best so far; ``c2`` (k, 2), the cosine
    of the first usable ray's angle (:func:`falloff.engine.fans.incidences`), rules a walk out
    before it starts. A flat fan with an exact radius is skipped: c's own angle placed the
    feature there exactly already. ``rc``, ``rs``, ``rl`` (r,): scratch rays (cos, sin of the
    angle, length); ``xyz`` (n, 3): the vertices' positions. A placement that comes nearer the
    feature's vertex than the straight line is dropped (radii drifted on a curved surface; it is
    no path). The other arrays are the march's (:func:`falloff.engine.march.march`).
    """
    su = sid[u]
    ou = off[u]
    # No path to the feature (a vertex) is shorter than the straight line: radii drifted on a
    # curved surface can place it too near, and such a placement is no path at all.
    chord = straight_line(xyz, u, su, len(ptr) - 1)
    best = du
    found = _INF
    for j in range(ptr[u], ptr[u + 1]):
        for k in range(2):
            if other[j, k] != c:
                continue
            jc = peer[j, k]
            if c == u or jc < 0 or wg[jc] < 0 or state[c] < 2 or sid[c] != su or off[c] != ou:
                continue
            if flat[wg[jc]] and ex[c]:
                continue
            lc = ln[j, k]
            r = ra[c]
            if r == 0.0 or (best - ou) ** 2 <= r * r + lc * lc - 2.0 * r * lc * c2[j, k]:
                continue  # even the straight line round c at its first usable ray is no shorter
            forward = other[jc, 0] == u
            rc[0] = 1.0
            rs[0] = 0.0
            rl[0] = lc
            i = jc
            m = 1
            while m < len(rc):
                # the next ray: rotate by the corner angle at c of face i
                ca = cs[i, 0]
                sa = cs[i, 1]
                rc[m] = rc[m - 1] * ca - rs[m - 1] * sa
                rs[m] = rs[m - 1] * ca + rc[m - 1] * sa
                if rs[m] <= 0.0:
                    break  # a half turn
                rl[m] = ln[i, 1] if forward else ln[i, 0]
                z = np.int64(other[i, 1] if forward else other[i, 0])
                if m >= 2:
                    if ou + np.sqrt(max(0.0, r * r + lc * lc - 2.0 * r * lc * rc[m])) >= best:
                        break  # farther round, the line only gets longer
                    if z != u and state[z] >= 2 and sid[z] == su and off[z] == ou:
                        ok, px, py = locate(r, ra[z], rl[m] * rc[m], rl[m] * rs[m], rl[m], lc, 0.0, False, 0.0, 0.0)
                        if ok and crosses_rays(lc, 0.0, px, py, rc, rs, rl, 1, m + 1):
                            r_u = np.sqrt((px - lc) ** 2 + py * py)
                            if r_u + ou < best and r_u >= chord * (1.0 - 1e-12):
                                best = r_u + ou
                                found = best
                m += 1
                i = nxt[i] if forward else prv[i]
                if i < 0 or i == jc:
                    break
    return found
