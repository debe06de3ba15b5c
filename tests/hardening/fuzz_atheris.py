"""Coverage-guided fuzzing of Mesh.load and Rig.open with atheris (by hand; CI uses tests/hardening/test_fuzz.py).

Any exception other than a FalloffError is a finding: atheris stops and writes the input to
``crash-*``. Loaded meshes and rigs must also give finite weights in [0, 1].

Usage (atheris is optional: ``.venv/bin/pip install atheris``)::

    .venv/bin/python tests/hardening/fuzz_atheris.py mesh -atheris_runs=20000
    .venv/bin/python tests/hardening/fuzz_atheris.py project -atheris_runs=5000 -max_len=65536

The first argument picks the target; the rest go to libFuzzer (``-atheris_runs``, ``-max_len``,
a corpus folder, ...). Seed inputs are written to a temporary corpus folder on start.
"""

from __future__ import annotations

import logging
import os
import sys
import tempfile
import warnings

import atheris
import numpy as np

with atheris.instrument_imports(include=["falloff"], exclude=["falloff.engine.fmm"]):  # numba compiles fmm
    from falloff.engine import Deformer, FalloffError, Mesh, Rig

# run as a script: the repository root on the path, for the check the pytest fuzzer shares
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
from tests.hardening.corpus import open_checked  # noqa: E402

FORMATS = (".obj", ".ply", ".stl", ".off", ".glb")
WORK = tempfile.mkdtemp(prefix="falloff-atheris-")


def _grid() -> tuple[np.ndarray, np.ndarray]:
    xs, ys = np.meshgrid(np.arange(3.0), np.arange(3.0), indexing="ij")
    V = np.c_[xs.ravel(), ys.ravel(), 0.01 * np.arange(9)]
    F = [(a, a + 3, a + 4) for a in (0, 1, 3, 4)] + [(a, a + 4, a + 1) for a in (0, 1, 3, 4)]
    return V, np.array(F)


def _check(mesh: Mesh) -> None:
    for metric in ("space", "edges", "surface"):
        try:
            w = Deformer("d", focal=[0], falloff=range(1, min(mesh.n_vertices, 6)), metric=metric).weights(mesh)
        except FalloffError:
            continue
        if not (np.isfinite(w).all() and w.min() >= 0 and w.max() <= 1):
            raise AssertionError(f"bad weights from {metric}: {w}")


def mesh_target(data: bytes) -> None:
    """First byte picks the format; the rest is the file."""
    if not data:
        return
    path = os.path.join(WORK, "input" + FORMATS[data[0] % len(FORMATS)])
    with open(path, "wb") as f:
        f.write(data[1:])
    try:
        mesh = Mesh.load(path)
    except FalloffError:
        return
    _check(mesh)


def project_target(data: bytes) -> None:
    path = os.path.join(WORK, "input.falloff")
    with open(path, "wb") as f:
        f.write(data)
    rig = open_checked(path)
    if rig is not None:
        _check(rig.mesh)


def _seed(target: str) -> str:
    import trimesh

    corpus = os.path.join(WORK, "corpus")
    os.makedirs(corpus, exist_ok=True)
    V, F = _grid()
    if target == "mesh":
        tm = trimesh.Trimesh(V, F, process=False)
        for k, (ext, kw) in enumerate(
            [("obj", {}), ("ply", {"encoding": "ascii"}), ("ply", {}), ("stl", {}), ("off", {}), ("glb", {})]
        ):
            b = tm.export(file_type=ext, **kw)
            b = b.encode() if isinstance(b, str) else b
            prefix = bytes([FORMATS.index("." + ext)])
            with open(os.path.join(corpus, f"seed{k}"), "wb") as f:
                f.write(prefix + b)
    else:
        rig = Rig(Mesh(V, F))
        rig.add(Deformer("a", focal=[0], falloff=[1, 2, 3, 4]))
        rig.add(Deformer("b", focal=[8], falloff=[5, 6, 7], metric="space"))
        rig.save(os.path.join(corpus, "seed.falloff"))
    return corpus


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1] not in ("mesh", "project"):
        sys.exit(__doc__)
    target = sys.argv.pop(1)
    logging.disable(logging.CRITICAL)
    warnings.simplefilter("ignore")
    corpus = _seed(target)
    atheris.Setup([sys.argv[0], *sys.argv[1:], corpus], mesh_target if target == "mesh" else project_target)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
