"""The former bombs and hangs of issue 14, measured: time and peak memory of each refusal.

Run by hand from the repository root: ``.venv/bin/python bench/bench_hostile.py``. The files are
built by ``tests/hardening/corpus.py`` (the tests' own corpus); peak memory is this process's
maximum resident set (``ru_maxrss``), which only grows, printed after each case against the
baseline of importing falloff and opening a sound project.
"""

from __future__ import annotations

import os
import resource
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from falloff.engine import Deformer, Mesh, Rig, export  # noqa: E402
from falloff.engine.bake import expand_projects, probe_scheduler  # noqa: E402
from falloff.engine.errors import FalloffError  # noqa: E402

from tests.hardening import corpus as C  # noqa: E402


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def timed(call) -> tuple[str, float]:
    t = time.perf_counter()
    try:
        call()
        what = "accepted"
    except FalloffError as exc:
        what = type(exc).__name__
    return what, time.perf_counter() - t


def main() -> None:
    warnings.simplefilter("ignore")
    d = Path(tempfile.mkdtemp())
    Rig.open(C.base_project(d))
    print(f"baseline (falloff imported, a sound project opened): {rss_mb():.0f} MB peak")
    cases = []
    for sub, build in (("g", C.generated_vertices), ("u", C.unkeyed_deformers)):
        (d / sub).mkdir()
        cases.append((f"SQL: {build.__name__}", build(d / sub), Rig.open))
    cases += [
        ("npz declaring (4e8, 2)", C.npz_bomb(d), export.read_weights),
        ("JSON n_vertices 10**13", C.json_bomb(d), export.read_weights),
        ("Maya shape size 1e8", C.maya_bomb(d), export.read_weights),
        ("ASCII PLY declaring 1e9", C.ply_bomb(d), Mesh.load),
        ("FIFO as a project", C.fifo(d, "p.falloff"), Rig.open),
    ]
    print(f"{'case':28s} {'bytes':>8s}  {'result':18s} {'ms':>8s}  peak MB")
    for name, p, f in cases:
        size = os.path.getsize(p) if p.is_file() else 0
        what, s = timed(lambda f=f, p=p: f(p))
        print(f"{name:28s} {size:>8d}  {what:18s} {1000 * s:8.1f}  {rss_mb():.0f}")
    for kind in ("silent", "http", "junk"):
        with C.peer(kind) as address:
            what, s = timed(lambda a=address: probe_scheduler(a, 1.0))
        print(f"{'peer ' + kind + ' (timeout 1 s)':28s} {'':>8s}  {what:18s} {1000 * s:8.1f}")
    (d / "loops").mkdir()
    tree = C.symlink_loop_tree(d / "loops", 3)
    t = time.perf_counter()
    n = len(expand_projects([str(tree / "**" / "*.falloff")])[0])
    print(f"{'glob with 3 symlink loops':28s} {'':>8s}  {f'{n} item(s)':18s} {1000 * (time.perf_counter() - t):8.1f}")
    v, f, _, _ = C.grid(3, 3)
    t = time.perf_counter()
    rig = Rig(Mesh(v, f), [Deformer(f"d{k}") for k in range(3000)])
    print(f"{'3,000 deformers coloured':28s} {'':>8s}  {f'{len(set(rig.colors))} distinct':18s} "
          f"{1000 * (time.perf_counter() - t):8.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
