"""Shared helpers for the benchmarks: meshes, timing, tables. No timing is ever asserted."""

from __future__ import annotations

import os
import platform
import time
import warnings
from collections.abc import Callable
from datetime import date
from pathlib import Path

import numpy as np

#: The repository's own copies of the real test meshes (credits in data/meshes/README.md).
MESHES = Path(__file__).resolve().parents[1] / "data" / "meshes"

# Icosphere subdivision levels and their vertex counts.
SPHERES = {4: 2562, 5: 10242, 6: 40962, 7: 163842, 8: 655362}


def sphere(level: int):
    """A unit icosphere as a falloff Mesh."""
    import trimesh
    from falloff.engine import Mesh

    s = trimesh.creation.icosphere(subdivisions=level)
    V = np.asarray(s.vertices, dtype=np.float64)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    return Mesh(V, np.asarray(s.faces, dtype=np.int64), name=f"sphere {len(V):,}")


def shared(name: str):
    """A mesh from data/meshes (warnings about its defects silenced)."""
    from falloff.engine import Mesh

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Mesh.load(MESHES / f"{name}.obj")


def timed(fn: Callable, repeat: int = 5) -> tuple[float, object]:
    """Median wall time in ms over ``repeat`` calls, and the last result."""
    ts, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return 1000 * float(np.median(ts)), out


def rel_error(d: np.ndarray, exact: np.ndarray) -> float:
    """Mean relative error over vertices with a finite, positive exact distance."""
    ok = np.isfinite(d) & np.isfinite(exact) & (exact > 1e-12) & (exact < 1e30)
    return float(np.mean(np.abs(d[ok] - exact[ok]) / exact[ok]))


def table(title: str, header: list[str], rows: list[list[object]]) -> str:
    """A GitHub-markdown table, printed and returned."""
    def fmt(x: object) -> str:
        if isinstance(x, float):
            if np.isnan(x):
                return "—"
            return f"{x:,.1f}" if abs(x) >= 10 else f"{x:.3g}"
        return str(x)

    lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(c) for c in r) + " |" for r in rows]
    text = "\n".join(lines) + "\n"
    print(text, flush=True)
    return text


def machine() -> str:
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, {date.today()}"


def before_mesh(mesh):
    """The same mesh with its surface front swapped for the one before issue 11
    (bench/fmm_before.py, kept verbatim), given the ``at`` query the edit path now asks of a
    front (answered from the old front's ``sparse``: the same settled distances, read at the
    targets)."""
    import fmm_before
    from falloff.engine import Mesh

    class Before(fmm_before.Marcher):
        def at(self, sources, targets, limit=np.inf, regions=None, blocked=-1):
            targets = np.asarray(targets, dtype=np.int64)
            idx, vals = self.sparse(sources, None, targets, limit, regions, blocked)
            out = np.full(mesh.n_vertices, np.inf)
            out[idx] = vals
            return out[targets]

    old = Mesh(mesh.vertices, mesh.faces, name=mesh.name)
    old.__dict__["marcher"] = Before(old.vertices, old.faces, old.vertex_faces)
    return old
