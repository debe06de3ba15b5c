"""The Rig's own costs (issue 15: the Rig delegates to history.py, weights.py and the project io).

    python bench/bench_rig.py           # ogre, 3 deformers
    python bench/bench_rig.py --smoke   # a small grid (CI)

Medians of repeated runs, in milliseconds (nothing here asserts a time):
- ``edit -> weights``: paint one focal vertex more (one undo step), then ``rig.weights()``;
- ``weights, cached``: ``rig.weights()`` with nothing changed (the cache lookups and the blend);
- ``undo + redo``: both steps, then ``rig.weights()`` (the states come from the cache);
- ``save`` and ``open``: the project file with every deformer's weights.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from falloff.engine import Deformer, Mesh, Rig

MESHES = Path(__file__).resolve().parents[1] / "data" / "meshes"


def _median_ms(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1000.0 * statistics.median(times)


def build(smoke: bool) -> Rig:
    """A rig with three deformers on ogre (or a 30 x 30 grid), along edges so the fronts are cheap."""
    if smoke:
        u, v = np.meshgrid(np.linspace(0, 1, 30), np.linspace(0, 1, 30))
        verts = np.c_[u.ravel(), v.ravel(), np.zeros(u.size)]
        q = (np.arange(29)[:, None] * 30 + np.arange(29)[None, :]).ravel()
        faces = np.r_[np.c_[q, q + 1, q + 31], np.c_[q, q + 31, q + 30]]
        mesh = Mesh(verts, faces, name="grid")
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mesh = Mesh.load(MESHES / "ogre.obj")
    x = mesh.vertices[:, 0]
    lo, hi = float(x.min()), float(x.max())
    rig = Rig(mesh)
    for j in range(3):
        a = lo + (hi - lo) * j / 3
        focal = np.flatnonzero((x >= a) & (x < a + (hi - lo) * 0.05))
        falloff = np.flatnonzero((x >= a + (hi - lo) * 0.05) & (x < a + (hi - lo) * 0.2))
        rig.add(Deformer(f"d{j}", focal=focal, falloff=falloff, metric="edges"))
    rig.weights()
    return rig


def run(smoke: bool = False) -> dict[str, float]:
    """The timings, in ms, keyed by row name."""
    rig = build(smoke)
    n = rig.mesh.n_vertices
    d = rig["d1"]
    extra = iter(np.setdiff1d(d.falloff, d.focal)[::-1].tolist())
    out = {}
    out["edit -> weights"] = _median_ms(lambda: (rig.paint_region("d1", [next(extra)], "focal"), rig.weights()), 15)
    out["weights, cached"] = _median_ms(rig.weights, 200)
    out["undo + redo"] = _median_ms(lambda: (rig.undo(), rig.redo(), rig.weights()), 15)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "r.falloff"
        out["save"] = _median_ms(lambda: rig.save(path, overwrite=True), 5)
        out["open"] = _median_ms(lambda: Rig.open(path).weights(), 5)
    out["n_vertices"] = n
    return out


def main(argv: list[str] | None = None) -> str:
    """Print the timings as JSON (``bench/run.py`` and bench/README.md read them)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--smoke", action="store_true")
    args = ap.parse_args(argv)
    text = json.dumps(run(args.smoke), indent=1)
    print(text)
    return text


if __name__ == "__main__":
    main()
