"""What the editor's tools do to a Rig: region edits, weight brushes, controls, picking helpers.

Each edit takes a :class:`~falloff.engine.rig.Rig`, a deformer key and a selection (bool mask or
indices) and changes the deformer through the Rig, so every tool is undoable, observable and
scriptable; the selection itself comes from :mod:`falloff.engine.selection`. An optional
:class:`~falloff.engine.symmetry.Mirror` makes every edit act at the mirror image too.

Weight brushes act on the patent's weight corrections (the Rig's offsets and overrides):

- ``"value"``: move the weight towards ``value`` by ``strength * falloff`` (an override);
- ``"add"``: add ``sign * value * strength * falloff`` (an offset; "subtract" is ``sign = -1``);
- ``"smooth"``: move the weight towards its neighbours' mean by ``strength * falloff`` (an override).

``falloff`` is the brush's soft profile: 1 at the centre, easing to 0 at the radius
(:func:`brush_profile`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from . import controls as C
from . import selection as S
from .distance import distance_field
from .errors import RegionError
from .mesh import import_open3d
from .selection import view_ray

if TYPE_CHECKING:
    from .mesh import Mesh
    from .symmetry import Mirror

#: Where a selection goes: into the focal region, the falloff region, or out of both.
TARGETS = ("focal", "falloff", "erase")
#: The region op: whether a selection is added to the target or subtracted from it (the editor's ``op``).
OPS = ("add", "subtract")
#: The weight brushes ("regions" paints the regions themselves).
WEIGHT_BRUSHES = ("value", "add", "smooth")
BRUSHES = ("regions", *WEIGHT_BRUSHES)


def _mask(n: int, idx: Any) -> np.ndarray:
    m = np.zeros(n, dtype=bool)
    m[np.asarray(idx, dtype=np.int64)] = True
    return m


def _sym(mask: np.ndarray, mirror: Mirror | None) -> np.ndarray:
    return mask if mirror is None else mirror.mirror_mask(mask)


# ---------------------------------------------------------------------------- regions
def region_mask(rig: Any, key: Any, target: str) -> np.ndarray:
    """The target region of a deformer as a (n,) bool mask ("erase": focal and falloff together)."""
    d = rig[key]
    m = np.zeros(rig.mesh.n_vertices, dtype=bool)
    if target in ("focal", "erase"):
        m[d.focal] = True
    if target in ("falloff", "erase"):
        m[d.falloff] = True
    return m


def apply_selection(
    rig: Any, key: Any, selection: Any, target: str = "focal", op: str = "add", mirror: Mirror | None = None
) -> int:
    """Apply a tool's selection ((n,) bool) to a deformer's regions.

    - add to focal: the vertices join the focal region (and leave the falloff region);
    - add to falloff: they join the falloff region; focal vertices stay focal (focal wins an
      overlap), so a wide falloff stroke around a focal spot never eats the spot;
    - subtract from focal / falloff: they leave that region (the other one is kept);
    - erase (either op): they leave both regions and become unaffected.

    With ``mirror`` the selection's mirror image is applied too. Returns the number of vertices
    selected (nothing changes, and no undo step is made, for an empty selection).
    """
    if target not in TARGETS:
        raise RegionError(f"target must be one of {', '.join(map(repr, TARGETS))}, got {target!r}")
    if op not in OPS:
        raise RegionError(f"op must be one of {', '.join(map(repr, OPS))}, got {op!r}")
    sel = _sym(np.asarray(selection, dtype=bool), mirror)
    idx = np.flatnonzero(sel)
    if idx.size == 0:
        return 0
    if target == "erase":
        rig.paint_region(key, idx, "unaffected")
    elif op == "add" and target == "focal":
        rig.paint_region(key, idx, "focal")
    elif op == "add":
        rig.set_regions(key, falloff=np.union1d(rig[key].falloff, idx))
    else:
        current = getattr(rig[key], target)
        rig.set_regions(key, **{target: np.setdiff1d(current, idx)})
    return int(idx.size)


def _set_target(rig: Any, key: Any, target: str, mask: np.ndarray) -> None:
    d = rig[key]
    n = rig.mesh.n_vertices
    if target == "focal":
        rig.set_regions(key, focal=mask, falloff=np.setdiff1d(d.falloff, np.flatnonzero(mask)))
    elif target == "falloff":
        rig.set_regions(key, falloff=mask & ~_mask(n, d.focal))
    else:  # erase: grow/shrink/invert the affected area (focal stays, falloff takes the rest)
        focal = _mask(n, d.focal) & mask
        rig.set_regions(key, focal=focal, falloff=mask & ~focal)


def grow(rig: Any, key: Any, target: str = "focal", steps: int = 1, mirror: Mirror | None = None) -> None:
    """Grow the target region by ``steps`` rings of neighbours (with ``mirror``: and its mirror image)."""
    new = S.grow(rig.mesh, region_mask(rig, key, target), steps)
    _set_target(rig, key, target, _sym(new, mirror))


def shrink(rig: Any, key: Any, target: str = "focal", steps: int = 1, mirror: Mirror | None = None) -> None:
    """Shrink the target region by ``steps`` rings (and the ring's mirror image)."""
    old = region_mask(rig, key, target)
    new = S.shrink(rig.mesh, old, steps)
    _set_target(rig, key, target, old & ~_sym(old & ~new, mirror))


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


# ---------------------------------------------------------------------------- weight brushes
def brush_profile(
    mesh: Mesh, point: Any, radius: float, *, face: int | None = None, softness: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """The vertices under a soft brush and how strongly it acts on each.

    The distance is measured over the surface from the hit point (as :func:`selection.brush`).
    The profile is 1 out to ``(1 - softness) * radius`` and then eases (smoothstep) to 0 at
    ``radius``; ``softness = 0`` is a hard brush.

    Returns
    -------
    indices : (k,) int64
    factor : (k,) float64 in (0, 1]
    """
    if not 0.0 <= float(softness) <= 1.0:
        raise RegionError(f"brush softness must lie in [0, 1], got {softness}")
    p = np.asarray(point, dtype=np.float64).reshape(3)
    r = float(radius)
    if face is not None:
        seeds = np.unique(mesh.faces[int(face)])
    else:
        seeds = np.array([int(mesh.kdtree.query(p)[1])])
    initial = np.linalg.norm(mesh.vertices[seeds] - p, axis=1)
    d = distance_field(mesh, seeds, "surface", initial=initial, limit=r) if r > 0 else None
    if d is None:
        idx = seeds[[int(np.argmin(initial))]]
        return idx.astype(np.int64), np.ones(1)
    idx = np.flatnonzero(d <= r)
    if not len(idx):  # the nearest vertex is always touched, as a region dab
        idx = seeds[[int(np.argmin(initial))]]
        return idx.astype(np.int64), np.ones(1)
    inner = (1.0 - float(softness)) * r
    t = np.clip((d[idx] - inner) / max(r - inner, 1e-300), 0.0, 1.0)
    factor = 1.0 - t * t * (3.0 - 2.0 * t)
    keep = factor > 0
    if not np.any(keep):
        keep[int(np.argmin(d[idx]))] = True
        factor[keep] = 1.0
    return idx[keep].astype(np.int64), factor[keep]


def _with_mirror(idx: np.ndarray, factor: np.ndarray, n: int, mirror: Mirror | None) -> tuple[np.ndarray, np.ndarray]:
    if mirror is None:
        return idx, factor
    f = np.zeros(n)
    f[idx] = factor
    mi, mv = mirror.mirror_values(idx, factor)
    np.maximum.at(f, mi, mv)  # where a dab meets its own mirror image (on the plane), the stronger wins
    out = np.flatnonzero(f > 0)
    return out, f[out]


def neighbour_mean(mesh: Mesh, w: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Mean of each vertex's neighbours' values, for ``indices`` ((k,) float64; isolated: own value)."""
    adj = mesh.adjacency.tocsr()
    sub = adj[indices]
    deg = np.asarray(sub.sum(axis=1)).reshape(-1).astype(np.float64)
    mean = np.asarray(sub @ w).reshape(-1) / np.maximum(deg, 1.0)
    return np.where(deg > 0, mean, w[indices])


def weight_dab(
    rig: Any,
    key: Any,
    brush: str,
    indices: Any,
    factor: Any,
    *,
    value: float = 1.0,
    strength: float = 0.5,
    sign: float = 1.0,
    mirror: Mirror | None = None,
) -> int:
    """Apply a weight brush to ``indices`` with per-vertex ``factor`` (the brush profile).

    ``brush`` is "value", "add" or "smooth" (see the module docstring). Returns the number of
    vertices changed.
    """
    if brush not in WEIGHT_BRUSHES:
        raise RegionError(f"weight brush must be one of {WEIGHT_BRUSHES}, got {brush!r}")
    if not 0.0 <= float(strength) <= 1.0:
        raise RegionError(f"brush strength must lie in [0, 1], got {strength}")
    if not 0.0 <= float(value) <= 1.0:
        raise RegionError(f"brush value must lie in [0, 1], got {value}")
    n = rig.mesh.n_vertices
    idx, f = _with_mirror(np.asarray(indices, np.int64), np.asarray(factor, np.float64), n, mirror)
    if not len(idx):
        return 0
    a = float(strength) * f
    if brush == "add":
        rig.add_weights(key, idx, float(sign) * float(value) * a)
        return len(idx)
    w = rig.deformer_weights(key)
    goal = np.full(len(idx), float(value)) if brush == "value" else neighbour_mean(rig.mesh, w, idx)
    rig.set_weights(key, idx, np.clip(w[idx] + (goal - w[idx]) * a, 0.0, 1.0))
    return len(idx)


def flood(
    rig: Any,
    key: Any,
    brush: str,
    target: str = "erase",
    *,
    value: float = 1.0,
    strength: float = 1.0,
    sign: float = 1.0,
    selection: Any = None,
) -> int:
    """A weight brush at full profile over a whole region: the target's ("erase": focal and falloff
    together) or ``selection`` ((n,) bool) when given. Returns the number of vertices changed."""
    mask = region_mask(rig, key, target) if selection is None else np.asarray(selection, dtype=bool)
    idx = np.flatnonzero(mask)
    return weight_dab(rig, key, brush, idx, np.ones(len(idx)), value=value, strength=strength, sign=sign)


def corrected_mask(deformer: Any, n: int) -> np.ndarray:
    """(n,) bool: vertices with a weight correction (an offset or an override)."""
    m = np.zeros(n, dtype=bool)
    m[deformer.offsets[0]] = True
    m[deformer.overrides[0]] = True
    return m


# ---------------------------------------------------------------------------- controls
def boundary_center(rig: Any, key: Any) -> np.ndarray:
    """Where a deformer's moving part joins the rest: the centroid of its focal boundary, (3,).

    The focal boundary is the focal vertices with a neighbour outside the focal region (a ring
    round a limb's joint). Without a focal region: the falloff region's centroid; without either,
    the mesh's bounding-box centre.
    """
    d = rig[key]
    mesh = rig.mesh
    v = mesh.vertices
    n = mesh.n_vertices
    if len(d.focal):
        focal = _mask(n, d.focal)
        rows, cols = mesh.neighbors_of(d.focal)
        ring = np.unique(rows[~focal[cols]])
        if len(ring):
            return v[ring].mean(axis=0)
        return v[d.focal].mean(axis=0)
    if len(d.falloff):
        return v[d.falloff].mean(axis=0)
    return (v.min(axis=0) + v.max(axis=0)) / 2


def default_control(rig: Any, key: Any, kind: str | None) -> Any:
    """A starting control of ``kind`` for a deformer, placed at its focal region.

    "matrix": a joint pivoting at the centre of the focal boundary (:func:`boundary_center`, where
    the moving part joins the rest, so a head turns on its neck); "lattice": a 2x2x2 lattice
    around the focal and falloff regions; "curve": a short segment through the focal centroid
    along +Y; "surface": a small triangle patch at the focal centroid facing +Z; None: no control.
    """
    if kind in (None, "none"):
        return None
    d = rig[key]
    v = rig.mesh.vertices
    focal = d.focal if len(d.focal) else d.falloff
    center = v[focal].mean(axis=0) if len(focal) else (v.min(axis=0) + v.max(axis=0)) / 2
    size = float(rig.mesh.scale) * 0.1
    if kind == "matrix":
        return C.MatrixControl(pivot=boundary_center(rig, key))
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


def euler_matrix(rotate: Any) -> np.ndarray:
    """3x3 rotation of XYZ Euler degrees applied X first, then Y, then Z: ``Rz @ Ry @ Rx``."""
    rx, ry, rz = (float(a) for a in rotate)
    return (
        C.rotation_matrix(rz, (0.0, 0.0, 1.0))
        @ C.rotation_matrix(ry, (0.0, 1.0, 0.0))
        @ C.rotation_matrix(rx, (1.0, 0.0, 0.0))
    )


def matrix_pose(matrix: Any) -> tuple[np.ndarray, np.ndarray]:
    """Translation (3,) and XYZ Euler degrees (3,) of a joint's 4x4 matrix (inverse of :func:`euler_matrix`).

    Scale or shear is not represented: the rotation is read from the matrix as it is.
    """
    m = np.asarray(matrix, dtype=np.float64)
    r = m[:3, :3]
    sy = -float(np.clip(r[2, 0], -1.0, 1.0))
    ry = np.degrees(np.arcsin(sy))
    if abs(sy) < 1.0 - 1e-12:
        rx = np.degrees(np.arctan2(r[2, 1], r[2, 2]))
        rz = np.degrees(np.arctan2(r[1, 0], r[0, 0]))
    else:  # gimbal lock: all of the remaining turn is put on X
        rx = np.degrees(np.arctan2(-r[1, 2], r[1, 1]))
        rz = 0.0
    return m[:3, 3].copy(), np.array([rx, ry, rz])


def control_offset(control: Any) -> np.ndarray:
    """How far a lattice, curve or surface control's points moved from rest on average, (3,)."""
    if isinstance(control, C.LatticeControl):
        return (control.points - control.rest_points()).reshape(-1, 3).mean(axis=0)
    if isinstance(control, C.CurveControl | C.SurfaceControl):
        rest = control.rest if isinstance(control, C.CurveControl) else control.vertices
        return (control.deformed - rest).mean(axis=0)
    if isinstance(control, C.MatrixControl):
        return control.matrix[:3, 3].copy()
    return np.zeros(3)


def control_pose(control: Any) -> tuple[np.ndarray, np.ndarray]:
    """A control's current pose as (translate (3,), XYZ Euler degrees (3,)): what pose sliders show."""
    if isinstance(control, C.MatrixControl):
        return matrix_pose(control.matrix)
    return control_offset(control), np.zeros(3)


def pose_control(rest: Any, translate: Any, rotate: Any = (0.0, 0.0, 0.0)) -> Any:
    """``rest`` control moved by ``translate`` (and, for a joint, rotated by XYZ Euler degrees).

    Parameters
    ----------
    rest : Control
        The control at rest; not changed.
    translate : (3,) float
        Offset in mesh units.
    rotate : (3,) float
        Degrees about X, then Y, then Z (a joint only; other controls ignore it).

    Returns
    -------
    Control
        A new control in the pose.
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


def posed(control: Any, translate: Any, rotate: Any = (0.0, 0.0, 0.0)) -> Any:
    """A copy of ``control`` set to an absolute pose (what :func:`control_pose` reads back).

    A joint gets ``matrix = [[euler_matrix(rotate), translate], [0, 1]]``; a lattice, curve or
    surface control is its rest shape moved by ``translate``.
    """
    c = control.copy()
    t = np.asarray(translate, dtype=np.float64).reshape(3)
    if isinstance(c, C.MatrixControl):
        m = np.eye(4)
        m[:3, :3] = euler_matrix(rotate)
        m[:3, 3] = t
        c.matrix = m
        return c
    c.reset()
    if np.any(t != 0):
        c.translate(t)
    return c


def rest_of(control: Any) -> Any:
    """A copy of ``control`` at rest (identity joint, undeformed lattice / curve / surface)."""
    c = control.copy()
    c.reset()
    return c


# ---------------------------------------------------------------------------- picking
def to_rest(rest: Mesh, shown: Any, face: int, point: Any) -> np.ndarray:
    """Map a point picked on a displayed (e.g. deformed) copy of the mesh back to the rest mesh.

    ``shown`` holds the displayed vertex positions ((n, 3), same faces as ``rest``); the point
    keeps its barycentric coordinates in triangle ``face``. Returns the rest point, (3,).
    """
    f = rest.faces[int(face)]
    a, b, c = np.asarray(shown, dtype=np.float64)[f]
    p = np.asarray(point, dtype=np.float64).reshape(3)
    v0, v1, v2 = b - a, c - a, p - a
    d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
    d20, d21 = v2 @ v0, v2 @ v1
    den = d00 * d11 - d01 * d01
    if den == 0:
        bary = np.array([1.0, 0.0, 0.0])
    else:
        y = (d11 * d20 - d01 * d21) / den
        z = (d00 * d21 - d01 * d20) / den
        bary = np.array([1.0 - y - z, y, z])
    return bary @ rest.vertices[f]


def ray_hits(mesh: Mesh, origin: Any, direction: Any, max_hits: int = 64) -> np.ndarray:
    """Distances along a ray to each surface crossing, sorted, (k,) float64 (open3d ray casting)."""
    return _ray_crossings(mesh, origin, direction, max_hits)[0]


def _ray_crossings(mesh: Mesh, origin: Any, direction: Any, max_hits: int) -> tuple[np.ndarray, np.ndarray]:
    o3d = import_open3d()
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    d = np.asarray(direction, dtype=np.float64).reshape(3)
    d = d / np.linalg.norm(d)
    scene = mesh.raycasting_scene
    eps = 1e-6 * float(mesh.scale or 1.0)
    ts: list[float] = []
    faces: list[int] = []
    start = 0.0
    for _ in range(max_hits):  # step past each hit and cast again: every crossing, front to back
        ray = np.r_[o + d * start, d][None, :].astype(np.float32)
        ans = scene.cast_rays(o3d.core.Tensor(ray))
        t = float(ans["t_hit"].numpy()[0])
        if not np.isfinite(t):
            break
        start += t
        ts.append(start)
        faces.append(int(ans["primitive_ids"].numpy()[0]))
        start += eps
    return np.asarray(ts), np.asarray(faces, dtype=np.int64)


def limb_hits(mesh: Mesh, vp: Any, ndc: Any) -> list[tuple[int, np.ndarray]]:
    """Where the view ray through ``ndc`` enters the surface and where it next crosses it:
    up to two ``(face, point)`` pairs, front first (none off the mesh)."""
    origin, direction = view_ray(vp, ndc)
    ts, faces = _ray_crossings(mesh, origin, direction, 2)
    return [(int(f), origin + direction * t) for t, f in zip(ts, faces, strict=True)]


def limb_center(mesh: Mesh, vp: Any, ndc: Any) -> np.ndarray | None:
    """The middle of the limb under a screen position: midpoint of the front hit and the next
    surface crossing behind it along the view ray (where the ray leaves the limb), as Maya's joint
    tool places a joint. An open surface with no crossing behind gives the front hit. None off the mesh.
    """
    hits = limb_hits(mesh, vp, ndc)
    if not hits:
        return None
    return 0.5 * (hits[0][1] + hits[-1][1])
