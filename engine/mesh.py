"""Triangle meshes with the per-mesh caches that every distance query reuses.

A :class:`Mesh` validates its input once (finite ``(n, 3)`` vertices, triangle faces in range,
polygons fan-triangulated) and then computes, lazily and only once, what the metrics need: the
edge graph (``scipy.sparse`` CSR with Euclidean edge lengths), vertex adjacency, connected
components, open boundary edges, a KD-tree, and the vertex-to-face incidence that the surface
front walks over. A mesh is immutable: its caches never go stale.
"""

from __future__ import annotations

import itertools
import os
import warnings
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
import trimesh
from scipy.spatial import cKDTree

from .errors import EmptyMeshError, MeshError, MeshFileError
from .fmm import EdgeMarcher, Marcher
from .graph import EdgeGraph
from .meshfile import read_mesh_file
from .windows import WindowMarcher

#: Meshes shipped inside the package (``Mesh.example(name)``).
EXAMPLES = ("spot",)

_UIDS = itertools.count(1)
#: Largest coordinate magnitude and smallest bounding-box diagonal accepted: inside this range every
#: metric is scale-free (tested from 1e-30 to 1e40); outside, squared lengths overflow or underflow.
MAX_COORDINATE = 1e40
MIN_SIZE = 1e-30


def import_open3d() -> Any:
    """Import open3d on first use (it takes ~1 s), without its Jupyter web-visualizer banner."""
    os.environ.setdefault("OPEN3D_DISABLE_WEB_VISUALIZER", "true")
    import open3d

    return open3d


class DegenerateFacesWarning(UserWarning):
    """The mesh has zero-area faces; they are kept, and the surface metric uses only their edges."""


