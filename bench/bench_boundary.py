"""A painted region's boundary as the source set: the "surface" front against "exact".

    python bench/bench_boundary.py spot,homer,stanford-bunny,ogre 1 2

Arguments: meshes (data/meshes), the fronts' ``Marcher(strips=...)`` values, regions per mesh.
Per region (a disc of 5-15% of the exact distance round a random vertex, seed 0): the field's
error beyond two mean edge lengths of the boundary, and the weights' (focal = the region,
falloff = the ring out to 2.5x its fraction, both fronts as Deformer.weights runs them) against
the same with the exact metric. bench/README.md, "Boundary sources against exact".
"""

from __future__ import annotations

import sys

import numpy as np
from common import shared
from falloff.engine import Mesh, distance_field
from falloff.engine.distance import distances_at
from falloff.engine.fmm import Marcher
from falloff.engine.regions import boundary_mask, painted_boundaries
from falloff.engine.weights import FOCAL, UNAFFECTED


def variant(mesh, strips):
    """The same mesh with its own surface front, ``Marcher(strips=strips)``."""
    m = Mesh(mesh.vertices, mesh.faces)
    m.__dict__["marcher"] = Marcher(m.vertices, m.faces, strips=strips)
    return m


def stats(f, ex, h):
    """Mean and max abs error in edge lengths; mean, p99, max relative % beyond 2h; most short %."""
    err = f - ex
    far = ex > 2 * h
    r = np.abs(err[far]) / ex[far]
    low = 100 * np.min(err / np.maximum(ex, 1e-12))
    return (np.mean(np.abs(err)) / h, np.max(np.abs(err)) / h, 100 * r.mean(), 100 * np.quantile(r, 0.99),
            100 * r.max(), low)


def main(names, variants, nreg):
    """Print the field and weights errors per mesh, region and front."""
    rng = np.random.default_rng(0)
    for name in names:
        mesh = shared(name)
        h = mesh.edge_lengths.mean()
        ms = {v: variant(mesh, v) for v in variants}
        for t in range(nreg):
            p = int(rng.integers(mesh.n_vertices))
            frac = rng.uniform(0.05, 0.15)
            dp = distance_field(mesh, [p], "exact")
            ok = np.isfinite(dp)
            inside = ok & (dp <= np.quantile(dp[ok], frac))
            src = np.flatnonzero(boundary_mask(mesh, inside, ~inside))
            ex = distance_field(mesh, src, "exact")
            fin = np.isfinite(ex)
            for v in variants:
                s = stats(distance_field(ms[v], src, "surface")[fin], ex[fin], h)
                print(f"{name} r{t} frac {frac:.2f} strips={v} field: abs/h mean {s[0]:.3f} max {s[1]:.2f}; "
                      f"rel>2h mean {s[2]:.2f}% p99 {s[3]:.2f}% max {s[4]:.2f}% minrel {s[5]:.3f}%", flush=True)
            fal = ok & (dp <= np.quantile(dp[ok], min(0.9, 2.5 * frac))) & ~inside
            focal = np.flatnonzero(inside)
            fo, fc_b, fo_b = painted_boundaries(mesh, focal, np.flatnonzero(fal))
            reg = (focal, fo)
            dfe = distances_at(mesh, fc_b, fo, "exact", regions=reg, blocked=FOCAL)
            doe = distances_at(mesh, fo_b, fo, "exact", regions=reg, blocked=UNAFFECTED)
            fe = np.isfinite(dfe) & np.isfinite(doe)
            w_exact = doe / (dfe + doe)
            for v in variants:
                df = distances_at(ms[v], fc_b, fo, "surface", regions=reg, blocked=FOCAL)
                do = distances_at(ms[v], fo_b, fo, "surface", regions=reg, blocked=UNAFFECTED)
                sf, so = stats(df[fe], dfe[fe], h), stats(do[fe], doe[fe], h)
                dw = np.abs(do / (df + do) - w_exact)[fe]
                print(f"   weights strips={v}: D_focal rel>2h mean {sf[2]:.2f}% p99 {sf[3]:.2f}%; D_falloff mean "
                      f"{so[2]:.2f}% p99 {so[3]:.2f}%; |dW| mean {100 * dw.mean():.3f}% p99 "
                      f"{100 * np.quantile(dw, 0.99):.2f}% max {100 * dw.max():.2f}%", flush=True)


if __name__ == "__main__":
    main(sys.argv[1].split(","), [int(x) for x in sys.argv[2].split(",")], int(sys.argv[3]) if len(sys.argv) > 3 else 2)
