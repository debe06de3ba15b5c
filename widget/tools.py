"""What the editor's tools do to a Rig, without a browser.

Each function takes a :class:`~falloff.engine.Rig`, a deformer key and a selection (bool mask)
and changes the deformer's regions through the Rig, so every tool is undoable, observable and
scriptable. The selection itself comes from :mod:`falloff.engine.selection`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from falloff.engine import selection as S

#: Where a selection goes: into the focal region, the falloff region, or out of both.
TARGETS = ("focal", "falloff", "erase")
#: Whether a selection is added to the target or subtracted from it.
MODES = ("add", "subtract")


def region_mask(rig: Any, key: Any, target: str) -> np.ndarray:
    """The target region of a deformer as a bool mask ("erase": focal and falloff together)."""
    d = rig[key]
    n = rig.mesh.n_vertices
    m = np.zeros(n, dtype=bool)
    if target in ("focal", "erase"):
        m[d.focal] = True
    if target in ("falloff", "erase"):
        m[d.falloff] = True
    return m


def apply_selection(rig: Any, key: Any, selection: Any, target: str = "focal", mode: str = "add") -> int:
    """Apply a tool's selection to a deformer's regions.

    - add to focal: the vertices join the focal region (and leave the falloff region);
    - add to falloff: they join the falloff region; focal vertices stay focal (focal wins an
      overlap), so a wide falloff stroke around a focal spot never eats the spot;
    - subtract from focal / falloff: they leave that region (the other one is kept);
    - erase (either mode): they leave both regions and become unaffected.

    Returns the number of vertices selected (nothing changes, and no undo step is made, for an
    empty selection).
    """
    if target not in TARGETS:
        raise ValueError(f"target must be one of {TARGETS}, got {target!r}")
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    idx = np.flatnonzero(np.asarray(selection, dtype=bool))
    if idx.size == 0:
        return 0
    if target == "erase":
        rig.paint_region(key, idx, "unaffected")
    elif mode == "add" and target == "focal":
        rig.paint_region(key, idx, "focal")
    elif mode == "add":
        rig.set_regions(key, falloff=np.union1d(rig[key].falloff, idx))
    else:
        current = getattr(rig[key], target)
        rig.set_regions(key, **{target: np.setdiff1d(current, idx)})
    return int(idx.size)


def _set_target(rig: Any, key: Any, target: str, mask: np.ndarray) -> None:
    d = rig[key]
    if target == "focal":
        rig.set_regions(key, focal=mask, falloff=np.setdiff1d(d.falloff, np.flatnonzero(mask)))
    elif target == "falloff":
        rig.set_regions(key, falloff=mask & ~_mask(rig, d.focal))
    else:  # erase: grow/shrink/invert the affected area (focal stays, falloff takes the rest)
        focal = _mask(rig, d.focal) & mask
        rig.set_regions(key, focal=focal, falloff=mask & ~focal)


def _mask(rig: Any, idx: np.ndarray) -> np.ndarray:
    m = np.zeros(rig.mesh.n_vertices, dtype=bool)
    m[idx] = True
    return m


def grow(rig: Any, key: Any, target: str = "focal", steps: int = 1) -> None:
    """Grow the target region by ``steps`` rings of neighbours."""
    _set_target(rig, key, target, S.grow(rig.mesh, region_mask(rig, key, target), steps))


def shrink(rig: Any, key: Any, target: str = "focal", steps: int = 1) -> None:
    """Shrink the target region by ``steps`` rings."""
    _set_target(rig, key, target, S.shrink(rig.mesh, region_mask(rig, key, target), steps))


def invert(rig: Any, key: Any, target: str = "focal") -> None:
    """Replace the target region by every vertex outside it."""
    _set_target(rig, key, target, S.invert(rig.mesh, region_mask(rig, key, target)))


def clear(rig: Any, key: Any, target: str = "focal") -> None:
    """Empty the target region ("erase": both regions)."""
    if target == "focal":
        rig.set_regions(key, focal=None)
    elif target == "falloff":
        rig.set_regions(key, falloff=None)
    else:
        rig.set_regions(key, focal=None, falloff=None)


def default_control(rig: Any, key: Any, kind: str | None) -> Any:
    """A starting control of ``kind`` for a deformer, placed at its focal region.

    "matrix": a joint pivoting at the focal centroid; "lattice": a 2x2x2 lattice around the
    focal and falloff regions; "curve": a short segment through the focal centroid along +Y;
    "surface": a small triangle patch at the focal centroid facing the camera (+Z); None: no control.
    """
    from falloff.engine import controls as C

    if kind in (None, "none"):
        return None
    d = rig[key]
    v = rig.mesh.vertices
    focal = d.focal if len(d.focal) else d.falloff
    center = v[focal].mean(axis=0) if len(focal) else (v.min(axis=0) + v.max(axis=0)) / 2
    size = float(rig.mesh.scale) * 0.1
    if kind == "matrix":
        return C.MatrixControl(pivot=center)
    if kind == "lattice":
        area = np.union1d(d.focal, d.falloff)
        pts = v[area] if len(area) >= 2 else v
        return C.LatticeControl.around(pts, shape=(2, 2, 2), margin=0.1)
    if kind == "curve":
        return C.CurveControl(np.array([center - [0, size, 0], center, center + [0, size, 0]]))
    if kind == "surface":
        tri = np.array([center + [-size, -size, 0], center + [size, -size, 0], center + [0, size, 0]])
        return C.SurfaceControl(tri, np.array([[0, 1, 2]]))
    raise ValueError(f"unknown control kind {kind!r}; use none, matrix, lattice, curve or surface")


def pose_control(control: Any, rest: Any, translate: Any, rotate: Any = (0.0, 0.0, 0.0)) -> Any:
    """``rest`` control moved by ``translate`` (and, for a joint, rotated by XYZ Euler degrees).

    Returns a new control; ``rest`` is not changed.
    """
    c = rest.copy()
    if getattr(c, "kind", None) == "matrix":
        rx, ry, rz = (float(a) for a in rotate)
        if rx:
            c.rotate(rx, (1.0, 0.0, 0.0))
        if ry:
            c.rotate(ry, (0.0, 1.0, 0.0))
        if rz:
            c.rotate(rz, (0.0, 0.0, 1.0))
    t = np.asarray(translate, dtype=np.float64)
    if np.any(t != 0):
        c.translate(t)
    return c
