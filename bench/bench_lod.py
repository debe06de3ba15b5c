"""The viewport's level of detail: its build time, and whether a closed mesh is drawn closed.

    python bench/bench_lod.py [--smoke]

For the 655k-vertex sphere (icosphere(8); --smoke: icosphere(5)) and a few closed meshes from
data/meshes at the editor's budget (250,000 faces) or a quarter of their faces: the median build
time over 5 runs, the drawn faces, the one-sided edges (holes) and the faces more than 60 degrees
off the model's normals at their corners (upright slivers). Nothing here is asserted;
tests/test_lod.py holds what must hold.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from falloff.engine.lod import level_of_detail  # noqa: E402

from bench.common import machine, shared, sphere, table, timed  # noqa: E402


def _one_sided(faces: np.ndarray) -> int:
    """Edges used by exactly one face."""
    e = np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, count = np.unique(e, axis=0, return_counts=True)
    return int(np.sum(count == 1))


def _upright(mesh, lod) -> int:
    """Drawn faces whose normal is more than 60 degrees off the model's normals at their corners."""
    tri = np.asarray(mesh.vertices)[lod.vertices][lod.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    vn = np.asarray(mesh.vertex_normals)[lod.vertices][lod.faces].sum(axis=1)
    cos = np.einsum("ij,ij->i", n, vn) / np.maximum(np.linalg.norm(n, axis=1) * np.linalg.norm(vn, axis=1), 1e-300)
    return int(np.sum(cos < 0.5))


def main(smoke: bool = False) -> str:
    meshes = [sphere(5 if smoke else 8)] + [shared(n) for n in ("spot", "homer", "fandisk")]
    rows = []
    for mesh in meshes:
        budget = 250_000 if mesh.n_faces > 250_000 else mesh.n_faces // 4
        _ = (mesh.vertex_normals, mesh.components, mesh.face_areas)  # caches a Mesh builds when it opens
        ms, lod = timed(lambda m=mesh, b=budget: level_of_detail(m, b))
        rows.append([mesh.name, f"{mesh.n_faces:,}", f"{budget:,}", ms, f"{len(lod.faces):,}",
                     _one_sided(lod.faces), _upright(mesh, lod)])
    return table(f"Level of detail ({machine()})",
                 ["mesh", "faces", "budget", "build ms", "drawn faces", "one-sided edges", "upright faces"], rows)


if __name__ == "__main__":
    main(smoke="--smoke" in sys.argv)