def _triangulate(faces: Any) -> np.ndarray:
    """Return (m, 3) int64 triangles from triangles, (m, k) polygons or ragged polygon lists."""
    if isinstance(faces, np.ndarray) and faces.dtype != object:
        arr = faces
    else:
        rows = list(faces)
        if not rows:
            return np.zeros((0, 3), dtype=np.int64)
        lengths = {len(r) for r in rows}
        if len(lengths) == 1:
            arr = np.asarray(rows)
        else:  # ragged n-gons: fan-triangulate each polygon
            tris = []
            for r in rows:
                r = list(r)
                if len(r) < 3:
                    raise MeshError(f"a face has {len(r)} vertices; faces need at least 3")
                tris.extend((r[0], r[i], r[i + 1]) for i in range(1, len(r) - 1))
            arr = np.asarray(tris)
    if arr.size == 0:
        return np.zeros((0, 3), dtype=np.int64)
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise MeshError(f"faces must be an (m, 3) array of vertex indices (or polygons), got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        if not np.issubdtype(arr.dtype, np.floating) or not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
            raise MeshError("faces must hold integer vertex indices")
    arr = arr.astype(np.int64)
    if arr.shape[1] > 3:  # fan-triangulate (m, k) polygons
        k = arr.shape[1]
        arr = np.concatenate([arr[:, [0, i, i + 1]] for i in range(1, k - 1)], axis=0)
    return np.ascontiguousarray(arr)


class Mesh(EdgeGraph):
    """An immutable triangle mesh with cached adjacency, edge graph and spatial index.

    Parameters
    ----------
    vertices : (n, 3) array_like of float
        Vertex positions. Must be finite.
    faces : (m, 3) array_like of int, or polygons
        Vertex indices per face. Quads, (m, k) polygons and ragged lists of n-gons are
        fan-triangulated. May be empty (a point cloud: only the ``"space"`` metric applies).
    name : str, optional
        A display name (the file stem for :meth:`load`).

    Raises
    ------
    EmptyMeshError
        If there are no vertices.
    MeshError
        If vertices are not (n, 3) finite numbers, or faces reference missing vertices.
    """

    def __init__(self, vertices: Any, faces: Any = (), name: str | None = None) -> None:
        try:
            v = np.asarray(vertices)
            if v.dtype.kind == "c":  # float64 conversion would drop the imaginary part silently
                raise MeshError("vertices must be real numbers, got complex values; pass the real part if you mean it")
            v = np.array(v, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise MeshError(f"vertices must be an (n, 3) array of numbers: {exc}") from None
        if v.size == 0:
            raise EmptyMeshError("the mesh has no vertices: load a file with geometry or pass (n, 3) vertices")
        if v.ndim != 2 or v.shape[1] != 3:
            raise MeshError(f"vertices must have shape (n, 3), got {v.shape}")
        bad = ~np.isfinite(v).all(axis=1)
        if bad.any():
            first = np.flatnonzero(bad)[:5].tolist()
            raise MeshError(
                f"{int(bad.sum())} vertices have NaN or infinite coordinates (first: {first}); "
                "fix or remove them before building weights"
            )
        big = float(np.abs(v).max())
        size = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
        if big > MAX_COORDINATE or 0.0 < size < MIN_SIZE:
            raise MeshError(
                f"the mesh is {size:.3g} units across with coordinates up to {big:.3g}; falloff computes exact "
                f"distances for meshes from {MIN_SIZE:g} to {MAX_COORDINATE:g} units (beyond, squared lengths "
                "overflow or underflow): rescale the vertices (e.g. to metres or millimetres) before loading"
            )
        f = _triangulate(faces)
        if f.size:
            lo, hi = int(f.min()), int(f.max())
            if lo < 0 or hi >= len(v):
                raise MeshError(
                    f"faces reference vertex {lo if lo < 0 else hi} but the mesh has vertices 0..{len(v) - 1}; "
                    "the face list does not match the vertex list"
                )
        v.setflags(write=False)
        f.setflags(write=False)
        self._vertices = v
        self._faces = f
        self.name = name or "mesh"
        self.source: str | None = None
        self.uid = next(_UIDS)  # identifies this mesh in caches (ids of dead objects get reused)
        if len(self.degenerate_faces):
            warnings.warn(
                f"{self.name}: {len(self.degenerate_faces)} zero-area faces; they are kept (the surface metric "
                "uses only their edges)",
                DegenerateFacesWarning,
                stacklevel=2,
            )

    # ------------------------------------------------------------------ construction
    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Mesh:
        """Read a mesh file (OBJ, PLY, STL, OFF, glTF/GLB) through trimesh, keeping vertex order.

        Raises
        ------
        MeshFileError
            If the file is missing, of an unknown format, or holds no triangle geometry.
        """
        p = Path(path)
        vertices, faces = read_mesh_file(p)
        try:
            # A file name's undecodable bytes (surrogateescape) would make a name no file can store.
            mesh = cls(vertices, faces, name=os.fsencode(p.stem).decode("utf-8", "replace"))
        except MeshError as exc:
            raise type(exc)(f"{p.name}: {exc}") from None
        mesh.source = str(p)
        return mesh

    @classmethod
    def coerce(cls, obj: Any) -> Mesh | None:
        """``obj`` as a Mesh: a Mesh itself, a mesh file path (loaded), or a trimesh-like object
        with ``vertices`` and ``faces``; None for anything else (the caller names the error)."""
        if isinstance(obj, Mesh):
            return obj
        if isinstance(obj, str | os.PathLike):
            return cls.load(obj)
        if hasattr(obj, "vertices") and hasattr(obj, "faces"):
            return cls.from_trimesh(obj)
        return None

    @classmethod
    def example(cls, name: str = "spot") -> Mesh:
        """A mesh shipped with the package: ``"spot"`` (Keenan Crane's CC0 cow, 2,930 vertices)."""
        if name not in EXAMPLES:
            raise MeshFileError(f"no example mesh {name!r}; shipped examples: {', '.join(EXAMPLES)}")
        path = resources.files("falloff.engine").joinpath("data", f"{name}.obj")
        with resources.as_file(path) as real:
            return cls.load(real)

    @classmethod
    def from_trimesh(cls, tm: trimesh.Trimesh, name: str | None = None) -> Mesh:
        """Wrap a :class:`trimesh.Trimesh` (vertices and faces are copied)."""
        return cls(np.asarray(tm.vertices), np.asarray(tm.faces), name=name)

    def to_trimesh(self) -> trimesh.Trimesh:
        """A :class:`trimesh.Trimesh` with the same vertices and faces, unprocessed."""
        return trimesh.Trimesh(self._vertices.copy(), self._faces.copy(), process=False)

    def to_open3d(self) -> Any:
        """An ``open3d.geometry.TriangleMesh`` copy (open3d is imported on first use)."""
        o3d = import_open3d()

        m = o3d.geometry.TriangleMesh()
        m.vertices = o3d.utility.Vector3dVector(self._vertices.copy())
        m.triangles = o3d.utility.Vector3iVector(self._faces.astype(np.int32, copy=True))
        return m

    @cached_property
    def raycasting_scene(self) -> Any:
        """An open3d ``RaycastingScene`` of this mesh (float32 copies), built on first use.

        The one scene every ray cast (picking, occlusion, limb crossings) shares; it lives as long
        as the mesh, whose vertices and faces never change.
        """
        o3d = import_open3d()
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(
            o3d.core.Tensor(np.ascontiguousarray(self._vertices, dtype=np.float32)),
            o3d.core.Tensor(np.ascontiguousarray(self._faces, dtype=np.uint32)),
        )
        return scene

    @classmethod
    def from_open3d(cls, m: Any, name: str | None = None) -> Mesh:
        """Build a Mesh from an ``open3d.geometry.TriangleMesh``."""
        return cls(np.asarray(m.vertices), np.asarray(m.triangles), name=name)

    # ------------------------------------------------------------------ basic data
    @property
    def vertices(self) -> np.ndarray:
        """(n, 3) float64 vertex positions (read-only)."""
        return self._vertices

    @property
    def faces(self) -> np.ndarray:
        """(m, 3) int64 triangle vertex indices (read-only)."""
        return self._faces

    @property
    def n_vertices(self) -> int:
        """Number of vertices, ``len(vertices)``."""
        return len(self._vertices)

    @property
    def n_faces(self) -> int:
        """Number of triangles, ``len(faces)``."""
        return len(self._faces)

    def __len__(self) -> int:
        return self.n_vertices

    def __repr__(self) -> str:
        return f"Mesh({self.name!r}, {self.n_vertices} vertices, {self.n_faces} faces)"

    # ------------------------------------------------------------------ cached geometry
    @cached_property
    def face_areas(self) -> np.ndarray:
        """(m,) triangle areas."""
        if not self.n_faces:
            return np.zeros(0)
        return 0.5 * np.linalg.norm(self._face_cross, axis=1)

    @cached_property
    def _face_cross(self) -> np.ndarray:
        v, f = self._vertices, self._faces
        return np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])

    @cached_property
    def degenerate_faces(self) -> np.ndarray:
        """Indices of faces with (near) zero area or repeated vertices."""
        if not self.n_faces:
            return np.zeros(0, dtype=np.int64)
        f = self._faces
        repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
        tiny = self.face_areas <= 1e-14 * max(self.scale, 1e-300) ** 2
        return np.flatnonzero(repeated | tiny)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(m, 3) unit face normals (zero for degenerate faces)."""
        c = self._face_cross
        n = np.linalg.norm(c, axis=1, keepdims=True)
        return np.divide(c, n, out=np.zeros_like(c), where=n > 0)

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """(n, 3) area-weighted unit vertex normals (zero where no face touches a vertex)."""
        acc = np.zeros_like(self._vertices)
        if self.n_faces:
            for k in range(3):
                np.add.at(acc, self._faces[:, k], self._face_cross)
        n = np.linalg.norm(acc, axis=1, keepdims=True)
        return np.divide(acc, n, out=np.zeros_like(acc), where=n > 0)

    @cached_property
    def scale(self) -> float:
        """Length of the bounding-box diagonal."""
        return float(np.linalg.norm(self._vertices.max(axis=0) - self._vertices.min(axis=0)))

    @cached_property
    def centroid(self) -> np.ndarray:
        """(3,) mean vertex position."""
        return self._vertices.mean(axis=0)

    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) minimum and maximum corner."""
        return np.stack([self._vertices.min(axis=0), self._vertices.max(axis=0)])

    @cached_property
    def edges(self) -> np.ndarray:
        """(e, 2) unique undirected edges, ``edges[:, 0] < edges[:, 1]``."""
        if not self.n_faces:
            return np.zeros((0, 2), dtype=np.int64)
        return self._edge_data[0]

    @cached_property
    def _edge_data(self) -> tuple[np.ndarray, np.ndarray]:
        f = self._faces
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        e.sort(axis=1)
        e = e[e[:, 0] != e[:, 1]]
        key = e[:, 0] * self.n_vertices + e[:, 1]
        uniq, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
        edges = np.stack([uniq // self.n_vertices, uniq % self.n_vertices], axis=1)
        return edges, counts

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """(e,) Euclidean length of each edge in :attr:`edges`."""
        e = self.edges
        return np.linalg.norm(self._vertices[e[:, 0]] - self._vertices[e[:, 1]], axis=1)

    @cached_property
    def graph(self) -> sp.csr_matrix:
        """(n, n) symmetric CSR matrix of edge lengths (the "along edges" metric's graph)."""
        n, e, w = self.n_vertices, self.edges, self.edge_lengths
        # Zero-length edges (duplicated vertices) would vanish from a sparse matrix: keep them tiny.
        w = np.maximum(w, 1e-300)
        g = sp.coo_matrix((np.r_[w, w], (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
        return g.tocsr()

    @cached_property
    def boundary_edges(self) -> np.ndarray:
        """(b, 2) edges used by exactly one face: the mesh's holes and open borders."""
        if not self.n_faces:
            return np.zeros((0, 2), dtype=np.int64)
        edges, counts = self._edge_data
        return edges[counts == 1]

    @cached_property
    def nonmanifold_edges(self) -> np.ndarray:
        """(k, 2) edges shared by more than two faces."""
        if not self.n_faces:
            return np.zeros((0, 2), dtype=np.int64)
        edges, counts = self._edge_data
        return edges[counts > 2]

    @cached_property
    def kdtree(self) -> cKDTree:
        """A :class:`scipy.spatial.cKDTree` over the vertices."""
        return cKDTree(self._vertices)

    @cached_property
    def vertex_faces(self) -> tuple[np.ndarray, np.ndarray]:
        """CSR incidence ``(indptr, faces)``: faces touching vertex i are ``faces[indptr[i]:indptr[i+1]]``.

        Degenerate faces stay in: the front uses only their edges (their triangle update is void).
        """
        f = self._faces
        fid = np.repeat(np.arange(len(f), dtype=np.int64), 3)
        vid = f.ravel()
        order = np.argsort(vid, kind="stable")
        counts = np.bincount(vid, minlength=self.n_vertices)
        indptr = np.zeros(self.n_vertices + 1, dtype=np.int64)
        np.cumsum(counts, out=indptr[1:])
        return indptr, fid[order].astype(np.int64)

    @cached_property
    def marcher(self):
        """The surface metric's reusable front solver (:class:`falloff.engine.fmm.Marcher`)."""
        return Marcher(self._vertices, self._faces, self.vertex_faces)

    @cached_property
    def window_marcher(self) -> WindowMarcher:
        """The "exact" metric's reusable solver (:class:`falloff.engine.windows.WindowMarcher`)."""
        return WindowMarcher(self._vertices, self._faces)

    @cached_property
    def edge_marcher(self):
        """The "along edges" metric's reusable Dijkstra front (:class:`falloff.engine.fmm.EdgeMarcher`)."""
        return EdgeMarcher(self.graph)

    def report(self) -> dict[str, int]:
        """Count the problems a user should know about (uses open3d's manifold checks).

        Returns
        -------
        dict
            ``degenerate_faces``, ``boundary_edges``, ``nonmanifold_edges``, ``components``,
            ``duplicated_vertices`` and ``nonmanifold_vertices``.
        """
        report = {
            "degenerate_faces": len(self.degenerate_faces),
            "boundary_edges": len(self.boundary_edges),
            "nonmanifold_edges": len(self.nonmanifold_edges),
            "components": self.n_components,
            "duplicated_vertices": int(len(self._vertices) - len(np.unique(self._vertices, axis=0))),
        }
        if self.n_faces:
            o3 = self.to_open3d()
            report["nonmanifold_vertices"] = len(o3.get_non_manifold_vertices())
        else:
            report["nonmanifold_vertices"] = 0
        return report

    def cleaned(self) -> tuple[Mesh, np.ndarray]:
        """Merge duplicated vertices and drop degenerate faces.

        Returns
        -------
        mesh : Mesh
            The cleaned mesh.
        index_map : (n,) int64
            For each original vertex, its index in the cleaned mesh (to carry selections over).
        """
        uniq, inverse = np.unique(self._vertices, axis=0, return_inverse=True)
        inverse = inverse.ravel().astype(np.int64)
        f = inverse[self._faces]
        ok = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
        m = Mesh(uniq, f[ok], name=self.name)
        return m, inverse
