"""Distances from a vertex set to the vertices of a mesh, by the patent's three estimation methods.

- ``"space"`` (through space): the straight-line distance to the nearest point of the source
  set, where the source set is a boundary *polyline*: its vertices and the mesh edges that join
  two of them (the patent's closest point "may be a computed point between two points of the
  model lying on the boundary"). KD-trees over vertices and segment midpoints, exact.
- ``"edges"`` (along edges): shortest path over mesh edges (Dijkstra).
- ``"surface"`` (across surface): geodesic distance over the faces, cutting through triangles
  (fast marching, :mod:`falloff.engine.fmm`).
- ``"exact"`` (across surface, exact): the exact shortest path over the faces, by window
  propagation (:mod:`falloff.engine.windows`); slower than the fast front, for baking and checking.

All three are multi-source, give +inf where a vertex cannot be reached (another connected
component), and can stop early: once given target vertices are settled, or past a distance limit.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial import cKDTree

from ._checks import as_indices
from .cvnet import points_of
from .errors import MetricError, RegionError

if TYPE_CHECKING:
    from .mesh import Mesh

#: The distance estimation methods, as the patent names them: through space, along edges, across
#: surface; and across surface measured exactly (window propagation, slower).
METRICS = ("space", "edges", "surface", "exact")

#: Names a user may type for each metric.
_ALIASES = {
    "space": "space",
    "through space": "space",
    "spatial": "space",
    "euclidean": "space",
    "edges": "edges",
    "along edges": "edges",
    "edge": "edges",
    "graph": "edges",
    "surface": "surface",
    "across surface": "surface",
    "geodesic": "surface",
    "exact": "exact",
    "exact surface": "exact",
    "exact geodesic": "exact",
    "across surface, exact": "exact",
    "across surface exact": "exact",
}


def metric_name(metric: Any, mesh: Mesh | None = None) -> str:
    """Return the canonical metric name, or raise :class:`MetricError` naming the choices."""
    key = metric.strip().lower() if isinstance(metric, str) else None
    if key not in _ALIASES:
        raise MetricError(
            f"unknown metric {metric!r}; choose 'space' (through space), 'edges' (along edges) "
            "'surface' (across surface) or 'exact' (across surface, exact and slower)"
        )
    name = _ALIASES[key]
    if mesh is not None and name != "space" and mesh.n_faces == 0:
        raise MetricError(
            f"{mesh.name} has no faces (a point cloud), so distances along edges or across the surface "
            "do not exist; use metric='space'"
        )
    return name


def as_source_indices(mesh: Mesh, sources: Any) -> np.ndarray:
    """Sorted unique int64 vertex indices from indices or a bool mask (validated)."""
    return as_indices(sources, mesh.n_vertices, "sources")


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p (..., 3) to segments a-b (..., 3), broadcasting."""
    ab = b - a
    denom = np.einsum("...i,...i->...", ab, ab)
    t = np.einsum("...i,...i->...", p - a, ab) / np.where(denom > 0, denom, 1.0)
    t = np.clip(np.where(denom > 0, t, 0.0), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def _edges_within(mesh: Mesh, idx: np.ndarray) -> np.ndarray:
    """(k, 2) mesh edges whose both ends are in ``idx``, found in O(degree of idx)."""
    rows, cols = mesh.neighbors_of(idx)
    inside = np.zeros(mesh.n_vertices, dtype=bool)
    inside[idx] = True
    keep = inside[cols] & (rows < cols)
    return np.stack([rows[keep], cols[keep]], axis=1)


def space_distance(mesh: Mesh, sources: np.ndarray, points: np.ndarray, segments: bool = True) -> np.ndarray:
    """Straight-line distance from ``points`` (k, 3) to the source vertices and, with ``segments``,
    to the mesh edges joining two source vertices (the boundary polyline). Exact."""
    V = mesh.vertices
    if len(sources) == 0:
        return np.full(len(points), np.inf)
    best, _ = cKDTree(V[sources]).query(points)
    if not segments or mesh.n_faces == 0:
        return best
    seg = _edges_within(mesh, np.asarray(sources, dtype=np.int64))
    if len(seg) == 0:
        return best
    A, B = V[seg[:, 0]], V[seg[:, 1]]
    mid = 0.5 * (A + B)
    half = 0.5 * float(np.linalg.norm(B - A, axis=1).max())
    tree = cKDTree(mid)
    k = min(16, len(seg))
    dm, im = tree.query(points, k=k)
    if k == 1:
        dm, im = dm[:, None], im[:, None]
    cand = _point_segment_distance(points[:, None, :], A[im], B[im]).min(axis=1)
    best = np.minimum(best, cand)
    if k < len(seg):
        # A segment closer than `best` has its midpoint within best + half of the point: the k
        # nearest midpoints are provably enough unless the k-th is nearer than that.
        unsure = np.flatnonzero(dm[:, -1] < best + half)
        for i in unsure:
            js = tree.query_ball_point(points[i], best[i] + half)
            if js:
                js = np.asarray(js)
                best[i] = min(best[i], _point_segment_distance(points[i], A[js], B[js]).min())
    return best


_POOL: ThreadPoolExecutor | None = None
# Below this many targets a front takes well under a millisecond: a second thread costs more than it saves.
_PARALLEL_TARGETS = 2000


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=2, thread_name_prefix="falloff-front")
    return _POOL


