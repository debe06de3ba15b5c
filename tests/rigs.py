"""Rigs several test files build: one that touches every field a project file saves, and the check
that two rigs are the same to the bit.

Plain functions, so a child interpreter (``from tests.rigs import every_field_rig``) builds the
same rig as the test that started it.
"""

from __future__ import annotations

import json

import numpy as np
from falloff.engine import Deformer, Mesh, Rig, Warp
from falloff.engine.controls import Control, CurveControl, LatticeControl, MatrixControl, SurfaceControl

from .geometry import LINE, QUAD_F, QUAD_V, grid


def every_field_rig(version: int = 1) -> Rig:
    """A 9 x 7 grid rig touching every saved field: the four kinds of control, bspline and custom
    warps, limits, offsets and overrides, a colour, a hidden and a locked deformer, anchor blend.

    ``version`` changes the first deformer's name and the second's regions (two distinct saves).
    """
    v, f, col, _ = grid(9, 7, width=1.0, height=0.75)
    mesh = Mesh(v, f, name="sheet")
    left = Deformer(
        f"left{version}",
        focal=np.flatnonzero(col == 0),
        falloff=np.flatnonzero((col > 0) & (col < 5)),
        metric="edges",
        warp=Warp.bspline(),
        max_weight=0.9,
        min_weight=0.05,
        control=MatrixControl(pivot=(0.0, 0.375, 0.0)).rotate(20.0, (0, 0, 1)).translate((0.1, 0.2, 0.3)),
    )
    right = Deformer(
        "right",
        focal=np.flatnonzero(col == 8 - version),
        falloff=np.flatnonzero((col > 3) & (col < 8 - version)),
        metric="space",
        warp=Warp.custom([[0, 0], [0.3, 0.6], [1, 1]]),
        control=LatticeControl((-0.1, -0.1, -0.1), (1.1, 0.9, 0.1), (3, 2, 2)).move_point((2, 1, 1), (0, 0, 0.2)),
    )
    right.set_offsets([3, 4], [0.1, -0.2])
    right.set_overrides([10], [0.123456789012345678])
    wire = Deformer(
        "wire",
        focal=[31],
        falloff=[22, 23, 30, 32, 39, 40],
        metric="surface",
        control=CurveControl([[0, 0, 0], [1, 0.5, 0]], [[0, 0, 1], [1, 0.5, 0]]),
    )
    patch = Deformer(
        "patch",
        falloff=np.arange(63),
        position=(0.5, 0.3, 0.0),
        control=SurfaceControl([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]),
    )
    rig = Rig(mesh, [left, right, wire, patch], blend="anchor")
    rig.set_color("wire", "#123ABC")
    rig.set_hidden("patch")
    rig.set_locked("right")
    return rig


def assert_same_rig(a: Rig, b: Rig) -> None:
    """Assert two rigs hold the same mesh, deformers, display state, weights and pose, bit for bit."""
    assert a.mesh.vertices.tobytes() == b.mesh.vertices.tobytes()
    assert a.mesh.faces.tobytes() == b.mesh.faces.tobytes()
    assert a.mesh.name == b.mesh.name
    assert (a.names, a.colors, a.hidden, a.locked, a.blend) == (b.names, b.colors, b.hidden, b.locked, b.blend)
    for da, db in zip(a.deformers, b.deformers, strict=True):
        assert json.dumps(da.to_dict()) == json.dumps(db.to_dict())
        assert da.control == db.control
        assert da.fingerprint() == db.fingerprint()
    assert a.weights().tobytes() == b.weights().tobytes()
    assert a.deform().tobytes() == b.deform().tobytes()


