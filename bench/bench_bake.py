"""The bake at scale: ``python bench/bench_bake.py [--smoke] [--write]``.

1. Items per second over a batch of small projects: serial, local worker processes (the default,
   pool start included: nothing to start beforehand) and a Dask ``LocalCluster`` of two worker
   processes on loopback (started once, its start time reported apart).
2. One project as its mesh grows: regions painted on a 10,000-vertex proxy torus, transferred to
   dense tori of 100,000 and 1,000,000 vertices (same shape: every dense vertex lies on the smooth
   torus whose chords the proxy's faces are), with the time of each stage and of the whole
   ``bake()``; at the largest size also on the LocalCluster with one task per deformer.

``--smoke`` runs everything at a tiny size in a few seconds (CI). ``--write`` puts the tables in
bench/README.md between the ``bake results`` markers. No timing is asserted anywhere.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import machine, shared, table  # noqa: E402

BEGIN, END = "<!-- bake results -->", "<!-- end bake results -->"
FORMATS = "gltf,npz,maya"
REPEAT = 3


def torus(n: int, m: int | None = None, R: float = 1.0, r: float = 0.35):
    """A closed torus of ``n x m`` vertices (a Mesh): tube angle ``m`` steps, ring angle ``n``."""
    from falloff.engine import Mesh

    m = n if m is None else m
    u = np.linspace(0, 2 * np.pi, n, endpoint=False)
    v = np.linspace(0, 2 * np.pi, m, endpoint=False)
    U, V = np.meshgrid(u, v, indexing="ij")
    P = np.stack([(R + r * np.cos(V)) * np.cos(U), (R + r * np.cos(V)) * np.sin(U), r * np.sin(V)], -1)
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    a, b = i * m + j, ((i + 1) % n) * m + j
    c, d = ((i + 1) % n) * m + (j + 1) % m, i * m + (j + 1) % m
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return Mesh(P.reshape(-1, 3), F, name=f"torus{n * m}")


def torus_rig(mesh, k: int = 3):
    """``k`` deformers around the ring (surface metric), painted on ``mesh``."""
    from falloff.engine import Deformer, Rig

    ang = np.arctan2(mesh.vertices[:, 1], mesh.vertices[:, 0])
    defs = []
    for j in range(k):
        dist = np.abs(np.angle(np.exp(1j * (ang - 2 * np.pi * j / k))))
        defs.append(Deformer(f"ring{j}", focal=dist < 0.2, falloff=(dist >= 0.2) & (dist < 0.9), metric="surface"))
    return Rig(mesh, defs)


def library(folder: Path, meshes: list, count: int) -> list[str]:
    """``count`` projects cycling over ``meshes``, each with two or three deformers."""
    from falloff.engine import Deformer, Rig, distance_field

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(count):
        m = meshes[i % len(meshes)]
        d = distance_field(m, [(37 * i) % m.n_vertices], "surface")
        top = float(d[np.isfinite(d)].max())
        defs = [
            Deformer("a", focal=d < 0.1 * top, falloff=(d >= 0.1 * top) & (d < 0.5 * top)),
            Deformer("b", focal=d > 0.8 * top, falloff=(d > 0.4 * top) & (d <= 0.8 * top), metric="edges"),
        ]
        if i % 2:
            defs.append(Deformer("c", falloff=(d > 0.3 * top) & (d < 0.6 * top), metric="space"))
        p = folder / f"asset{i:02d}.falloff"
        Rig(m, defs).save(p)
        paths.append(str(p))
    return paths


def section_throughput(smoke: bool, tmp: Path, client, start: float) -> str:
    from falloff.engine import Mesh
    from falloff.engine.bake import bake

    if smoke:
        batches = [("torus 240 vertices", [torus(20, 12)], 4)]
    else:
        batches = [
            ("small: woody 694 / spot 2,930 vertices", [shared("woody"), Mesh.example("spot")], 16),
            (
                "medium: homer 6k, fandisk 6.5k, cheburashka 6.7k, bunny 36k vertices",
                [shared("homer"), shared("fandisk"), shared("cheburashka"), shared("stanford-bunny")],
                12,
            ),
        ]
    rows = []
    for b, (what, meshes, n) in enumerate(batches):
        paths = library(tmp / f"lib{b}", meshes, n)
        ways = (
            ("serial (this process)", {"runner": "serial"}),
            ("local processes (2 workers, pool start included)", {"runner": "processes", "workers": 2}),
            ("Dask LocalCluster (2 worker processes, started)", {"scheduler": client}),
        )
        times: dict[str, list[float]] = {label: [] for label, _ in ways}
        cli = (
            ("`falloff bake -j 1` (a new process: serial)", ["-j", "1"]),
            ("`falloff bake -j 2` (a new process: 2 local workers)", ["-j", "2"]),
        )
        if smoke:
            cli = ()  # tests/test_cli.py runs the command line
        times.update({label: [] for label, _ in cli})
        for _ in range(1 if smoke else REPEAT):  # interleaved, so a burst of load hits every way alike
            for label, kw in ways:
                out = tmp / f"out{b}-{label.split()[0]}"
                t = time.perf_counter()
                res = bake(paths, out, FORMATS, force=True, **kw)
                times[label].append(time.perf_counter() - t)
                assert all(r.status == "baked" for r in res), [r.error for r in res if r.error]
            for label, flags in cli:  # what a user waits for: interpreter, imports and pool start included
                cmd = [sys.executable, "-m", "falloff.engine.cli", "bake", *paths, "--out", str(tmp / f"cli{b}")]
                t = time.perf_counter()
                subprocess.run([*cmd, "-f", FORMATS, "--force", "-q", *flags], check=True, capture_output=True)
                times[label].append(time.perf_counter() - t)
        for label, ts in times.items():
            rows.append([what, label, n, min(ts), float(np.median(ts)), n / min(ts)])
    rows.append(["", f"(LocalCluster start: {start:.1f} s, not counted above)", "", *[float("nan")] * 3])
    return table(
        f"1. Items per second: batches of projects with 2-3 deformers each, formats {FORMATS} "
        f"(best and median of {1 if smoke else REPEAT} runs)",
        ["projects", "where", "items", "best s", "median s", "items / s (best)"],
        rows,
    )


def section_scale(smoke: bool, tmp: Path, client) -> str:
    import trimesh
    from falloff.engine.bake import bake

    proxy = torus(40, 25) if smoke else torus(100, 100)
    sizes = [(60, 40), (120, 80)] if smoke else [(316, 316), (1000, 1000)]
    proxy_rig = torus_rig(proxy)
    project = tmp / "ring.falloff"
    proxy_rig.save(project)
    rows = []
    largest = None
    for n, m in sizes:
        dense = torus(n, m)
        target = tmp / f"dense{n * m}" / "ring.ply"
        target.parent.mkdir()
        trimesh.Trimesh(dense.vertices, dense.faces, process=False).export(target)
        t = time.perf_counter()
        (res,) = bake([project], tmp / f"out{n * m}", FORMATS, target_mesh=target, runner="serial", force=True)
        total = time.perf_counter() - t
        assert res.status == "baked", res.error
        st = res.stages
        rest = total - sum(st[k] for k in ("load target", "transfer", "weights", "gltf", "npz", "maya"))
        rows.append(
            [f"{dense.n_vertices:,}", st["load target"], st["transfer"], st["weights"], st["gltf"], st["npz"],
             st["maya"], rest, total]
        )  # fmt: skip
        largest = (target, dense.n_vertices)
    text = table(
        f"2. One project as its mesh grows: 3 deformers painted on a {proxy.n_vertices:,}-vertex proxy torus, "
        "transferred to the dense torus (seconds)",
        ["dense vertices", "load mesh", "transfer", "weights", "glb", "npz", "maya xml", "rest", "whole bake()"],
        rows,
    )
    target, nv = largest
    split = []
    for label, sv in (("one task per project", None), ("one task per deformer", 1)):
        t = time.perf_counter()
        (res,) = bake(
            [project], tmp / f"dask{sv}", FORMATS, target_mesh=target, scheduler=client, split_vertices=sv, force=True
        )
        assert res.status == "baked", res.error
        split.append([label, f"{nv:,}", res.tasks, time.perf_counter() - t])
    text += "\n" + table(
        "2b. The largest mesh on a LocalCluster of 2 worker processes (seconds, whole bake)",
        ["Dask tasks", "dense vertices", "tasks", "seconds"],
        split,
    )
    return text


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--smoke", action="store_true", help="tiny sizes: checks that everything runs")
    ap.add_argument("--write", action="store_true", help="write the tables into bench/README.md")
    args = ap.parse_args(argv)
    from falloff.engine import distance_field

    distance_field(torus(10, 8), [0], "surface")  # numba cache warm-up
    from distributed import Client, LocalCluster

    tmp = Path(tempfile.mkdtemp(prefix="falloff-bench-bake-"))
    try:
        t = time.perf_counter()
        opts = {"n_workers": 2, "threads_per_worker": 1, "processes": True, "dashboard_address": None}
        with LocalCluster(host="127.0.0.1", **opts) as c, Client(c) as client:
            start = time.perf_counter() - t
            client.run(lambda: __import__("falloff.engine.rig"))  # import once, as on a live cluster
            out = f"Machine: {machine()}, load average {os.getloadavg()[0]:.1f} at the start\n\n"
            out += section_throughput(args.smoke, tmp, client, start)
            out += "\n" + section_scale(args.smoke, tmp, client)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if args.write and not args.smoke:
        readme = HERE / "README.md"
        body = readme.read_text() if readme.exists() else "# Benchmarks\n"
        block = f"{BEGIN}\n{out}{END}"
        start, end = body.find(BEGIN), body.find(END)
        if start >= 0 and end >= 0:
            body = body[:start] + block + body[end + len(END) :]
        else:
            body = body.rstrip("\n") + "\n\n## Bake\n\n" + block + "\n"
        readme.write_text(body)
    return out


if __name__ == "__main__":
    os.environ.setdefault("PYTHONWARNINGS", "ignore")
    main()