def distances_at(
    mesh: Mesh,
    sources: np.ndarray,
    targets: np.ndarray,
    metric: str,
    *,
    limit: float | None = None,
    regions: tuple[np.ndarray, np.ndarray] | None = None,
    blocked: int = -1,
) -> np.ndarray:
    """Distances from ``sources`` to each of ``targets`` only (the weights' hot path).

    For "edges" and "surface" the front stops once every target is settled, so the cost grows
    with the region, not the mesh. ``regions``/``blocked`` keep the front out of the interior
    of its own source region (see :meth:`falloff.engine.fmm.Marcher.sparse`).
    """
    plan = _plan(mesh, sources, targets, metric, limit, regions, blocked)
    if plan[0] is None:
        return plan[1]
    solver, query, live = plan
    return _place(solver.at(*query), live)


def _plan(mesh: Mesh, sources: Any, targets: Any, metric: str, limit: float | None = None,
          regions: tuple[np.ndarray, np.ndarray] | None = None, blocked: int = -1) -> tuple:
    """A :func:`distances_at` query made ready: (solver, (sources, live targets, limit, regions,
    blocked), live mask or None for all), or (None, the answer) where no front needs to run."""
    metric = metric_name(metric, mesh)
    targets = np.asarray(targets, dtype=np.int64)
    sources = np.asarray(sources, dtype=np.int64)
    lim = np.inf if limit is None else float(limit)
    if len(targets) == 0 or len(sources) == 0:
        return None, np.full(len(targets), np.inf)
    if metric == "space":
        d = space_distance(mesh, sources, mesh.vertices[targets])
        d[d > lim] = np.inf
        return None, d
    # Targets on components no source reaches stay +inf: leaving them out keeps the front from
    # sweeping the whole reachable mesh looking for them.
    labels = mesh.components
    reach = np.zeros(mesh.n_components, dtype=bool)
    reach[labels[sources]] = True
    live = reach[labels[targets]]
    if not live.any():
        return None, np.full(len(targets), np.inf)
    solver = _solver(mesh, metric)
    if live.all():
        return solver, (sources, targets, lim, regions, blocked), None
    return solver, (sources, targets[live], lim, regions, blocked), live


def _solver(mesh: Mesh, metric: str) -> Any:
    """The mesh's reusable front for a canonical marching metric ("edges", "surface", "exact")."""
    if metric == "exact":
        return mesh.window_marcher
    return mesh.marcher if metric == "surface" else mesh.edge_marcher


