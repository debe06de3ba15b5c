"""Mirror symmetry of a mesh: which vertex mirrors which, and a deformer copied to the other side.

A character modelled symmetric about a plane has, for (nearly) every vertex, a vertex at its mirror
image across that plane. :func:`mirror_map` finds it by closest point (a k-d tree query of the
reflected vertices) within a tolerance; vertices with no partner that close are reported, so an
asymmetric mesh is named as such instead of being painted wrongly. The plane is the one through
the centre of the mesh's bounding box, normal to the chosen axis.

>>> m = mirror_map(mesh, "x")
>>> m.index[i]          # the vertex mirroring vertex i, -1 where none is close enough
>>> m.mirror_mask(mask) # a selection together with its mirror image
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .controls import CurveControl, LatticeControl, MatrixControl, SurfaceControl
from .deformer import Deformer
from .errors import ControlError, SymmetryError

if TYPE_CHECKING:
    from .mesh import Mesh

AXES = {"x": 0, "y": 1, "z": 2}
#: Default matching tolerance, in median edge lengths: a mesh modelled symmetric but triangulated
#: differently on each side (homer) has its partners about half an edge away.
DEFAULT_TOLERANCE = 1.0
#: A mesh is called symmetric when at least this share of its vertices have a mirror partner.
SYMMETRIC_SHARE = 0.95


def axis_index(axis: str | int) -> int:
    """``"x"``, ``"y"``, ``"z"`` (or 0, 1, 2) -> 0, 1, 2; anything else raises :class:`SymmetryError`."""
    if isinstance(axis, str) and axis.lower() in AXES:
        return AXES[axis.lower()]
    if isinstance(axis, int | np.integer) and 0 <= int(axis) <= 2:
        return int(axis)
    raise SymmetryError(f"symmetry axis must be 'x', 'y' or 'z', got {axis!r}")


@dataclass(frozen=True)
class Mirror:
    """Vertex-to-vertex mirror correspondence of one mesh across one plane.

    Attributes
    ----------
    axis : int
        0, 1 or 2: the plane's normal is that coordinate axis.
    center : float
        The plane's position on that axis (the bounding-box centre).
    index : (n,) int64
        ``index[i]`` is the vertex closest to the mirror image of vertex ``i``, or -1 when none is
        within ``tolerance``. A vertex on the plane mirrors itself.
    distance : (n,) float64
        Distance from each vertex's mirror image to its closest vertex.
    tolerance : float
        The matching tolerance used, in mesh units.
    """

    axis: int
    center: float
    index: np.ndarray
    distance: np.ndarray
    tolerance: float

    @property
    def matched(self) -> np.ndarray:
        """(n,) bool: vertices with a mirror partner."""
        return self.index >= 0

    @property
    def share(self) -> float:
        """The share of vertices that have a mirror partner, in [0, 1]."""
        return float(np.mean(self.matched)) if len(self.index) else 1.0

    @property
    def symmetric(self) -> bool:
        """True when at least :data:`SYMMETRIC_SHARE` of the vertices have a partner."""
        return self.share >= SYMMETRIC_SHARE

    def describe(self) -> str:
        """One line for a status bar: how symmetric the mesh is."""
        name = "xyz"[self.axis]
        unmatched = int(np.sum(~self.matched))
        if unmatched == 0:
            return f"symmetric in {name}"
        return (
            f"{unmatched:,} of {len(self.index):,} vertices ({100 * (1 - self.share):.1f} %) have no mirror in "
            f"{name} within {self.tolerance:.3g}"
            + ("" if self.symmetric else ": the mesh is not symmetric, mirrored edits skip those vertices")
        )

    def reflect(self, points: Any) -> np.ndarray:
        """Points reflected across the plane, (k, 3) float64 (a (3,) point gives (3,))."""
        p = np.array(points, dtype=np.float64)
        p[..., self.axis] = 2.0 * self.center - p[..., self.axis]
        return p

    def mirror_indices(self, indices: Any) -> np.ndarray:
        """The partners of ``indices`` (those without one are left out), sorted unique int64."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        m = self.index[idx]
        return np.unique(m[m >= 0])

    def mirror_mask(self, mask: Any) -> np.ndarray:
        """``mask`` together with its mirror image, (n,) bool."""
        sel = np.asarray(mask, dtype=bool)
        out = sel.copy()
        src = np.flatnonzero(sel & self.matched)
        out[self.index[src]] = True
        return out

    def image_of_mask(self, mask: Any) -> np.ndarray:
        """Only the mirror image of ``mask``, (n,) bool."""
        sel = np.asarray(mask, dtype=bool)
        out = np.zeros_like(sel)
        src = np.flatnonzero(sel & self.matched)
        out[self.index[src]] = True
        return out

    def mirror_values(self, indices: Any, values: Any) -> tuple[np.ndarray, np.ndarray]:
        """Per-vertex values carried to the partners: ``(partner indices, values)``."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        vals = np.asarray(values, dtype=np.float64).reshape(-1)
        m = self.index[idx]
        keep = m >= 0
        return m[keep], vals[keep]


def mirror_map(mesh: Mesh, axis: str | int = "x", tolerance: float | None = None) -> Mirror:
    """Match every vertex with the vertex at its mirror image across the mesh's centre plane.

    Parameters
    ----------
    mesh : Mesh
    axis : "x", "y" or "z"
        The plane's normal.
    tolerance : float, optional
        Largest distance (mesh units) between a vertex's mirror image and its partner; default
        :data:`DEFAULT_TOLERANCE` times the median edge length.

    Returns
    -------
    Mirror
    """
    a = axis_index(axis)
    v = mesh.vertices
    if tolerance is None:
        tolerance = DEFAULT_TOLERANCE * (float(np.median(mesh.edge_lengths)) if mesh.n_faces else 0.0)
    tol = float(tolerance)
    if not (np.isfinite(tol) and tol >= 0):
        raise SymmetryError(f"the mirror tolerance must be a number >= 0, got {tolerance!r}")
    center = float(v[:, a].min() + v[:, a].max()) / 2.0 if len(v) else 0.0
    image = np.array(v, dtype=np.float64)
    image[:, a] = 2.0 * center - image[:, a]
    dist, nearest = mesh.kdtree.query(image)
    index = np.where(dist <= tol, nearest, -1).astype(np.int64)
    return Mirror(a, center, index, np.asarray(dist, dtype=np.float64), tol)


# ---------------------------------------------------------------------------- controls
def mirror_control(control: Any, mirror: Mirror) -> Any:
    """A control acting on the mirror side as ``control`` acts on its own side.

    For every point ``p``: ``new.deform(R(p)) == R(control.deform(p))`` with ``R`` the reflection.
    A joint's pivot is reflected and its matrix conjugated by the reflection (``S A S``, ``S t``);
    a lattice, curve or surface has its points reflected (a surface's triangles keep facing out).
    """
    if control is None:
        return None
    s = np.ones(3)
    s[mirror.axis] = -1.0
    if isinstance(control, MatrixControl):
        m = control.matrix
        out = np.eye(4)
        out[:3, :3] = (s[:, None] * m[:3, :3]) * s[None, :]
        out[:3, 3] = s * m[:3, 3]
        return MatrixControl(out, pivot=mirror.reflect(control.pivot))
    if isinstance(control, LatticeControl):
        lo, hi = mirror.reflect(control.lower), mirror.reflect(control.upper)
        lower, upper = np.minimum(lo, hi), np.maximum(lo, hi)
        pts = np.flip(mirror.reflect(control.points), axis=mirror.axis)
        return LatticeControl(lower, upper, control.shape, points=pts, outside=control.outside)
    if isinstance(control, CurveControl):
        return CurveControl(mirror.reflect(control.rest), mirror.reflect(control.deformed))
    if isinstance(control, SurfaceControl):
        faces = np.asarray(control.faces)[:, ::-1]
        return SurfaceControl(mirror.reflect(control.vertices), faces, mirror.reflect(control.deformed))
    raise ControlError(f"cannot mirror a control of kind {getattr(control, 'kind', type(control).__name__)!r}")


# ---------------------------------------------------------------------------- deformers
_SIDES = (("left", "right"), ("Left", "Right"), ("LEFT", "RIGHT"), ("_l", "_r"), ("_L", "_R"), ("l_", "r_"))


def mirrored_name(name: str, taken: Any = ()) -> str:
    """The name of a deformer's mirror copy: left <-> right (``_L`` <-> ``_R`` ...), else ``name_mirror``."""
    for a, b in _SIDES:
        for x, y in ((a, b), (b, a)):
            if x.startswith("_") and name.endswith(x):
                cand = name[: -len(x)] + y
            elif x.endswith("_") and name.startswith(x):
                cand = y + name[len(x) :]
            elif not x.startswith("_") and not x.endswith("_") and x in name:
                cand = name.replace(x, y)
            else:
                continue
            if cand not in taken:
                return cand
    cand, k = f"{name}_mirror", 2
    while cand in taken:
        cand, k = f"{name}_mirror{k}", k + 1
    return cand


def _mirror_region(idx: np.ndarray, mirror: Mirror, what: str, name: str) -> np.ndarray:
    idx = np.asarray(idx, dtype=np.int64)
    if not len(idx):
        return idx
    partners = mirror.index[idx]
    missing = int(np.sum(partners < 0))
    if missing > (1.0 - SYMMETRIC_SHARE) * len(idx):
        raise SymmetryError(
            f"{missing} of the {len(idx)} {what} vertices of {name!r} have no mirror vertex within "
            f"{mirror.tolerance:.3g}; the mesh is not symmetric there. Pass a larger tolerance "
            "(rig.mirror_deformer(..., tolerance=...)) or another axis"
        )
    return np.unique(partners[partners >= 0])


def _mirror_corrections(pair: tuple[np.ndarray, np.ndarray], mirror: Mirror) -> tuple[np.ndarray, np.ndarray]:
    idx, vals = pair
    m, v = mirror.mirror_values(idx, vals)
    order = np.argsort(m, kind="stable")
    m, v = m[order], v[order]
    first = np.r_[True, m[1:] != m[:-1]] if len(m) else np.zeros(0, bool)
    return m[first], v[first]


def mirror_deformer(deformer: Deformer, mirror: Mirror, name: str) -> Deformer:
    """A copy of ``deformer`` on the other side: regions, corrections, warp, limits, metric, control.

    Raises :class:`SymmetryError` when more than ``1 - SYMMETRIC_SHARE`` of a region's vertices
    have no mirror partner.
    """
    d = deformer
    out = Deformer(
        name,
        focal=_mirror_region(d.focal, mirror, "focal", d.name),
        falloff=_mirror_region(d.falloff, mirror, "falloff", d.name),
        metric=d.metric,
        warp=d.warp,
        max_weight=d.max_weight,
        min_weight=d.min_weight,
        control=mirror_control(d.control, mirror),
        position=None if d.position is None else mirror.reflect(d.position),
    )
    oi, ov = _mirror_corrections(d.offsets, mirror)
    if len(oi):
        out.set_offsets(oi, ov)
    ri, rv = _mirror_corrections(d.overrides, mirror)
    if len(ri):
        out.set_overrides(ri, rv)
    return out
