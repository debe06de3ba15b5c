"""One distance field from a cap boundary, falloff vs peers, at several mesh sizes.

Prints, per mesh: precompute and query time of each method, the query's ratio to falloff's
"surface" query, and the mean relative error from a point source against the exact distance
(great circles on spheres, pygeodesic's exact MMP on real meshes).

    python bench/bench_distance.py            # spheres 41k, 164k, 655k and ogre
    python bench/bench_distance.py --smoke    # tiny meshes, seconds (CI)
    python bench/bench_distance.py --full     # also the slow peers at 655k (minutes)
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import machine, rel_error, shared, sphere, table, timed


def cap_boundary(mesh, seed: int, frac: float = 0.1) -> np.ndarray:
    """Boundary vertices of the geodesic cap holding ``frac`` of the mesh around ``seed``."""
    from falloff.engine import distance_field
    from falloff.engine.regions import _boundary_of

    d = distance_field(mesh, [seed], "edges")
    cap = d <= np.quantile(d[np.isfinite(d)], frac)
    return _boundary_of(mesh, np.flatnonzero(cap), ~cap)


def exact_from(mesh, seed: int, is_sphere: bool) -> np.ndarray | None:
    if is_sphere:
        V = mesh.vertices
        return np.arccos(np.clip(V @ V[seed], -1, 1))
    if mesh.n_vertices > 70_000:
        return None
    import pygeodesic.geodesic as geodesic

    solver = geodesic.PyGeodesicAlgorithmExact(mesh.vertices, mesh.faces)
    # Targets on the seed's own part only: pygeodesic overflows an int32 on unreachable vertices.
    part = np.flatnonzero(mesh.components == mesh.components[seed]).astype(np.int32)
    exact = np.full(mesh.n_vertices, np.inf)
    exact[part], _ = solver.geodesicDistances(np.array([seed], dtype=np.int32), part)
    return exact


def run_mesh(mesh, is_sphere: bool, full: bool) -> list[list[object]]:
    import igl
    import potpourri3d as pp3d
    import scipy.sparse.csgraph as csgraph
    from falloff.engine import Mesh, distance_field

    n = mesh.n_vertices
    V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    seed = 0 if is_sphere else int(np.flatnonzero(mesh.components == np.argmax(mesh.component_sizes))[0])
    b = cap_boundary(mesh, seed)
    exact = exact_from(mesh, seed, is_sphere)
    rows = []

    def add(name, pre_ms, query_ms, point_field):
        err = np.nan
        if exact is not None and point_field is not None:
            err = rel_error(np.asarray(point_field).ravel(), exact)
        rows.append([name, pre_ms, query_ms, err])

    # falloff: precompute = building the Mesh's caches that a query needs
    t = time.perf_counter()
    fresh = Mesh(V, F)
    _ = fresh.marcher
    pre = 1000 * (time.perf_counter() - t)
    q, _ = timed(lambda: distance_field(fresh, b, "surface"))
    add("falloff surface (fast marching, source tracking)", pre, q, distance_field(fresh, [seed], "surface"))
    if n <= 200_000 or full:  # the exact metric: seconds a field at 655k
        t = time.perf_counter()
        _ = fresh.window_marcher
        pre = 1000 * (time.perf_counter() - t)
        q, _ = timed(lambda: distance_field(fresh, b, "exact"), repeat=3)
        add("falloff exact (window propagation)", pre, q, distance_field(fresh, [seed], "exact"))
    t = time.perf_counter()
    _ = fresh.edge_marcher
    pre = 1000 * (time.perf_counter() - t)
    q, _ = timed(lambda: distance_field(fresh, b, "edges"))
    add("falloff edges (Dijkstra)", pre, q, distance_field(fresh, [seed], "edges"))
    g = fresh.graph
    q, _ = timed(lambda: csgraph.dijkstra(g, indices=b, min_only=True))
    add("scipy Dijkstra (edges)", 0.0, q, csgraph.dijkstra(g, indices=seed))
    t = time.perf_counter()
    try:
        fm = pp3d.MeshFastMarchingDistanceSolver(V, F)
        pre = 1000 * (time.perf_counter() - t)
        q, _ = timed(lambda: fm.compute_distance([[(int(v), [])] for v in b]), repeat=3)
        add("potpourri3d fast marching", pre, q, fm.compute_distance([[(seed, [])]]))
    except RuntimeError as exc:  # it refuses non-manifold meshes (ogre): say so in the table
        add(f"potpourri3d fast marching: fails ({exc})", np.nan, np.nan, None)
    if n <= 200_000 or full:
        t = time.perf_counter()
        hs = pp3d.MeshHeatMethodDistanceSolver(V, F)
        hs.compute_distance(seed)
        pre = 1000 * (time.perf_counter() - t)
        q, _ = timed(lambda: hs.compute_distance_multisource(b), repeat=3)
        add("potpourri3d heat (robust)", pre, q, hs.compute_distance(seed))
        data = igl.HeatGeodesicsData()
        t = time.perf_counter()
        igl.heat_geodesics_precompute(V, F, data)
        pre = 1000 * (time.perf_counter() - t)
        q, _ = timed(lambda: igl.heat_geodesics_solve(data, b.astype(np.int64)), repeat=3)
        add("libigl heat", pre, q, igl.heat_geodesics_solve(data, np.array([seed], dtype=np.int64)))
    else:
        add("potpourri3d heat (robust)", np.nan, np.nan, None)
        add("libigl heat", np.nan, np.nan, None)
    if n <= 70_000 or (full and n <= 170_000):
        import pygeodesic.geodesic as geodesic

        t = time.perf_counter()
        ex = geodesic.PyGeodesicAlgorithmExact(V, F)
        pre = 1000 * (time.perf_counter() - t)
        part = np.flatnonzero(mesh.components == mesh.components[seed]).astype(np.int32)
        q, _ = timed(lambda: ex.geodesicDistances(np.array([seed], dtype=np.int32), part), repeat=1)
        add("pygeodesic exact (MMP), point source", pre, q, exact)
    ours = rows[0][2]
    return [[name, pre, query, query / ours if query == query else np.nan, 100 * err] for name, pre, query, err in rows]


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--full", action="store_true")
    args = ap.parse_args(argv)
    levels = [4] if args.smoke else [6, 7, 8]
    out = f"Machine: {machine()}\n\n"
    sphere(3)  # warm numba's cached machine code so the first row is not charged for it
    from falloff.engine import distance_field

    distance_field(sphere(3), [0], "surface")
    distance_field(sphere(3), [0], "edges")
    for level in levels:
        m = sphere(level)
        rows = run_mesh(m, True, args.full)
        out += table(f"One field from a cap boundary: {m.name} vertices",
                     ["method", "precompute ms", "query ms", "query / falloff", "mean error % (point source)"], rows)
    if not args.smoke:
        m = shared("ogre")
        rows = run_mesh(m, False, args.full)
        out += table(f"One field from a cap boundary: ogre.obj ({m.n_vertices:,} vertices, 44 parts)",
                     ["method", "precompute ms", "query ms", "query / falloff", "mean error % (point source)"], rows)
    return out


if __name__ == "__main__":
    main()
