"""Intrinsic Delaunay triangulation of a mesh's surface, by edge flips over edge lengths.

Fast marching is accurate where the triangles are Delaunay (no angle sum opposite an edge above
pi); on badly shaped meshes (long obtuse slivers) it is not. Flipping edges on the *intrinsic*
geometry (Sharp, Soliman and Crane, "Navigating Intrinsic Triangulations", 2019; Bobenko and
Springborn 2007) gives a Delaunay triangulation of the same surface and the same vertices: a
flipped edge is the straight line across the two faces unfolded flat, its length computed from
theirs. The surface, every geodesic and every vertex distance stay what they were; only the
faces the front crosses change. The result is lists, not geometry: faces (m, 3) over the same
vertices and per-face edge lengths (m, 3), plus which edges are the mesh's own (a boundary
polyline is made of those).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.sparse.csgraph import connected_components

#: Flip an edge only where the two angles facing it exceed pi by this much (radians): the badly
#: shaped faces that break fast marching (a sliver's angle near 170 degrees) go, mildly
#: non-Delaunay edges stay. Flipping every such edge gave the front long flat faces to unfold
#: across and a slight bias low far away: below the straight line by 0.03-0.08% at a few far
#: vertices of cow and ogre. With 0.8 rad: 0.9% mean error on an 87%-obtuse sphere (every edge
#: flipped: 0.75%; no flips: 4.5%). docs/DISTANCES.md has the measurements.
FLIP_SLACK = 0.8
#: Where all four corners of an edge's two faces are flat (angle sum 2 pi, or at most pi on the
#: mesh boundary), the edge is flipped once the facing angles exceed pi by this much: on a plane
#: every unfolding is the plane itself, so the full Delaunay triangulation costs no accuracy
#: there, and it removes the slivers whose far corners are nearer other sources than the line
#: through them (docs/DISTANCES.md, step 1). Not 0: a grid's cocircular quads stay as they are.
FLAT_SLACK = 1e-9


def _twins(faces: np.ndarray, n: int) -> np.ndarray:
    """(m, 3) the half-edge opposite each face edge ``f, i`` (``F[f,i] -> F[f,i+1]``) as
    ``3 g + j``, or -1 on a mesh boundary, a non-manifold edge or an orientation flip."""
    m = len(faces)
    a = faces.ravel()
    b = faces[:, [1, 2, 0]].ravel()
    key = a * n + b
    rev = b * n + a
    order = np.argsort(key, kind="stable")
    sk = key[order]
    # a directed edge that appears more than once is non-manifold (or a flipped neighbour)
    dup = np.zeros(len(sk), dtype=bool)
    if len(sk) > 1:
        same = sk[1:] == sk[:-1]
        dup[1:] |= same
        dup[:-1] |= same
    pos = np.searchsorted(sk, rev)
    pos = np.minimum(pos, len(sk) - 1)
    found = (sk[pos] == rev) & ~dup[pos]
    twin = np.where(found, order[pos], -1)
    undup = np.zeros(len(sk), dtype=bool)
    undup[order] = ~dup
    twin[~undup] = -1
    twin[a == b] = -1
    return twin.reshape(m, 3)


@njit(cache=True, inline="always")
def _opposite_angle(l_opp, l1, l2):
    """The angle facing side ``l_opp`` in a triangle of sides (l_opp, l1, l2), stable and scale-free."""
    x = (l_opp - l1 + l2) * (l_opp + l1 - l2)
    y = (l_opp + l1 + l2) * (-l_opp + l1 + l2)
    if x <= 0.0:
        return 0.0
    if y <= 0.0:
        return np.pi
    return 2.0 * np.arctan(np.sqrt(x / y))


@njit(cache=True)
def _flip(F, L, twin, orig, slack, flat, flat_slack):
    """Flip non-Delaunay edges until none is left. ``F``, ``L``, ``twin``, ``orig`` change in place.

    ``L[f, i]`` is the length of edge ``F[f,i] -> F[f,i+1]``; ``orig[f, i]`` whether it is a mesh edge.
    ``flat`` (n,): vertices whose fan is flat; an edge whose four corners all are is flipped with
    ``flat_slack`` instead of ``slack`` (flips keep every vertex's angle sum, so this stays true).
    Returns the number of flips.
    """
    m = F.shape[0]
    stack = np.empty(3 * m + 16, dtype=np.int64)
    top = 0
    queued = np.zeros(3 * m, dtype=np.bool_)
    for h in range(3 * m):
        if twin[h // 3, h % 3] > h:
            stack[top] = h
            top += 1
            queued[h] = True
    # mesh edges left at each vertex: a flat flip keeps one (seeding.py reads a lost boundary
    # segment's angle at its end through the offset of a mesh edge both fans still share)
    kept = np.zeros(len(flat), dtype=np.int64)
    for f in range(m):
        for i in range(3):
            h = twin[f, i]
            if orig[f, i] and (h < 0 or h > 3 * f + i):
                kept[F[f, i]] += 1
                kept[F[f, (i + 1) % 3]] += 1
    flips = 0
    budget = 50 * m + 1000  # Delaunay flipping ends; this only guards against rounding loops
    while top > 0 and budget > 0:
        top -= 1
        h = stack[top]
        queued[h] = False
        f = h // 3
        i = h % 3
        t = twin[f, i]
        if t < 0:
            continue
        g = t // 3
        jj = t % 3
        if g == f:
            continue
        i1 = (i + 1) % 3
        i2 = (i + 2) % 3
        j1 = (jj + 1) % 3
        j2 = (jj + 2) % 3
        a = F[f, i]
        b = F[f, i1]
        c = F[f, i2]
        d = F[g, j2]
        if c == d or a == b:
            continue
        lab = L[f, i]
        lbc = L[f, i1]
        lca = L[f, i2]
        lad = L[g, j1]
        ldb = L[g, j2]
        if lab <= 0.0 or lbc <= 0.0 or lca <= 0.0 or lad <= 0.0 or ldb <= 0.0:
            continue
        ac = _opposite_angle(lab, lbc, lca)
        ad = _opposite_angle(lab, lad, ldb)
        if ac + ad <= np.pi + slack:
            if ac + ad <= np.pi + flat_slack or not (flat[a] and flat[b] and flat[c] and flat[d]):
                continue
            if orig[f, i] and (kept[a] < 2 or kept[b] < 2):
                continue
        if orig[f, i]:
            kept[a] -= 1
            kept[b] -= 1
        # unfold: a at the origin, b on +x, c above, d below; the new edge is c-d
        cx = (lab * lab + lca * lca - lbc * lbc) / (2.0 * lab)
        cy = np.sqrt(max(lca * lca - cx * cx, 0.0))
        dx = (lab * lab + lad * lad - ldb * ldb) / (2.0 * lab)
        dy = -np.sqrt(max(lad * lad - dx * dx, 0.0))
        lcd = np.sqrt((cx - dx) ** 2 + (cy - dy) ** 2)
        if not lcd > 0.0:
            continue
        t_bc = twin[f, i1]
        t_ca = twin[f, i2]
        t_ad = twin[g, j1]
        t_db = twin[g, j2]
        o_bc = orig[f, i1]
        o_ca = orig[f, i2]
        o_ad = orig[g, j1]
        o_db = orig[g, j2]
        # new faces f = (d, c, a) and g = (c, d, b), both counter-clockwise like the old ones
        F[f, 0] = d
        F[f, 1] = c
        F[f, 2] = a
        L[f, 0] = lcd
        L[f, 1] = lca
        L[f, 2] = lad
        F[g, 0] = c
        F[g, 1] = d
        F[g, 2] = b
        L[g, 0] = lcd
        L[g, 1] = ldb
        L[g, 2] = lbc
        orig[f, 0] = False
        orig[g, 0] = False
        orig[f, 1] = o_ca
        orig[f, 2] = o_ad
        orig[g, 1] = o_db
        orig[g, 2] = o_bc
        twin[f, 0] = 3 * g
        twin[g, 0] = 3 * f
        for hh, tt in ((3 * f + 1, t_ca), (3 * f + 2, t_ad), (3 * g + 1, t_db), (3 * g + 2, t_bc)):
            twin[hh // 3, hh % 3] = tt
            if tt >= 0:
                twin[tt // 3, tt % 3] = hh
                # look at the four outer edges again
                e = min(hh, tt)
                if not queued[e]:
                    queued[e] = True
                    stack[top] = e
                    top += 1
        flips += 1
        budget -= 1
    return flips


def flat_vertices(faces: np.ndarray, lengths: np.ndarray, twin: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool: vertices whose faces lie flat round them, as :func:`falloff.engine.fans.fans`
    decides it (an angle sum of 2 pi to 1e-9 with every edge shared by two faces, or at most pi
    where one of its edges is on the mesh boundary or non-manifold), on parts of the mesh where
    every vertex is (as :func:`falloff.engine.fans.planes_only`: elsewhere the front takes
    every fan as curved, and the flips stay those of a curved mesh)."""
    L = np.asarray(lengths, dtype=np.float64)
    total = np.zeros(n)
    for i in range(3):
        # at corner i: the opposite side and the two sides at it
        opp, s1, s2 = L[:, (i + 1) % 3], L[:, i], L[:, (i + 2) % 3]
        with np.errstate(invalid="ignore", divide="ignore"):
            x = (opp - s1 + s2) * (opp + s1 - s2)
            y = (opp + s1 + s2) * (-opp + s1 + s2)
            ang = np.where(x <= 0, 0.0, np.where(y <= 0, np.pi, 2.0 * np.arctan(np.sqrt(x / np.where(y > 0, y, 1.0)))))
        np.add.at(total, faces[:, i], np.where((s1 > 0) & (s2 > 0), ang, 0.0))
    open_ = np.zeros(n, dtype=bool)
    edge = twin < 0
    for i in range(3):
        open_[faces[edge[:, i], i]] = True
        open_[faces[edge[:, i], (i + 1) % 3]] = True
    flat = np.where(open_, total <= np.pi + 1e-9, np.abs(total - 2.0 * np.pi) <= 1e-9)
    if flat.all() or len(faces) == 0:
        return flat
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    _, part = connected_components(sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)), directed=False)
    return flat & ~(np.bincount(part, weights=~flat) > 0)[part]


