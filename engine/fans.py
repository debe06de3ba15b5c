"""The march's view of a triangulation: per-incidence edge lengths, corner angles and fans.

An incidence is a vertex in one of its faces. The front reads, instead of coordinates, each
incidence's two edge lengths, the cosine and sine of its corner angle, its face's other corners
(and their incidences of the same face), and the angle of its two edges in the vertex's fan: the
run of faces around the vertex, laid flat. Built once per mesh (:func:`incidences`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.sparse.csgraph import connected_components

_PI = np.pi
_TWO_PI = 2.0 * np.pi


@njit(cache=True)
def fans(ptr, other, alpha, dead):
    """Order each vertex's faces into fans and give every corner edge its angle coordinate.

    A fan is a run of faces around a vertex, each sharing an edge with the next one with
    consistent orientation (a manifold, oriented neighbourhood); a non-manifold edge, an
    orientation flip or a mesh boundary ends it. Returns ``th`` (m, 2): the angle of the
    incidence's edges ``v->o1`` and ``v->o2`` in its fan, ``wg`` (m,): the fan id (-1 for a
    degenerate face), ``wrap`` (fans,): a closed fan's total angle (0 for an open fan), ``flat``
    (fans,), and ``nxt``, ``prv`` (m,): the incidence of the next face round the fan, across
    edge ``v->o2`` (``nxt``) or ``v->o1`` (``prv``); -1 where the fan ends.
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
    prv = np.full(m, -1, dtype=np.int64)
    for j in range(m):
        if nxt[j] >= 0:
            prv[nxt[j]] = j
    return th, wg, wrap[:nw].copy(), flat[:nw].copy(), nxt, prv


def _second_rays(owner, other, peer, wg, nxt, prv, alpha):
    """For each incidence (u in face f) and each other corner c: the cosine of the angle at c from
    edge c-u round two faces of c's fan (through f first), the first ray a strip update can use;
    -1e300 where there is no such ray within a half turn (no strip round c that way)."""
    out = np.full(other.shape, -1e300)
    for k in range(2):
        jc = peer[:, k].astype(np.int64)
        ok = (jc >= 0) & (wg[np.maximum(jc, 0)] >= 0)
        jc = np.maximum(jc, 0)
        forward = other[jc, 0] == owner
        nx = np.where(forward, nxt[jc], prv[jc])
        ok &= (nx >= 0) & (nx != jc)
        phi = alpha[jc] + np.where(nx >= 0, alpha[np.maximum(nx, 0)], 0.0)
        ok &= phi < np.pi
        out[ok, k] = np.cos(phi[ok])
    return np.ascontiguousarray(out)


def planes_only(faces: np.ndarray, owner: np.ndarray, wg: np.ndarray, flat: np.ndarray, n: int) -> np.ndarray:
    """Flat fans only on the parts of the mesh where every fan is flat (a plane, cut convex).

    A flat fan lets the march place a feature by its angle there with no second corner and call
    the distance exact (:mod:`falloff.engine.march`): the straight line in the unfolding. Next to
    a vertex that is not flat (a saddle, a cone, a reflex corner of a hole) that line may pass on
    the wrong side of it, and the unfolded distance is then no path at all: on fandisk, flat fans
    round a row of saddles carried the source's angle 33% short, below the straight line. A fan
    cannot see that from its own corners (the line can pass a saddle several faces away), so the
    fans of any connected part with one fan that is not flat are all taken as curved.

    Parameters
    ----------
    faces : (m, 3) int64
    owner : (k,) int64
        The vertex of each incidence.
    wg : (k,) int64
        Each incidence's fan (-1: none).
    flat : (fans,) bool
        Whether each fan's own angles are those of a plane.
    n : int
        Number of vertices.

    Returns
    -------
    (fans,) bool
    """
    if flat.all() or len(faces) == 0:
        return flat
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    graph = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, part = connected_components(graph, directed=False)
    fan_part = np.zeros(len(flat), dtype=np.int64)
    has = wg >= 0
    fan_part[wg[has]] = part[owner[has]]
    curved = np.zeros(part.max() + 1, dtype=bool)
    curved[fan_part[~flat]] = True
    return flat & ~curved[fan_part]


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
        angle (0: open); ``flat`` (fans,) whether the fan is flat; ``nxt``, ``prv`` (k,) the
        next incidence round the fan across edge v->o2, v->o1 (-1: the fan ends); ``c2`` (k, 2)
        the cosine of the angle at o1 (o2) from its edge to v round two faces (strip updates); ``hmax`` (n,) the longest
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
    th, wg, wrap, flat, nxt, prv = fans(ptr, other, alpha, dead)
    flat = planes_only(f, owner, wg, flat, n)
    c2 = _second_rays(owner, other, peer, wg, nxt, prv, alpha)
    hmax = np.zeros(n)
    if len(owner):
        np.maximum.at(hmax, owner, np.maximum(a, b))
    return {
        "ptr": ptr, "other": other, "ln": np.ascontiguousarray(np.stack([a, b], axis=1)),
        "orig": np.ascontiguousarray(np.stack([O[fid, corner], O[fid, (corner + 2) % 3]], axis=1)),
        "th": th, "wg": wg, "peer": np.ascontiguousarray(peer.astype(np.int32)),
        "cs": np.ascontiguousarray(np.stack([np.cos(alpha), np.sin(alpha)], axis=1)), "wrap": wrap,
        "flat": flat, "nxt": nxt.astype(np.int32), "prv": prv.astype(np.int32), "c2": c2, "hmax": hmax,
        "hall": float(hmax.max()) if len(hmax) else 0.0,
    }
