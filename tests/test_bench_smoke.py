"""The benchmarks run end to end at a tiny size (CI smoke run). No time is asserted here:
speed is judged by the ratios the full benchmark prints (bench/README.md)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_benchmarks_run_at_a_small_size():
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "run.py"), "--smoke"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    for heading in ("One field from a cap boundary", "1. Edit -> weights", "1b. Accuracy",
                    "2. The same", "3-5. Opening a mesh", "NURBS evaluation"):
        assert heading in out.stdout
    for peer in ("potpourri3d heat", "libigl heat", "scipy Dijkstra", "pygeodesic exact", "geomdl evaluate_list",
                 "rhino3dm PointAt"):
        assert peer in out.stdout
