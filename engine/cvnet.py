"""The control points of a spline curve or NURBS surface, as the point set a deformer weighs.

The patent: "in other types of model the deformation area is defined on non-surface points, such
as spline curve control points which form a portion of the model definition". A
:class:`ControlNet` is that point set. It offers what the weights need from a mesh (positions,
neighbours, connected parts, one front solver per metric), so :class:`~falloff.engine.Deformer`,
region inference and the Rig work on control points unchanged. The three metrics on control
points (``docs/PARAMETRIC.md``):

- ``"space"``: the straight line between control points (and, as on a mesh, to the net lines
  joining two boundary control points);
- ``"edges"``: along the control net (a surface's rows and columns of CVs, a curve's control
  polygon), Dijkstra over its lines;
- ``"surface"``: across the evaluated surface, between the points where each control point has
  its most influence, its Greville point (or along a curve's arc length). The model supplies
  this front (:class:`falloff.engine.nurbs.GrevilleMarcher`, or an arc-length path graph);
- ``"exact"``: the same distance measured exactly over the surface's tessellation (window
  propagation in place of fast marching); on a curve the arc length already is exact, so
  ``"exact"`` is ``"surface"`` there.

Regions are sets of control points; a region's boundary is its control points with a neighbour
along the net outside it, exactly as on a mesh's edges.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .fmm import EdgeMarcher
from .graph import EdgeGraph

# Negative ids: a Deformer caches distances per ``uid`` and Mesh uids count up from 1, so a
# control net can never be mistaken for a mesh.
_UIDS = itertools.count(-1, -1)


def grid_edges(nu: int, nv: int) -> np.ndarray:
    """(e, 2) lines of a (nu, nv) control net, points numbered in C order (``i * nv + j``)."""
    ids = np.arange(nu * nv, dtype=np.int64).reshape(nu, nv)
    along_u = np.stack([ids[:-1, :].ravel(), ids[1:, :].ravel()], axis=1)
    along_v = np.stack([ids[:, :-1].ravel(), ids[:, 1:].ravel()], axis=1)
    return np.concatenate([along_u, along_v])


def coincident_pairs(points: np.ndarray, rel_tol: float = 1e-9) -> np.ndarray:
    """(k, 2) pairs of points at the same place (a closed surface's seam, a sphere's pole).

    A closed NURBS surface repeats its seam's control points (Rhino's cylinders, revolutions,
    spheres): joining the twins in the net lets regions and fronts cross the seam.
    """
    P = np.asarray(points, dtype=np.float64)
    scale = float(np.linalg.norm(P.max(axis=0) - P.min(axis=0))) if len(P) else 0.0
    pairs = cKDTree(P).query_pairs(max(rel_tol * scale, 1e-300), output_type="ndarray")
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 2)


def weld_labels(points: np.ndarray, rel_tol: float = 1e-9) -> np.ndarray:
    """(n,) for each point the index (0..m-1) of its welded copy: points at the same place share one."""
    n = len(points)
    pairs = coincident_pairs(points, rel_tol)
    if not len(pairs):
        return np.arange(n, dtype=np.int64)
    g = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    return labels.astype(np.int64)


def polygon_edges(n: int) -> np.ndarray:
    """(n - 1, 2) segments of an open control polygon."""
    i = np.arange(n - 1, dtype=np.int64)
    return np.stack([i, i + 1], axis=1)


class ControlNet(EdgeGraph):
    """A model's control points with their net: what a Deformer weighs on a parametric model.

    Parameters
    ----------
    points : (n, 3) float64
        Control point positions (a surface's in C order: ``i * nv + j``).
    edges : (e, 2) int64
        The net's lines (:func:`grid_edges`, :func:`polygon_edges`).
    cells : int
        Number of net cells (quads of a surface's net, segments of a curve's polygon); non-zero
        says the points are connected (as a mesh's face count).
    surface_marcher : callable
        Builds the ``"surface"`` front on first use (the model's Greville or arc-length solver).
    name : str
    exact_marcher : callable, optional
        Builds the ``"exact"`` front on first use; without it (a curve, whose arc length is
        already exact) ``"exact"`` uses the ``"surface"`` front.
    """

    def __init__(
        self,
        points: np.ndarray,
        edges: np.ndarray,
        cells: int,
        surface_marcher: Callable[[], Any],
        name: str = "model",
        exact_marcher: Callable[[], Any] | None = None,
    ) -> None:
        v = np.array(points, dtype=np.float64)
        v.setflags(write=False)
        self._vertices = v
        self._edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        self._cells = int(cells)
        self._surface_marcher = surface_marcher
        self._exact_marcher = exact_marcher
        self.name = name
        self.uid = next(_UIDS)

    def __repr__(self) -> str:
        return f"ControlNet({self.name!r}, {self.n_vertices} control points)"

    # ------------------------------------------------------------------ the mesh-like interface
    @property
    def vertices(self) -> np.ndarray:
        """(n, 3) control point positions, read-only."""
        return self._vertices

    @property
    def n_vertices(self) -> int:
        """Number of control points (the rows of every weight array on this net)."""
        return len(self._vertices)

    @property
    def n_faces(self) -> int:
        """Net cells (non-zero: the control points are connected, not a point cloud)."""
        return self._cells

    @property
    def edges(self) -> np.ndarray:
        """(e, 2) net lines."""
        return self._edges

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """(e,) straight lengths of the net lines."""
        V = self._vertices
        return np.linalg.norm(V[self._edges[:, 0]] - V[self._edges[:, 1]], axis=1)

    @cached_property
    def graph(self) -> sp.csr_matrix:
        """(n, n) symmetric CSR of net line lengths (the "edges" metric)."""
        return _symmetric(self.n_vertices, self._edges, self.edge_lengths)

    @cached_property
    def scale(self) -> float:
        """Bounding-box diagonal of the control points."""
        V = self._vertices
        return float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))

    @property
    def centroid(self) -> np.ndarray:
        """(3,) mean of the control points."""
        return self._vertices.mean(axis=0)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner of the control points."""
        return np.stack([self._vertices.min(axis=0), self._vertices.max(axis=0)])

    @cached_property
    def kdtree(self) -> cKDTree:
        """A :class:`scipy.spatial.cKDTree` over the control points (built once)."""
        return cKDTree(self._vertices)

    @cached_property
    def edge_marcher(self) -> EdgeMarcher:
        """The ``"edges"`` front: Dijkstra along the net's lines."""
        return EdgeMarcher(self.graph)

    @cached_property
    def marcher(self) -> Any:
        """The ``"surface"`` front: across the evaluated surface (or along the curve)."""
        return self._surface_marcher()

    @cached_property
    def window_marcher(self) -> Any:
        """The ``"exact"`` front: exact distances across the evaluated surface (a curve: its arc length)."""
        return self.marcher if self._exact_marcher is None else self._exact_marcher()


def _symmetric(n: int, edges: np.ndarray, lengths: np.ndarray) -> sp.csr_matrix:
    rows = np.r_[edges[:, 0], edges[:, 1]]
    cols = np.r_[edges[:, 1], edges[:, 0]]
    g = sp.coo_matrix((np.r_[lengths, lengths], (rows, cols)), shape=(n, n)).tocsr()
    g.sum_duplicates()
    return g


def path_marcher(n: int, lengths: np.ndarray) -> EdgeMarcher:
    """A front along a path 0-1-...-(n-1) whose step i -> i+1 has ``lengths[i]`` (a curve's arc length)."""
    edges = polygon_edges(n)
    # a zero-length step (coincident Greville points) is still a step: keep it in the sparse graph
    return EdgeMarcher(_symmetric(n, edges, np.maximum(np.asarray(lengths, dtype=np.float64), 1e-300)))


def points_of(model: Any) -> Any:
    """What a deformer weighs on ``model``: a parametric model's :class:`ControlNet`, else the model itself."""
    net = getattr(model, "net", None)
    return net if isinstance(net, ControlNet) else model
