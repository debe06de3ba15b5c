"""The exact surface front (engine/windows.py) beside pygeodesic and the fast-marching front, in one run.

    python bench/bench_windows.py           # homer, spot, cheburashka, fandisk, ogre
    python bench/bench_windows.py --smoke   # spot only, one edit round

Sections:
1. One field from a point source: our exact windows vs pygeodesic's exact (Kirsanov's MMP; time,
   largest relative difference) vs the current front (``Mesh.marcher``; time, error against exact).
   Both exact solvers are built once before timing; medians of 3.
2. The ogre edit of bench/bench_update.py (~5% falloff region, 20 edits, median): the current
   front vs the exact one swapped in as ``mesh.marcher``, interleaved (best of 3 medians each),
   and potpourri3d's prefactored heat method doing both fields.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from bench_update import edit_to_weights, ring_regions
from common import machine, shared, table, timed

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))


def section_field(names) -> str:
    import pygeodesic.geodesic as geodesic
    from falloff.engine.windows import WindowMarcher

    rows = []
    for name in names:
        mesh = shared(name)
        big = np.flatnonzero(mesh.components == np.argmax(mesh.component_sizes))
        src = np.array([big[len(big) // 3]])
        part = np.flatnonzero(mesh.components == mesh.components[src[0]]).astype(np.int32)
        exact_solver = WindowMarcher(mesh.vertices, mesh.faces)
        exact_solver.field(src)  # compile / warm
        ours_ms, ours = timed(lambda s=exact_solver, v=src: s.field(v), 3)
        pyg = geodesic.PyGeodesicAlgorithmExact(mesh.vertices, mesh.faces)
        src32 = src.astype(np.int32)
        pyg_ms, (ref, _) = timed(lambda g=pyg, v=src32, p=part: g.geodesicDistances(v, p), 3)
        mesh.marcher.field(src)
        fmm_ms, fmm = timed(lambda s=mesh.marcher, v=src: s.field(v), 3)
        # pygeodesic leaves some vertices of ogre's part unreached (inf or huge) where the
        # exact windows reach them across a non-manifold edge: compared where both are finite
        ok = np.isfinite(ref) & (ref > 1e-12) & (ref < 1e30) & np.isfinite(ours[part])
        diff = np.abs(ours[part][ok] - ref[ok]) / ref[ok]
        err = np.abs(fmm[part][ok] - ref[ok]) / ref[ok]
        rows.append([f"{name} ({mesh.n_vertices:,})", ours_ms, pyg_ms, float(diff.max()), int((~ok).sum()) - 1,
                     fmm_ms, 100 * float(err.mean()), 100 * float(err.max())])
    return table("1. One field from a point source (ms; relative difference/error against pygeodesic exact)",
                 ["mesh", "exact windows ms", "pygeodesic exact ms", "max rel diff", "not compared",
                  "current front ms", "front mean err %", "front max err %"], rows)


def section_edit(smoke: bool) -> str:
    import potpourri3d as pp3d
    from falloff.engine import Mesh
    from falloff.engine.windows import WindowMarcher

    mesh = shared("spot" if smoke else "ogre")
    seed = int(np.flatnonzero(mesh.components == np.argmax(mesh.component_sizes))[len(mesh.vertices) // 50])
    rings = ring_regions(mesh, seed, int(0.05 * mesh.n_vertices))
    exact = Mesh(mesh.vertices, mesh.faces, name=mesh.name)
    exact.__dict__["marcher"] = WindowMarcher(exact.vertices, exact.faces)
    edits = 4 if smoke else 20
    front = windows = np.inf
    n_fo = 0
    for _ in range(1 if smoke else 3):
        ms, n_fo, dfm, *_ = edit_to_weights(mesh, seed, 0, edits, rings=rings)
        front = min(front, ms)
        windows = min(windows, edit_to_weights(exact, seed, 0, edits, rings=rings)[0])
    ev = dfm.evaluate(mesh)
    fc_b, fo_b = np.flatnonzero(ev.regions.focal_boundary), np.flatnonzero(ev.regions.falloff_boundary)
    heat = pp3d.MeshHeatMethodDistanceSolver(np.asarray(mesh.vertices), np.asarray(mesh.faces))
    heat.compute_distance(0)
    heat_ms, _ = timed(lambda: (heat.compute_distance_multisource(fc_b), heat.compute_distance_multisource(fo_b)), 5)
    rows = [["current front (Mesh.marcher)", front, 1.0, heat_ms / front],
            ["exact windows as Mesh.marcher", windows, windows / front, heat_ms / windows],
            ["potpourri3d heat, prefactored: both fields", heat_ms, heat_ms / front, 1.0]]
    return table(f"2. Edit -> weights, {mesh.name} ({mesh.n_vertices:,} vertices), falloff {n_fo:,} vertices, "
                 f"median of {edits} edits, best of the interleaved rounds",
                 ["method", "median ms per edit", "x the current front", "heat is x slower"], rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true")
    args = ap.parse_args()
    print(machine())
    names = ["spot"] if args.smoke else ["homer", "spot", "cheburashka", "fandisk", "ogre"]
    section_field(names)
    section_edit(args.smoke)


if __name__ == "__main__":
    main()
