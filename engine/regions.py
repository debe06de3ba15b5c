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

from .errors import RegionError

if TYPE_CHECKING:
    from .mesh import Mesh

# Vertices within this fraction of the mesh size of the farthest distance count as "farthest".
_TIE = 1e-9


def as_indices(selection: Any, n: int, what: str = "region") -> np.ndarray:
    """Sorted unique int64 indices from ``None``, indices, a range or a bool mask of length n.

    Raises
    ------
    RegionError
        For indices outside ``0..n-1``, a mask of the wrong length, or non-integer values.
    """
    if selection is None:
        return np.zeros(0, dtype=np.int64)
    if isinstance(selection, range | set | frozenset):
        selection = sorted(selection)
    arr = np.asarray(selection)
    if arr.dtype == bool:
        if arr.ndim != 1 or len(arr) != n:
            raise RegionError(
                f"{what} mask has {arr.size} entries but the mesh has {n} vertices; "
                "pass a mask per vertex or a list of vertex indices"
            )
        return np.flatnonzero(arr).astype(np.int64)
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    arr = arr.ravel()
    if not np.issubdtype(arr.dtype, np.integer):
        if not np.issubdtype(arr.dtype, np.floating) or not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
            raise RegionError(f"{what} must be vertex indices (integers) or a bool mask, got {arr.dtype}")
    arr = arr.astype(np.int64)
    lo, hi = int(arr.min()), int(arr.max())
    if lo < 0 or hi >= n:
        bad = lo if lo < 0 else hi
        raise RegionError(f"{what} index {bad} is out of range: the mesh has vertices 0..{n - 1}")
    return np.unique(arr)


def as_mask(selection: Any, n: int, what: str = "region") -> np.ndarray:
    """(n,) bool mask from indices or a mask (validated like :func:`as_indices`)."""
    m = np.zeros(n, dtype=bool)
    m[as_indices(selection, n, what)] = True
    return m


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
    """

    focal: np.ndarray
    falloff: np.ndarray
    unaffected: np.ndarray
    focal_boundary: np.ndarray
    falloff_boundary: np.ndarray
    inferred: dict[int, str] = field(default_factory=dict)

    @property
    def inferred_kinds(self) -> set[str]:
        """The kinds of inference made anywhere on the mesh."""
        return set(self.inferred.values())


def _boundary(mesh: Mesh, inside: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Vertices of ``inside`` that have at least one neighbour in ``other``."""
    a = mesh.adjacency
    if a.nnz == 0:
        return np.zeros(mesh.n_vertices, dtype=bool)
    has = (a @ other.astype(np.int32)) > 0
    return inside & np.asarray(has).ravel()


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
    from .distance import distance_field

    n = mesh.n_vertices
    fc = as_mask(focal, n, "focal")
    fo = as_mask(falloff, n, "falloff") & ~fc  # focal wins
    un = ~(fc | fo)
    fc_b = _boundary(mesh, fc, ~fc)
    fo_b = _boundary(mesh, un, fo)
    inferred: dict[int, str] = {}
    if not fo.any():
        return Regions(fc, fo, un, fc_b, fo_b, inferred)

    labels = mesh.components
    comps = np.unique(labels[fo])
    has_fc = np.bincount(labels[fc], minlength=mesh.n_components) > 0
    has_un = np.bincount(labels[un], minlength=mesh.n_components) > 0
    # A component with focal but no focal boundary is entirely focal; with falloff in it too is impossible.
    need_focal = [c for c in comps if not has_fc[c] and has_un[c]]
    need_unaff = [c for c in comps if has_fc[c] and not has_un[c]]
    need_both = [c for c in comps if not has_fc[c] and not has_un[c]]
    if need_focal:
        d = distance_field(mesh, fo_b, metric)
        for c in need_focal:
            cand = np.flatnonzero(fo & (labels == c))
            fc_b[_farthest(d, cand, mesh.scale)] = True
            inferred[int(c)] = "focal"
    if need_unaff:
        d = distance_field(mesh, fc_b, metric)
        for c in need_unaff:
            cand = np.flatnonzero(fo & (labels == c))
            fo_b[_farthest(d, cand, mesh.scale)] = True
            inferred[int(c)] = "unaffected"
    if need_both:
        if position is None:
            if not fc.any():
                raise RegionError(
                    "neither a focal nor an unaffected region exists, so the weights need the deformer's "
                    "control position: give the Deformer a control (or position=...), or paint a focal region"
                )
            position = mesh.vertices[fc].mean(axis=0)
        p = np.asarray(position, dtype=np.float64).reshape(3)
        for c in need_both:
            cand = np.flatnonzero(fo & (labels == c))
            nearest = cand[np.argmin(np.linalg.norm(mesh.vertices[cand] - p, axis=1))]
            fc_b[nearest] = True
            d = distance_field(mesh, [nearest], metric)
            far = _farthest(d, cand, mesh.scale)
            far = far[far != nearest]
            fo_b[far] = True
            inferred[int(c)] = "both"
    return Regions(fc, fo, un, fc_b, fo_b, inferred)
