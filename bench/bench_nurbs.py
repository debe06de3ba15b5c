"""Which evaluator for NURBS surfaces: scipy's B-spline basis (ours), geomdl, rhino3dm's PointAt.

Same rational bicubic surface (20 x 20 control points, non-uniform knots, random weights), the
same parameters, one process, one run. Prints seconds per evaluation of a 100 x 100 parameter
grid (the display tessellation of a 12-span surface at 8 quads per span is about this) and of
200 scattered points, and the largest deviation from rhino3dm (OpenNURBS, Rhino's own code).

    .venv/bin/python bench/bench_nurbs.py [--smoke]
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rhino3dm
from falloff.engine import NurbsSurface
from geomdl import NURBS


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main(smoke: bool = False) -> None:
    rng = np.random.default_rng(0)
    n = 8 if smoke else 20
    grid = 20 if smoke else 100
    P = rng.normal(size=(n, n, 3))
    w = rng.uniform(0.5, 2.0, (n, n))
    inner = np.sort(rng.uniform(0, 1, n - 4))
    knots = np.r_[0, 0, 0, 0, inner, 1, 1, 1, 1]
    srf = NurbsSurface(P, (3, 3), (knots, knots), w)

    g = NURBS.Surface()
    g.degree_u = g.degree_v = 3
    g.set_ctrlpts([[*(P[i, j] * w[i, j]), w[i, j]] for i in range(n) for j in range(n)], n, n)
    g.knotvector_u = g.knotvector_v = list(knots)

    r = rhino3dm.NurbsSurface.Create(3, True, 4, 4, n, n)
    for i in range(n):
        for j in range(n):
            x, y, z = P[i, j] * w[i, j]
            r.Points[i, j] = rhino3dm.Point4d(x, y, z, w[i, j])
    for k, t in enumerate(knots[1:-1]):
        r.KnotsU[k] = r.KnotsV[k] = t

    us = np.linspace(0, 1, grid)
    U, V = np.meshgrid(us, us, indexing="ij")
    pairs = list(zip(U.ravel().tolist(), V.ravel().tolist(), strict=True))
    scattered = rng.uniform(0, 1, (200, 2))

    def rhino_points(params):
        return np.array([[p.X, p.Y, p.Z] for p in (r.PointAt(a, b) for a, b in params)])

    ref = rhino_points(pairs)
    rows = []
    rep = 1 if smoke else 3
    ours_grid = srf.evaluate_grid(us, us).reshape(-1, 3)
    ours_scat = srf.evaluate(U.ravel(), V.ravel())
    rows.append(("scipy basis (falloff), grid", _best(lambda: srf.evaluate_grid(us, us), rep),
                 np.abs(ours_grid - ref).max()))
    rows.append(("scipy basis (falloff), scattered", _best(lambda: srf.evaluate(U.ravel(), V.ravel()), rep),
                 np.abs(ours_scat - ref).max()))
    geo = np.array(g.evaluate_list(pairs))
    rows.append(("geomdl evaluate_list", _best(lambda: g.evaluate_list(pairs), 1), np.abs(geo - ref).max()))
    rows.append(("rhino3dm PointAt loop", _best(lambda: rhino_points(pairs), rep), 0.0))
    print(f"## NURBS evaluation\n\n{n}x{n} rational bicubic, {grid}x{grid} = {grid * grid} points")
    print("| evaluator | seconds | max deviation from rhino3dm |\n|---|---|---|")
    for name, sec, dev in rows:
        print(f"| {name} | {sec:.4f} | {dev:.1e} |")
    sc = [tuple(p) for p in scattered.tolist()]
    t_ours = _best(lambda: srf.evaluate(scattered[:, 0], scattered[:, 1]), rep)
    t_geo = _best(lambda: g.evaluate_list(sc), 1)
    t_rh = _best(lambda: rhino_points(sc), rep)
    print(f"200 scattered points: scipy {t_ours * 1e3:.2f} ms, geomdl {t_geo * 1e3:.1f} ms, "
          f"rhino3dm {t_rh * 1e3:.2f} ms")


if __name__ == "__main__":
    main("--smoke" in sys.argv)
