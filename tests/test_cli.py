"""The ``falloff`` command: ``falloff bake`` (exit codes, summary, progress, Dask) and ``falloff demo``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from falloff.engine import Deformer, Mesh, Rig, export
from falloff.engine.cli import main

from .geometry import grid

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).parent / "falloff"


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("lib")
    for n in (9, 12, 15):
        v, f, col, _ = grid(n, n)
        left = Deformer("left", focal=col == 0, falloff=col < n // 2, metric="edges")
        rig = Rig(Mesh(v, f, name=f"sheet{n}"), [left])
        rig.save(folder / f"sheet{n}.falloff")
    return folder


def test_bake_writes_outputs_and_a_summary(library, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["bake", str(library / "*.falloff"), "--out", str(out), "--format", "gltf,npz,maya", "-j", "2"])
    cap = capsys.readouterr()
    assert rc == 0
    assert sorted(p.name for p in out.iterdir() if p.name != ".falloff-manifests") == sorted(
        f"sheet{n}.{e}" for n in (9, 12, 15) for e in ("glb", "npz", "xml")
    )
    assert sorted(p.name for p in (out / ".falloff-manifests").iterdir()) == [
        f"sheet{n}.bake.json" for n in (12, 15, 9)
    ]
    assert "3 items: 3 baked, 0 current (skipped), 0 failed" in cap.out
    assert "remaining 0" in cap.err and "done 3" in cap.err  # the progress bar
    w, names = export.read_npz(out / "sheet9.npz")
    assert names == ["left"] and w.shape == (81, 1)
    # Rerun: nothing to do; --force: everything again.
    assert main(["bake", str(library / "*.falloff"), "--out", str(out), "-q"]) == 0
    assert "0 baked, 3 current" in capsys.readouterr().out
    assert main(["bake", str(library / "*.falloff"), "--out", str(out), "-q", "--force", "-j", "1"]) == 0
    assert "3 baked" in capsys.readouterr().out


def test_a_failed_item_sets_the_exit_code(library, tmp_path, capsys):
    bad = tmp_path / "broken.falloff"
    bad.write_bytes(b"SQLite format 3\x00" + b"\x00" * 50)
    rc = main(["bake", str(library / "sheet9.falloff"), str(bad), "--out", str(tmp_path / "o"), "-q", "-f", "npz"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "1 baked" in out and "1 failed" in out and f"{bad}: ProjectFileError" in out
    assert (tmp_path / "o" / "sheet9.npz").exists()


def test_usage_errors_exit_2(library, tmp_path, capsys):
    assert main(["bake", str(library / "sheet9.falloff"), "--out", str(tmp_path), "--format", "fbx"]) == 2
    assert "unknown bake format 'fbx'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["bake", "x.falloff"])  # --out is required
    assert e.value.code == 2
    with pytest.raises(SystemExit):
        main(["bake", "x.falloff", "--out", str(tmp_path), "--workers", "0"])


def test_target_mesh_option(library, tmp_path, capsys):
    v, f, _, _ = grid(30, 30)
    target = tmp_path / "dense.ply"
    trimesh.Trimesh(v, f, process=False).export(target)
    rc = main(["bake", str(library / "sheet9.falloff"), "--out", str(tmp_path / "o"), "-q", "-f", "npz",
               "--target-mesh", str(target)])  # fmt: skip
    assert rc == 0, capsys.readouterr().out
    w, _ = export.read_npz(tmp_path / "o" / "sheet9.npz")
    assert w.shape == (900, 1)
    # Proxy sheet9 (x = k/8): focal x = 0, falloff up to x = 0.375. The falloff mask's 0.5 level falls
    # half-way to the next column, x = 0.4375; "normalize" makes a lone deformer's non-zero weights 1.
    x = v[:, 0]
    assert np.all(w[x < 0.4375, 0] == 1.0) and np.all(w[x > 0.4375, 0] == 0.0)


def test_scheduler_option_and_setting(library, tmp_path, capsys, monkeypatch):
    import distributed  # in the test extra: never skipped
    with distributed.LocalCluster(
        n_workers=1, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None
    ) as c:
        args = ["bake", str(library / "*.falloff"), "--out", str(tmp_path / "a"), "-q", "-f", "npz"]
        assert main([*args, "--scheduler", c.scheduler_address]) == 0
        assert "3 baked" in capsys.readouterr().out
        monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", c.scheduler_address)
        args[3] = str(tmp_path / "b")
        assert main(args) == 0
        assert "3 baked" in capsys.readouterr().out
    for n in (9, 12, 15):
        assert (tmp_path / "a" / f"sheet{n}.npz").read_bytes() == (tmp_path / "b" / f"sheet{n}.npz").read_bytes()
    # --local ignores the setting (the scheduler is gone: it would fail otherwise).
    args[3] = str(tmp_path / "c")
    assert main([*args, "--local"]) == 0


def test_console_script_and_demo(library, tmp_path):
    assert SCRIPT.exists(), "the falloff console script is not installed (pip install -e .)"
    bad = tmp_path / "empty.falloff"
    bad.write_bytes(b"")
    r = subprocess.run([str(SCRIPT), "bake", str(bad), "--out", str(tmp_path / "o"), "-q"], capture_output=True,
                       text=True, timeout=120)  # fmt: skip
    assert r.returncode == 1 and "empty.falloff is empty" in r.stdout
    r = subprocess.run([str(SCRIPT), "demo"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "surface" in r.stdout and "cubic warp" in r.stdout


def test_bake_benchmark_smoke():
    """bench/bench_bake.py --smoke runs end to end (no time is asserted)."""
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_bake.py"), "--smoke"], capture_output=True,
                       text=True, timeout=600, env=env)  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    for heading in ("1. Items per second", "2. One project as its mesh grows", "2b. The largest mesh"):
        assert heading in r.stdout


def test_bake_modules_import_lightly():
    """Dask and open3d load only when a scheduler or a transfer is used; nothing from Jupyter ever."""
    code = (
        "import sys, falloff.engine.bake, falloff.engine.cli, falloff.engine.transfer; "
        "print(sorted(m for m in ('dask', 'distributed', 'open3d', 'ipywidgets', 'pythreejs') if m in sys.modules))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"
