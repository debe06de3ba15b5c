"""Focal, falloff and unaffected regions, their boundaries, and inference of missing regions.

Definitions (DESIGN.md, after the patent's FIGS. 3-5):

- the **unaffected** region is every vertex that is neither focal nor falloff; where a vertex is
  marked both focal and falloff, **focal wins**;
- the **focal boundary** is the focal vertices with a non-focal neighbour; the **falloff
  boundary** is the unaffected vertices with a falloff neighbour. D_focal is measured to the
  first, D_falloff to the second, so W is 1 on the focal side and 0 on the unaffected side.

Missing regions are inferred per connected component of the mesh (a character is often many
parts), with the deformer's own metric:

- no focal region: the falloff vertices farthest from the falloff boundary stand in for the
  focal boundary (claim 11);
- no unaffected region: the falloff vertices farthest from the focal region stand in for the
  falloff boundary (claim 13);
- neither: the vertex closest to the deformer's control position stands in for the focal
  boundary, and the falloff vertices farthest from it for the falloff boundary (claim 12).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ._checks import as_indices, as_mask
from .cvnet import points_of
from .distance import distance_field
from .errors import RegionError

if TYPE_CHECKING:
    from .mesh import Mesh

__all__ = [
    "REGION_NAMES",
    "Regions",
    "as_indices",
    "as_mask",
    "boundary_mask",
    "needs_inference",
    "paint",
    "painted_boundaries",
    "painted_regions",
    "resolve_regions",
]

#: What a painted vertex can be assigned to (``Rig.paint_region``).
REGION_NAMES = ("focal", "falloff", "unaffected")

# Vertices within this fraction of the mesh size of the farthest distance count as "farthest".
_TIE = 1e-9


@dataclass(frozen=True)
class Regions:
    """The resolved regions of one deformer on one mesh; all masks are (n,) bool.

    Attributes
    ----------
    focal, falloff, unaffected : (n,) bool
        As painted, after overlap resolution (focal wins). They partition the vertices.
    focal_boundary : (n,) bool
        Sources of D_focal (painted focal boundary, or the inferred stand-in).
    falloff_boundary : (n,) bool
        Sources of D_falloff (painted falloff boundary, or the inferred stand-in).
    inferred : dict
        Per component label, what was inferred there: "focal", "unaffected" or "both".
    fields : dict
        Whole-mesh distance fields computed while inferring ("focal" or "falloff"), from exactly
        the final boundary of that name, so the weights need not march them again.
    """

    focal: np.ndarray
    falloff: np.ndarray
    unaffected: np.ndarray
    focal_boundary: np.ndarray
    falloff_boundary: np.ndarray
    inferred: dict[int, str] = field(default_factory=dict)
    fields: dict[str, np.ndarray] = field(default_factory=dict, repr=False, compare=False)

    @property
    def inferred_kinds(self) -> set[str]:
        """The kinds of inference made anywhere on the mesh."""
        return set(self.inferred.values())


def _boundary_of(mesh: Mesh, idx: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Indices among ``idx`` with at least one neighbour where the (n,) mask ``other`` holds.

    Works in O(degree of idx): an edit's cost stays with the painted area.
    """
    rows, cols = mesh.neighbors_of(idx)
    return np.unique(rows[other[cols]])


def _dedupe_sorted(a: np.ndarray) -> np.ndarray:
    """The unique entries of the sorted array ``a`` (``np.unique`` without the sort)."""
    if len(a) < 2:
        return a
    keep = np.empty(len(a), dtype=bool)
    keep[0] = True
    np.not_equal(a[1:], a[:-1], out=keep[1:])
    return a[keep]