def delaunay(
    vertices: np.ndarray, faces: np.ndarray, slack: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The intrinsic Delaunay triangulation of a triangle mesh.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
    slack : float, optional
        Flip where the angles facing an edge sum above pi + slack (default :data:`FLIP_SLACK`;
        a tiny slack gives the full intrinsic Delaunay triangulation).

    Returns
    -------
    faces : (m, 3) int64
        The same number of faces over the same vertices, counter-clockwise like the input.
    lengths : (m, 3) float64
        ``lengths[f, i]``: the intrinsic length of edge ``faces[f, i] -> faces[f, (i + 1) % 3]``.
    original : (m, 3) bool
        Whether that edge is an edge of the input mesh (a straight segment in space).
    flips : int
    """
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.array(faces, dtype=np.int64, copy=True).reshape(-1, 3)
    if len(F) == 0:
        return F, np.zeros((0, 3)), np.zeros((0, 3), dtype=bool), 0
    L = np.linalg.norm(V[F[:, [1, 2, 0]]] - V[F], axis=2)
    twin = _twins(F, len(V))
    orig = np.ones(F.shape, dtype=np.bool_)
    flat = flat_vertices(F, L, twin, len(V))
    flips = _flip(F, L, twin, orig, FLIP_SLACK if slack is None else float(slack), flat, FLAT_SLACK)
    return F, L, orig, int(flips)