def _place(vals: np.ndarray, live: np.ndarray | None) -> np.ndarray:
    """The distances of the live targets placed among all (+inf for the others)."""
    if live is None:
        return vals
    out = np.full(len(live), np.inf)
    out[live] = vals
    return out


def run_distance_jobs(mesh: Mesh, jobs: list[dict[str, Any]]) -> list[np.ndarray]:
    """Run several :func:`distances_at` queries at once (the focal and the falloff front).

    Each job is a dict of :func:`distances_at` keyword arguments plus ``sources``, ``targets``,
    ``metric``. The fronts release the GIL, so two run in parallel on two cores; everything else
    (marking targets, reading the answers) stays in this thread (:meth:`Marcher.at_many`).
    """
    plans = [_plan(mesh, **job) for job in jobs]
    out: list[np.ndarray | None] = [p[1] if p[0] is None else None for p in plans]
    todo = [k for k, p in enumerate(plans) if p[0] is not None]
    # one solver for all (the mesh's front of one metric), and one that can run several queries
    solvers = {id(plans[k][0]) for k in todo}
    if len(todo) > 1 and len(solvers) == 1 and hasattr(plans[todo[0]][0], "at_many"):
        big = max(len(plans[k][1][1]) for k in todo) >= _PARALLEL_TARGETS
        vals = plans[todo[0]][0].at_many([plans[k][1] for k in todo], _pool() if big else None)
    else:
        vals = [plans[k][0].at(*plans[k][1]) for k in todo]
    for k, v in zip(todo, vals, strict=True):
        out[k] = _place(v, plans[k][2])
    return out  # type: ignore[return-value]


def distance_field(
    mesh: Mesh,
    sources: Any,
    metric: str = "surface",
    *,
    initial: Any = None,
    limit: float | None = None,
) -> np.ndarray:
    """Distance from a vertex set to every vertex of the mesh.

    Parameters
    ----------
    mesh : Mesh
    sources : (s,) int indices or (n,) bool mask
        The source vertices (for example a focal boundary).
    metric : {"space", "edges", "surface", "exact"}
        Through space, along edges, across the surface (fast marching), or across the surface
        exactly (window propagation: exact polyhedral geodesics, slower).
    initial : (s,) float, optional
        Start distance of each source (in the order of the sorted unique source indices), e.g. the
        distance from a brush's picked point to the corners of the face it hit.
    limit : float, optional
        Stop the front past this distance; vertices beyond it get +inf.

    Returns
    -------
    (n,) float64
        +inf where a vertex is unreachable (another connected component) or beyond ``limit``.
    """
    mesh = points_of(mesh)  # a parametric model: distances between its control points
    metric = metric_name(metric, mesh)
    src = as_source_indices(mesh, sources)
    lim = np.inf if limit is None else float(limit)
    d0 = None
    if initial is not None:
        d0 = np.asarray(initial, dtype=np.float64).ravel()
        if d0.shape != src.shape:
            raise RegionError(f"initial has {d0.size} values but there are {len(src)} sources")
        if not np.isfinite(d0).all() or (d0 < 0).any():
            raise RegionError("initial distances must be finite and non-negative")
    if len(src) == 0:
        return np.full(mesh.n_vertices, np.inf)
    if metric == "space":
        if d0 is None:
            d = space_distance(mesh, src, mesh.vertices)
        else:  # offsets per source: exact minimum over sources, in chunks
            d = np.full(mesh.n_vertices, np.inf)
            P = mesh.vertices[src]
            for lo in range(0, mesh.n_vertices, 4096):
                chunk = mesh.vertices[lo : lo + 4096]
                dd = np.linalg.norm(chunk[:, None, :] - P[None, :, :], axis=2) + d0[None, :]
                d[lo : lo + 4096] = dd.min(axis=1)
        d[d > lim] = np.inf
        return d
    return _solver(mesh, metric).field(src, d0, lim)