def painted_boundaries(
    mesh: Mesh, fc_idx: np.ndarray, fo_idx: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The falloff region (focal wins) and both painted boundaries, as indices, in O(painted area).

    The sparse form of :func:`resolve_regions` before any inference: one (n,) int8 array of
    region codes (a memset; faster than binary searches or a set difference, measured on the 655k
    sphere: 41 us against 0.9 ms) and otherwise work on the painted vertices and their neighbours.

    Parameters
    ----------
    mesh : Mesh
        With faces (a point cloud's boundaries are its regions: see :func:`resolve_regions`).
    fc_idx, fo_idx : (a,) and (b,) int64
        The painted focal and falloff vertices, sorted unique, in range.

    Returns
    -------
    falloff : (c,) int64
        ``fo_idx`` without the focal vertices.
    focal_boundary : (p,) int64
        The focal vertices with a non-focal neighbour, sorted.
    falloff_boundary : (q,) int64
        The unaffected vertices with a falloff neighbour, sorted.
    """
    code = np.zeros(mesh.n_vertices, dtype=np.int8)  # 0 unaffected, 1 falloff, 2 focal
    code[fo_idx] = 1
    code[fc_idx] = 2  # focal wins
    fo_idx = fo_idx[code[fo_idx] == 1]
    rows, cols = mesh.neighbors_of(fc_idx)
    # rows come in the order of fc_idx (sorted): a boundary vertex's repeats are adjacent
    fc_b = _dedupe_sorted(rows[code[cols] != 2])
    # the falloff boundary: unaffected neighbours of falloff vertices, found from the falloff side
    _, cols = mesh.neighbors_of(fo_idx)
    fo_b = np.unique(cols[code[cols] == 0])
    return fo_idx, fc_b, fo_b


def needs_inference(mesh: Mesh, fc_idx: np.ndarray, fo_idx: np.ndarray) -> bool:
    """Whether some component with falloff vertices lacks a focal or an unaffected region.

    Parameters
    ----------
    mesh : Mesh
        With faces.
    fc_idx, fo_idx : (a,) and (b,) int64
        The focal and the falloff vertices (focal removed), sorted unique.

    Returns
    -------
    bool
        True where :func:`resolve_regions` would infer a stand-in boundary somewhere.
    """
    if not len(fo_idx):
        return False
    labels, k, sizes = mesh.components, mesh.n_components, mesh.component_sizes
    comps = labels[fo_idx]
    n_fc = np.bincount(labels[fc_idx], minlength=k)
    n_fo = np.bincount(comps, minlength=k)
    ok = (n_fc > 0) & (sizes > n_fc + n_fo)
    return not bool(ok[comps].all())


def _mask(n: int, idx: np.ndarray) -> np.ndarray:
    m = np.zeros(n, dtype=bool)
    m[idx] = True
    return m


def painted_regions(mesh: Mesh, fc_idx: np.ndarray, fo_idx: np.ndarray,
                    fc_b: np.ndarray, fo_b: np.ndarray) -> Regions:
    """:class:`Regions` from the index form of :func:`painted_boundaries` (no inference made).

    Parameters
    ----------
    mesh : Mesh
    fc_idx, fo_idx : (a,) and (b,) int64
        The focal and the falloff vertices (focal removed).
    fc_b, fo_b : (p,) and (q,) int64
        The focal and the falloff boundary.

    Returns
    -------
    Regions
    """
    n = mesh.n_vertices
    fc, fo = _mask(n, fc_idx), _mask(n, fo_idx)
    return Regions(fc, fo, ~(fc | fo), _mask(n, fc_b), _mask(n, fo_b))


def boundary_mask(mesh: Mesh, inside: np.ndarray, other: np.ndarray) -> np.ndarray:
    """The ``inside`` vertices that have a mesh neighbour in ``other``.

    Parameters
    ----------
    mesh : Mesh
    inside, other : (n,) bool

    Returns
    -------
    (n,) bool
    """
    out = np.zeros(mesh.n_vertices, dtype=bool)
    out[_boundary_of(mesh, np.flatnonzero(inside), other)] = True
    return out


def _farthest(d: np.ndarray, candidates: np.ndarray, scale: float) -> np.ndarray:
    """Indices among ``candidates`` whose finite distance is (within a tie tolerance) the largest."""
    dc = d[candidates]
    ok = np.isfinite(dc)
    if not ok.any():
        return np.zeros(0, dtype=np.int64)
    top = dc[ok].max()
    return candidates[ok & (dc >= top - _TIE * max(scale, 1e-300))]


def resolve_regions(
    mesh: Mesh,
    focal: Any,
    falloff: Any,
    *,
    metric: str = "surface",
    position: Any = None,
) -> Regions:
    """Resolve painted regions into masks, boundaries and inferred stand-ins.

    Parameters
    ----------
    mesh : Mesh
    focal, falloff : indices, bool mask or None
    metric : str
        Distance metric used to find "farthest" vertices for inference.
    position : (3,) array_like, optional
        The deformer's control position, used where neither a focal nor an unaffected region
        exists on a component. Without one, the centroid of the focal vertices elsewhere on the
        mesh is used; with no focal vertex anywhere a :class:`RegionError` says what to do.

    Returns
    -------
    Regions
    """
    mesh = points_of(mesh)  # a parametric model: regions are sets of control points
    n = mesh.n_vertices
    fc_idx = as_indices(focal, n, "focal")
    fo_idx = as_indices(falloff, n, "falloff")
    if mesh.n_faces:
        fo_idx, fcb_idx, fob_idx = painted_boundaries(mesh, fc_idx, fo_idx)
        reg = painted_regions(mesh, fc_idx, fo_idx, fcb_idx, fob_idx)
        fc, fo, un, fc_b, fo_b = reg.focal, reg.falloff, reg.unaffected, reg.focal_boundary, reg.falloff_boundary
    else:
        # A point cloud has no edges: every point of a region is on its boundary, and the only
        # metric ("space") ignores connectivity, so the cloud is one part, not one per point.
        fc = _mask(n, fc_idx)
        fo_idx = fo_idx[~fc[fo_idx]]  # focal wins
        fo = _mask(n, fo_idx)
        un = ~(fc | fo)
        fc_b, fo_b = fc.copy(), un.copy()
    inferred: dict[int, str] = {}
    fields: dict[str, np.ndarray] = {}
    if not len(fo_idx):
        return Regions(fc, fo, un, fc_b, fo_b, inferred, fields)

    labels, k, sizes = mesh.components, mesh.n_components, mesh.component_sizes
    if not mesh.n_faces:
        labels, k, sizes = np.zeros(n, dtype=np.int64), 1, np.array([n])
    comps = np.unique(labels[fo_idx])
    n_fc = np.bincount(labels[fc_idx], minlength=k)
    n_fo = np.bincount(labels[fo_idx], minlength=k)
    has_fc = n_fc > 0
    has_un = sizes > n_fc + n_fo
    need_focal = [c for c in comps if not has_fc[c] and has_un[c]]
    need_unaff = [c for c in comps if has_fc[c] and not has_un[c]]
    need_both = [c for c in comps if not has_fc[c] and not has_un[c]]
    if need_focal:
        d = distance_field(mesh, fo_b, metric)
        fields["falloff"] = d  # fo_b is final: D_falloff is this field
        for c in need_focal:
            cand = fo_idx[labels[fo_idx] == c]
            fc_b[_farthest(d, cand, mesh.scale)] = True
            inferred[int(c)] = "focal"
    if need_unaff:
        fields.pop("falloff", None)  # fo_b changes below
        d = distance_field(mesh, fc_b, metric)
        for c in need_unaff:
            cand = fo_idx[labels[fo_idx] == c]
            fo_b[_farthest(d, cand, mesh.scale)] = True
            inferred[int(c)] = "unaffected"
        if not need_both:
            fields["focal"] = d  # no later change to fc_b: D_focal is this field
    if need_both:
        fields.pop("falloff", None)
        if position is None:
            if not fc.any():
                raise RegionError(
                    "neither a focal nor an unaffected region exists, so the weights need the deformer's "
                    "control position: give the Deformer a control (or position=...), or paint a focal region"
                )
            position = mesh.vertices[fc].mean(axis=0)
        p = np.asarray(position, dtype=np.float64).reshape(3)
        for c in need_both:
            cand = fo_idx[labels[fo_idx] == c]
            nearest = cand[np.argmin(np.linalg.norm(mesh.vertices[cand] - p, axis=1))]
            fc_b[nearest] = True
            d = distance_field(mesh, [nearest], metric)
            far = _farthest(d, cand, mesh.scale)
            far = far[far != nearest]
            fo_b[far] = True
            inferred[int(c)] = "both"
        if len(need_both) == 1 and not need_focal and not need_unaff and fc_b.sum() == 1:
            fields["focal"] = d
    return Regions(fc, fo, un, fc_b, fo_b, inferred, fields)


def paint(focal: np.ndarray, falloff: np.ndarray, idx: np.ndarray, region: str) -> tuple[np.ndarray, np.ndarray]:
    """Assign the vertices ``idx`` to ``region`` (removed from the other painted region, or from both).

    Parameters
    ----------
    focal, falloff : (a,) and (b,) int64
        The painted regions.
    idx : (k,) int64
        The vertices painted.
    region : {"focal", "falloff", "unaffected"}

    Returns
    -------
    focal, falloff : sorted unique int64 arrays
    """
    if region not in REGION_NAMES:
        raise RegionError(f"region must be 'focal', 'falloff' or 'unaffected', got {region!r}")
    focal = np.union1d(focal, idx) if region == "focal" else np.setdiff1d(focal, idx)
    falloff = np.union1d(falloff, idx) if region == "falloff" else np.setdiff1d(falloff, idx)
    return focal.astype(np.int64), falloff.astype(np.int64)

