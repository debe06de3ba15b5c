"""Flat convex meshes: where "surface" is not yet the straight line (issue 11), over random source sets.

    python bench/bench_flat.py

On a plane the geodesic is the straight line, so "space" is the exact answer. For each mesh
(jittered Delaunay squares, squares with most faces obtuse) 12 random source sets, in turn 4-9
isolated points, a round painted region's boundary, and both: the vertices more than 1e-6
relative off the straight line ("long"), those below it ("short"), and the worst relative excess.
Nothing here is asserted; tests/test_fmm.py holds what is exact.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from falloff.engine import Mesh, distance_field

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.geometry import jittered_square, obtuse_flat, round_source_sets  # noqa: E402  (the repo root, above)


def main() -> str:
    meshes = [("94%-obtuse square, obtuse_flat(500, 1)", obtuse_flat(500, 1)),
              ("obtuse square, obtuse_flat(400, 3)", obtuse_flat(400, 3))]
    meshes += [(f"jittered square, seed {s}", jittered_square(0.05, 0.3, s)) for s in range(3)]
    lines = ["| mesh | vertices x sets | long | short | worst long % | worst set: % long |",
             "|---|---|---|---|---|---|"]
    for label, (V, F) in meshes:
        mesh = Mesh(V, F)
        long_ = short = 0
        worst = frac = 0.0
        for src in round_source_sets(V, mesh):
            s = distance_field(mesh, src, "surface")
            p = distance_field(mesh, src, "space")
            off = np.abs(s - p) > 1e-6 * p + 1e-12
            long_ += int(off.sum())
            short += int((s < p - 1e-7 * mesh.scale).sum())
            pos = p > 0
            worst = max(worst, float(np.max((s[pos] - p[pos]) / p[pos])))
            frac = max(frac, float(off.mean()))
        lines.append(f"| {label} | {len(V):,} x 12 | {long_} | {short} | {100 * worst:.1f} | {100 * frac:.1f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(main())
