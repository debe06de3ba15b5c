"""``warmup.py``: one call compiles every numba kernel that weighing uses.

A child interpreter (so nothing is compiled yet) runs :func:`warm`, lists the compiled
signatures of every numba kernel in the engine, then weighs deformers of every metric and every
kind of region on another mesh: no kernel may compile anything new.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import importlib, json, pkgutil, sys
import numpy as np
from numba.core.registry import CPUDispatcher
import falloff.engine as engine
from falloff.engine import Deformer, Mesh, Rig
from falloff.engine.distance import METRICS
from falloff.engine.warmup import main
from tests.geometry import grid

def signatures():
    out = {}
    for info in pkgutil.walk_packages(engine.__path__, "falloff.engine."):
        mod = importlib.import_module(info.name)
        for name, f in vars(mod).items():
            if isinstance(f, CPUDispatcher) and f.__module__ == mod.__name__:
                out[f"{mod.__name__}.{name}"] = sorted(map(str, f.signatures))
    return out

rc = main()
before = signatures()
v, f, col, row = grid(12, 9, width=1.3, height=0.8)
mesh = Mesh(v, f)
n = mesh.n_vertices
deformers = []
for metric in METRICS:
    deformers += [
        Deformer("both" + metric, focal=col >= 10, falloff=(col > 2) & (col < 10), metric=metric),
        Deformer("nofocal" + metric, falloff=col > 4, metric=metric),
        Deformer("nounaffected" + metric, focal=row == 0, falloff=row > 0, metric=metric),
        Deformer("neither" + metric, falloff=np.ones(n, bool), metric=metric, position=(0.2, 0.7, 0.0)),
    ]
Rig(mesh, deformers).weights()
print(json.dumps({"rc": rc, "before": before, "after": signatures()}))
"""


def test_warm_compiles_every_kernel_weighing_uses():
    done = subprocess.run(
        [sys.executable, "-c", CHILD], cwd=ROOT, capture_output=True, text=True, timeout=600, check=False
    )
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["rc"] == 0 and "numba kernels ready in" in done.stderr
    assert any(out["before"].values()), "warm() compiled no kernel at all"
    new = {k: v for k, v in out["after"].items() if v != out["before"].get(k)}
    assert not new, f"compiled after warm(): {new}"