def sheet_rig() -> Rig:
    """An 11 x 6 grid (2 x 1, named "sheet") with three overlapping edge-metric deformers, anchor blend:
    "left" (pivot (0.2, 0.5, 0)), "right" (pivot (1.8, 0.5, 0)) and "mid" (position (1, 0.5, 0))."""
    v, f, col, _ = grid(11, 6, width=2.0, height=1.0)
    mesh = Mesh(v, f, name="sheet")
    left = Deformer(
        "left",
        focal=np.flatnonzero(col <= 1),
        falloff=np.flatnonzero((col > 1) & (col < 7)),
        metric="edges",
        control=MatrixControl(pivot=(0.2, 0.5, 0.0)),
    )
    right = Deformer(
        "right",
        focal=np.flatnonzero(col >= 9),
        falloff=np.flatnonzero((col > 4) & (col < 9)),
        metric="edges",
        control=MatrixControl(pivot=(1.8, 0.5, 0.0)),
    )
    mid = Deformer(
        "mid",
        focal=np.flatnonzero(col == 5),
        falloff=np.flatnonzero((col >= 3) & (col <= 7)),
        metric="edges",
        position=(1.0, 0.5, 0.0),
    )
    return Rig(mesh, [left, right, mid], blend="anchor")


def every_control() -> list[Control]:
    """One control of each kind, each moved off its rest pose: matrix, lattice, curve, surface."""
    deformed = LINE.copy()
    deformed[2] += 1.0
    return [
        MatrixControl(pivot=(1, 2, 3)).rotate(12.5, (0, 1, 0)).translate((0.1, 0, 0)),
        LatticeControl((0, 0, 0), (1, 2, 3), (3, 2, 4)).move_point((1, 1, 2), (0.1, 0.2, 0.3)),
        CurveControl(LINE, deformed),
        SurfaceControl(QUAD_V, QUAD_F, QUAD_V + [0, 0, 0.5]),
    ]


def two_sided_grid_rig(n: int, blend_mode: str, lock: bool) -> Rig:
    """An n x n unit grid ("gridN") with a posed edge-metric "left" deformer (column 0 focal) and a
    surface-metric "right" one (column n - 1 focal), blended by ``blend_mode``; "left" locked if ``lock``."""
    v, f, col, _ = grid(n, n)
    m = Mesh(v, f, name=f"grid{n}")
    left = Deformer(
        "left",
        focal=col == 0,
        falloff=(col > 0) & (col < n // 2),
        metric="edges",
        control=MatrixControl(pivot=(0.0, 0.5, 0.0)).translate((0.0, 0.0, 0.2)),
    )
    right = Deformer("right", focal=col == n - 1, falloff=(col < n - 1) & (col > n // 3), metric="surface")
    rig = Rig(m, [left, right], blend=blend_mode)
    if lock:
        rig.set_locked("left")
    return rig


def sheet13() -> Mesh:
    """A flat 1.2 x 1.2 sheet of 13 x 13 vertices (0.1 apart) named "sheet"."""
    v, f, _, _ = grid(13, 13, width=1.2, height=1.2)
    return Mesh(v, f, name="sheet")


def x_column(mesh: Mesh, x: float, tol: float = 1e-9) -> np.ndarray:
    """Indices of the vertices at ``x`` (one column of a grid)."""
    return np.flatnonzero(np.abs(mesh.vertices[:, 0] - x) < tol)


def x_band(mesh: Mesh, lo: float, hi: float) -> np.ndarray:
    """Indices of the vertices strictly between ``x = lo`` and ``x = hi``."""
    x = mesh.vertices[:, 0]
    return np.flatnonzero((x > lo + 1e-9) & (x < hi - 1e-9))


def left_deformer(mesh: Mesh) -> Deformer:
    """On :func:`sheet13`: focal the column x = 0, falloff 0 < x < 0.6 (unaffected beyond), edges metric."""
    return Deformer("left", focal=x_column(mesh, 0.0), falloff=x_band(mesh, 0.0, 0.6), metric="edges")


def right_deformer(mesh: Mesh) -> Deformer:
    """On :func:`sheet13`: focal the column x = 1.2, falloff 0.4 < x < 1.2, edges metric."""
    return Deformer("right", focal=x_column(mesh, 1.2), falloff=x_band(mesh, 0.4, 1.2), metric="edges")


def left_right_rig(mesh: Mesh) -> Rig:
    """A rig of :func:`left_deformer` and :func:`right_deformer`, overlapping in 0.4 < x < 0.6."""
    return Rig(mesh, [left_deformer(mesh), right_deformer(mesh)])
