"""The edit -> weights path of two checkouts, interleaved on the same machine (before/after).

    python bench/bench_edit.py --before /tmp/old            # old checkout's engine vs this one
    python bench/bench_edit.py --before /tmp/old --rounds 6 --cases ogre,s41k,s655k,whole655k

``--before`` (and ``--after``, default: this checkout) is a folder holding ``falloff/engine`` (for
example ``git worktree add /tmp/editbefore main`` exported as ``/tmp/old/falloff/{engine,widget}``
with an empty ``/tmp/old/falloff/__init__.py``). Each side runs in its own process, started once
(meshes and their precompute are built once per side); the rounds alternate between the two, so
both see the same load. Every round's weights of the two sides must agree to 1e-12 (asserted).
Nothing here asserts a time.

Cases (the rows of issue 5 and 11 in bench/README.md):

- ``ogre``: an ogre edit at 5% falloff (the falloff radius breathes by 1-2%, as bench_update.py);
- ``rig_ogre``: the same edits through ``Rig.set_regions`` and the Rig's weights lookup;
- ``s41k``, ``s655k``: ~3,000 falloff vertices on the 41k and the 655k sphere;
- ``whole655k``: a falloff region covering the 655k sphere (bench_update.py section 4);
- ``e41k``, ``e655k``: the sphere edits with the "edges" metric (Dijkstra: a cheap front, so
  what an edit costs besides its fronts shows).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

WORKER = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore")
sys.path.insert(0, sys.argv[1])
import numpy as np
from common import shared, sphere
from bench_update import ring_regions
import falloff.engine as fe
from falloff.engine import Deformer, Rig, Warp, distance_field

distance_field(sphere(3), [0], "surface")  # numba cache
meshes, cases = {}, {}

def mesh_of(name):
    if name not in meshes:
        meshes[name] = shared("ogre") if name == "ogre" else sphere(int(name))
    return meshes[name]

def setup(case):
    if case in ("ogre", "rig_ogre"):
        m = mesh_of("ogre")
        c = np.flatnonzero(m.components == np.argmax(m.component_sizes))
        seed, count = int(c[len(m.vertices) // 50]), int(0.05 * m.n_vertices)
    elif case in ("s41k", "s655k", "e41k", "e655k"):
        m, seed, count = mesh_of("6" if case.endswith("41k") else "8"), 0, 3000
    else:  # whole655k: as bench_update.py's probe, a cheap straight-line region
        m = mesh_of("8")
        d = np.linalg.norm(m.vertices - m.vertices[m.n_vertices // 3], axis=1)
        r = np.sort(d)[int(0.05 * len(d))]
        return m, d, r, 0.3, None
    d, r, focal, falloff = ring_regions(m, seed, count)
    return m, d, r, 0.3, None

def regions_of(case, d, r, k):
    grow = 1 + 0.01 * (1 + k % 2)
    if case == "whole655k":
        return d < 0.3 * r * grow, d >= 0.3 * r * grow
    return d < 0.3 * r, (d >= 0.3 * r) & (d < r * grow)

for line in sys.stdin:
    job = json.loads(line)
    case = job["case"]
    if case not in cases:
        cases[case] = setup(case)
    m, d, r, _, _ = cases[case]
    ts, out = [], None
    for k in range(job["edits"]):
        fc, fo = regions_of(case, d, r, k)
        if case == "rig_ogre":
            rig = cases.get("rig")
            if rig is None:
                rig = cases["rig"] = Rig(m)
                rig.add(Deformer("edit", focal=fc, falloff=fo, warp=Warp.cubic()))
                rig.deformer_weights("edit")
            rig._weights.prune([])  # the edits alternate two states: no cached weights to find
            t = time.perf_counter()
            rig.set_regions("edit", focal=fc, falloff=fo)
            w = rig._weights_of(rig._entry("edit").deformer)
            ts.append(time.perf_counter() - t)
        else:
            dfm = cases.get(("dfm", case))
            if dfm is None:
                metric = "edges" if case[0] == "e" else "surface"
                dfm = cases[("dfm", case)] = Deformer("edit", focal=fc, falloff=fo, warp=Warp.cubic(), metric=metric)
                dfm.weights(m)
            dfm.focal, dfm.falloff = fc, fo
            t = time.perf_counter()
            w = dfm.weights(m)
            ts.append(time.perf_counter() - t)
        if k == job["edits"] - 1:
            out = w
    np.save(job["save"], np.asarray(out))
    print(json.dumps({"ms": [1000 * t for t in ts], "engine": fe.__file__}), flush=True)
"""


