"""What a viewport draws: a level of detail made of the mesh's own vertices, and vertex normals.

A viewport on a CPU renderer (WebGL on SwiftShader: cloud hubs, CI) spends its frame on
triangles: the 1.3M faces of a 655k-vertex sphere take 0.5-1 s to draw, although at 640 x 480
most of them are smaller than a pixel. :func:`level_of_detail` clusters the vertices on a grid
(vertex clustering, Rossignac and Borrel 1993) and keeps, per cell, the *original* vertex nearest
the cell's mean, so what is drawn at a kept vertex is exactly the model's value there: colours
``rgb[lod.vertices]``, deformed positions ``positions[lod.vertices]``. A cell never joins
vertices of different connected parts (two fingers stay two), a thin part squashed flat into one
layer of cells loses both its sides (a triangle met twice cancels, counted mod 2), and a face that
the clustering folded over is turned back. A sliver left standing upright where kept vertices line
up (a "wall", whose back a camera sees and two-sided lighting draws dark) has its long edge flipped
with its neighbour's, which keeps every edge's two faces. So a closed mesh is drawn closed, with no edge used by
one face only, and an open one keeps its own boundary. The model itself is untouched:
painting, picking and weights use every vertex.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import MeshError
from .mesh import Mesh

#: A face this flat (twice its area over its longest edge squared) is a wall standing on that edge.
_WALL = 0.05
#: Rounds of wall flips (a face takes part in one flip a round).
_WALL_ROUNDS = 3
#: Grid refinements tried before settling for the last one (each one a few tenths of a second at 655k).
_TRIES = 5


@dataclass(frozen=True)
class LevelOfDetail:
    """The drawn surface: a subset of the mesh's vertices and faces over them.

    Attributes
    ----------
    vertices : (k,) int64
        Indices of the mesh vertices drawn (all of them, in order, when nothing was reduced).
    faces : (f, 3) int64
        Triangles over ``vertices`` (values in ``[0, k)``), oriented as the faces they replace.
    n_model_faces : int
        The mesh's own face count (for the status line: "drawn with f of n faces").
    """

    vertices: np.ndarray
    faces: np.ndarray
    n_model_faces: int

    @property
    def reduced(self) -> bool:
        """True when fewer faces are drawn than the mesh has."""
        return len(self.faces) < self.n_model_faces


def level_of_detail(mesh: Mesh, max_faces: int | None) -> LevelOfDetail:
    """At most about ``max_faces`` triangles that look like ``mesh`` (None: the mesh as it is).

    Parameters
    ----------
    mesh : Mesh
        The model's surface.
    max_faces : int or None
        The drawing budget. A mesh within it is drawn whole.

    Raises
    ------
    MeshError
        ``max_faces`` is not a positive number.

    Returns
    -------
    LevelOfDetail
        ``vertices`` (k,) original vertex indices, ``faces`` (f, 3) over them, f <= ``max_faces``
        (or the coarsest grid tried, when even that has more faces).
    """
    n, m = mesh.n_vertices, mesh.n_faces
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if max_faces is not None and not max_faces >= 1:
        raise MeshError(f"max_faces must be a positive number of triangles (or None: draw every face), got {max_faces}")
    if max_faces is None or m <= max_faces or n == 0:
        return LevelOfDetail(np.arange(n, dtype=np.int64), faces, m)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    area = float(mesh.face_areas.sum())
    # a surface of area A cut by cells of side h fills about 1.5 A / h^2 cells, each about 2 faces
    h = np.sqrt(3.0 * area / max_faces) if area > 0 else float(mesh.scale) / np.sqrt(max_faces)
    best = None
    for _ in range(_TRIES):
        best = _cluster(v, faces, mesh.components, max(h, 1e-300), mesh.vertex_normals)
        got = len(best.faces)
        if got <= max_faces:
            break
        h *= np.sqrt(got / max_faces) * 1.05
    return LevelOfDetail(best.vertices, best.faces, m)


def _cluster(v: np.ndarray, faces: np.ndarray, parts: np.ndarray, h: float, normals: np.ndarray) -> LevelOfDetail:
    """One vertex per (grid cell, connected part); faces whose corners fall in three cells, met an odd number of times.

    A face that folds over (its normal against its corners' surface normals: a sliver where the
    kept vertices cross) is turned back (its corners reversed): dropping it would leave a hole, and
    kept as it is, two-sided lighting would draw it dark.
    """
    cell = np.floor((v - v.min(axis=0)) / h).astype(np.int64)
    parts = np.asarray(parts, dtype=np.int64)
    dims = [int(c) + 1 for c in cell.max(axis=0)] + [int(parts.max()) + 1]
    if float(np.prod(np.asarray(dims, dtype=np.float64))) < 2.0**62:  # one integer key per cell: a fast unique
        key = ((cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]) * dims[3] + parts
        _, cluster = np.unique(key, return_inverse=True)
    else:
        _, cluster = np.unique(np.column_stack([cell, parts]), axis=0, return_inverse=True)
    cluster = cluster.ravel()
    k = int(cluster.max()) + 1
    counts = np.bincount(cluster, minlength=k).astype(np.float64)
    mean = np.column_stack([np.bincount(cluster, weights=v[:, j], minlength=k) for j in range(3)]) / counts[:, None]
    # the member nearest its cell's mean stands for the cell
    d = np.einsum("ij,ij->i", v - mean[cluster], v - mean[cluster])
    order = np.lexsort((d, cluster))
    first = np.r_[True, cluster[order][1:] != cluster[order][:-1]]
    rep = order[first]  # rep[c]: the vertex standing for cluster c (clusters come out sorted)
    cf = cluster[faces]
    keep = (cf[:, 0] != cf[:, 1]) & (cf[:, 1] != cf[:, 2]) & (cf[:, 0] != cf[:, 2])
    cf = _odd_faces(cf[keep], k)
    for _ in range(_WALL_ROUNDS):
        cf, flipped = _flip_walls(cf, v[rep], k)
        if not flipped:
            break
    tri = v[rep[cf]]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    along = np.einsum("ij,ij->i", face_n, normals[rep[cf]].sum(axis=1))
    cf[along < 0] = cf[along < 0][:, ::-1]  # a fold-over sliver, turned back
    return LevelOfDetail(rep.astype(np.int64), cf, len(faces))


def _flip_walls(cf: np.ndarray, pos: np.ndarray, k: int) -> tuple[np.ndarray, int]:
    """Flip the long edge of each wall: a sliver standing across the surface where kept vertices line up.

    Three kept vertices a, b, c nearly on one line (on a sphere: on one great circle) give a face
    (a, c, b) that stands upright between the chord a-c and the vertex b above it. Its faces are
    all there (no hole), but a camera sees its back, which two-sided lighting draws dark: a speck.
    The neighbour (c, a, d) across the long edge and the wall make the quad a-d-c-b; the faces
    (a, d, b), (d, c, b) have the same edges round it, so the surface stays closed, and both lie
    along the surface.

    Parameters
    ----------
    cf : (f, 3) int64
        Triangles over cluster indices in ``[0, k)``.
    pos : (k, 3) float64
        The clusters' (kept vertices') positions.
    k : int
        The number of clusters.

    Returns
    -------
    faces : (f, 3) int64
        The same count of triangles, walls flipped away where the neighbour allows.
    flipped : int
        How many walls were flipped.
    """
    if len(cf) < 2:
        return cf, 0
    tri = pos[cf]
    # edge j runs from corner j to corner j + 1; its length squared, and the face's doubled area
    edge = [tri[:, (j + 1) % 3] - tri[:, j] for j in range(3)]
    e2 = np.stack([np.einsum("ij,ij->i", e, e) for e in edge], axis=1)
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    long_j = np.argmax(e2, axis=1)
    longest = e2[np.arange(len(cf)), long_j]
    walls = np.flatnonzero((longest > 0) & (area2 < _WALL * longest))
    if not len(walls):
        return cf, 0
    # directed edge keys: the neighbour across a -> c holds c -> a
    src = cf.ravel()
    dst = cf[:, [1, 2, 0]].ravel()
    key = src * k + dst
    order = np.argsort(key)
    sorted_key = key[order]
    a = cf[walls, long_j[walls]]
    c = cf[walls, (long_j[walls] + 1) % 3]
    b = cf[walls, (long_j[walls] + 2) % 3]
    at = np.searchsorted(sorted_key, c * k + a)
    at = np.minimum(at, len(sorted_key) - 1)
    found = sorted_key[at] == c * k + a
    # the edge must be shared by exactly two faces (the wall and one neighbour)
    undirected = np.minimum(src, dst) * k + np.maximum(src, dst)
    u_sorted = np.sort(undirected)
    ac = np.minimum(a, c) * k + np.maximum(a, c)
    twice = np.searchsorted(u_sorted, ac, side="right") - np.searchsorted(u_sorted, ac) == 2
    half = order[at]  # the neighbour's directed edge c -> a: face half // 3, corner half % 3
    n_face = half // 3
    d = cf[n_face, (half % 3 + 2) % 3]
    bd = np.minimum(b, d) * k + np.maximum(b, d)
    bd_new = np.searchsorted(u_sorted, bd, side="right") == np.searchsorted(u_sorted, bd)
    ok = found & twice & bd_new & (b != d)
    w, n_face, a, b, c, d = walls[ok], n_face[ok], a[ok], b[ok], c[ok], d[ok]
    # a face takes part in one flip a round
    once = np.bincount(np.r_[w, n_face], minlength=len(cf)) == 1
    ok = once[w] & once[n_face]
    w, n_face, a, b, c, d = w[ok], n_face[ok], a[ok], b[ok], c[ok], d[ok]
    out = cf.copy()
    out[w] = np.column_stack([a, d, b])
    out[n_face] = np.column_stack([d, c, b])
    return out, len(w)


def _odd_faces(cf: np.ndarray, k: int) -> np.ndarray:
    """The clustered faces that do not cancel: each triangle once if it came an odd number of times.

    Clustering maps a closed surface to a closed one only counted mod 2: every edge is used an even
    number of times *with repeats*. A thin part squashed into one cell layer gives the same triangle
    twice, its two sides; keeping one copy (a plain unique) leaves an edge used once, a hole, and
    dropping both leaves every edge even. So a closed mesh gives a LOD with no one-sided edge, and
    an open one keeps (the image of) its own boundary.

    Parameters
    ----------
    cf : (f, 3) int64
        Triangles over cluster indices in ``[0, k)``, no two corners equal.
    k : int
        The number of clusters.

    Returns
    -------
    (g, 3) int64
        Each triangle met an odd number of times, once, in first-met order, wound as most of its
        copies are (so a sheet's two sides, cancelled, never decide it).
    """
    s = np.sort(cf, axis=1)
    if k < 2_000_000:  # one integer per triangle (k**3 < 2**63): a fast unique
        _, first, inv = np.unique((s[:, 0] * k + s[:, 1]) * k + s[:, 2], return_index=True, return_inverse=True)
    else:
        _, first, inv = np.unique(s, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    # +1 where the corners run as an even (cyclic) order of the sorted ones, -1 where reversed
    a, b, c = cf[:, 0], cf[:, 1], cf[:, 2]
    even = (a < b).astype(np.int64) + (b < c) + (c < a) == 2
    times = np.bincount(inv, minlength=len(first))
    net = np.bincount(inv, weights=np.where(even, 1.0, -1.0), minlength=len(first))
    odd = np.flatnonzero(times % 2 == 1)
    odd = odd[np.argsort(first[odd])]
    out = s[first[odd]]
    back = net[odd] < 0  # odd count: net is odd, never 0
    out[back] = out[back][:, ::-1]
    return out


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals of a surface given as arrays (a moved mesh, say).

    The same normals as :attr:`Mesh.vertex_normals`, without building a Mesh (whose checks and
    caches a redraw of deformed positions does not need).

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int

    Returns
    -------
    (n, 3) float64
        Zero where no face touches a vertex.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    n = len(v)
    acc = np.zeros((n, 3))
    if len(f):
        a, b = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
        # the cross product written out: np.cross is several times slower on long arrays
        cross = (
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        )
        idx = f.T.ravel()
        for j in range(3):
            acc[:, j] = np.bincount(idx, weights=np.tile(cross[j], 3), minlength=n)
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    return np.divide(acc, norm, out=np.zeros_like(acc), where=norm > 0)