class Side:
    """One checkout's worker process."""

    def __init__(self, name: str, path: str | None) -> None:
        env = dict(os.environ)
        if path:
            env["PYTHONPATH"] = path + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        self.name = name
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER, str(HERE)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, env=env)

    def run(self, case: str, edits: int, save: str) -> dict:
        assert self.proc.stdin and self.proc.stdout
        self.proc.stdin.write(json.dumps({"case": case, "edits": edits, "save": save}) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"{self.name} worker died")
        return json.loads(line)

    def close(self) -> None:
        assert self.proc.stdin
        self.proc.stdin.close()
        self.proc.wait()


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", required=True, help="folder holding falloff/engine of the old checkout")
    ap.add_argument("--after", default=None, help="the same for the new one (default: this checkout)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--edits", type=int, default=20, help="edits per round (whole655k: 2)")
    ap.add_argument("--cases", default="ogre,rig_ogre,s41k,s655k,whole655k")
    ap.add_argument("--tmp", default="/tmp/bench_edit")
    args = ap.parse_args(argv)
    Path(args.tmp).mkdir(parents=True, exist_ok=True)
    sides = [Side("before", args.before), Side("after", args.after)]
    cases = args.cases.split(",")
    res: dict[tuple[str, str], list[float]] = {}
    worst: dict[str, float] = {}
    loads = []
    for rnd in range(args.rounds + 1):  # round 0 warms up (meshes, precompute, numba caches)
        for case in cases:
            edits = 2 if case == "whole655k" else args.edits
            order = sides if rnd % 2 == 0 else sides[::-1]
            saved = {}
            for side in order:
                path = f"{args.tmp}/{side.name}_{case}.npy"
                out = side.run(case, edits, path)
                saved[side.name] = np.load(path)
                if rnd:
                    res.setdefault((case, side.name), []).append(float(np.median(out["ms"])))
            diff = float(np.max(np.abs(saved["before"] - saved["after"])))
            # a speed change must not change the weights (a correctness check, not a timing one)
            assert diff <= 1e-12, f"{case}: the weights differ by {diff:.3g} between before and after"
            worst[case] = max(worst.get(case, 0.0), diff)
        loads.append(os.getloadavg()[0])
        if rnd:
            print(f"round {rnd}: " + ", ".join(f"{c} {res[(c, 'before')][-1]:.2f}/{res[(c, 'after')][-1]:.2f}"
                                               for c in cases) + f" ms, load {loads[-1]:.2f}", flush=True)
    for side in sides:
        side.close()
    lines = [f"rounds {args.rounds}, load average (1 min) {min(loads):.2f}-{max(loads):.2f}", "",
             "| case | before median / best ms | after median / best ms | before/after | max abs diff |",
             "|---|---|---|---|---|"]
    for case in cases:
        b, a = res[(case, "before")], res[(case, "after")]
        lines.append(f"| {case} | {np.median(b):.2f} / {min(b):.2f} | {np.median(a):.2f} / {min(a):.2f} | "
                     f"{np.median(b) / np.median(a):.2f}x | {worst[case]:.1e} |")
    for small, big in (("s41k", "s655k"), ("e41k", "e655k")):
        if small in cases and big in cases:
            for side in ("before", "after"):
                r = np.median(res[(big, side)]) / np.median(res[(small, side)])
                lines.append(f"{big} / {small} ({side}): {r:.2f}x")
    text = "\n".join(lines)
    print(text, flush=True)
    return text


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"({time.perf_counter() - t0:.0f} s)")
