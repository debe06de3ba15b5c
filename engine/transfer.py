"""Region transfer: paint on a light proxy mesh, bake on a dense mesh of the same shape.

Every dense vertex is matched to its closest point on the proxy's *surface* (not its closest
proxy vertex): a triangle and barycentric coordinates ``(b0, b1, b2)`` on it. A per-vertex
quantity on the proxy then reads, at the dense vertex, ``b0 * q[a] + b1 * q[b] + b2 * q[c]``
for the triangle ``(a, b, c)``. Region masks (focal, falloff) are interpolated as 0/1 values and
thresholded at 0.5, so a region's edge on the dense mesh runs half-way between the proxy's
inside and outside vertices, wherever the dense vertices fall. Weight corrections travel too:
offsets are interpolated (0 where there are none); overrides are kept where their own mask
interpolates to >= 0.5, with the barycentric mean of the overridden corners' values.

The closest points come from open3d's ``RaycastingScene.compute_closest_points`` (a BVH; open3d
is imported lazily, on the first transfer). Its float32 arithmetic runs on coordinates centred on
the proxy, so precision follows the mesh's size, not its distance from the origin.

>>> from falloff.engine.transfer import transfer_regions, transfer_rig
>>> dense_brow = transfer_regions(proxy, dense, brow)     # a new Deformer on the dense mesh
>>> dense_rig = transfer_rig(rig, dense)                  # every deformer, colours, locks, blend
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from .deformer import Deformer
from .errors import FalloffError, MeshError
from .mesh import Mesh, import_open3d
from .record import RigRecord
from .rig import Rig

__all__ = ["THRESHOLD", "Correspondence", "closest_points", "transfer_regions", "transfer_rig"]

THRESHOLD = 0.5
DEFAULT_TOLERANCE = 0.05  # of the proxy's bounding-box diagonal


@dataclass(frozen=True)
class Correspondence:
    """Where each dense vertex lies on the proxy surface.

    Attributes
    ----------
    corners : (n, 3) int64
        The proxy vertices of the closest triangle of each dense vertex.
    bary : (n, 3) float64
        Barycentric coordinates on that triangle (non-negative, rows sum to 1).
    distance : (n,) float64
        Distance from the dense vertex to its closest proxy point.
    n_proxy : int
        Number of proxy vertices (the length of the arrays :meth:`interpolate` takes).
    """

    corners: np.ndarray
    bary: np.ndarray
    distance: np.ndarray
    n_proxy: int

    def interpolate(self, values: Any) -> np.ndarray:
        """Barycentric interpolation of a per-proxy-vertex quantity, (n_proxy,) -> (n_dense,)."""
        v = np.asarray(values, dtype=np.float64)
        if v.shape != (self.n_proxy,):
            raise FalloffError(f"expected {self.n_proxy} proxy values, got shape {v.shape}")
        return np.einsum("ij,ij->i", v[self.corners], self.bary)

    def transfer_mask(self, indices: Any, threshold: float = THRESHOLD) -> np.ndarray:
        """Dense indices whose interpolated 0/1 proxy mask is ``>= threshold``."""
        m = np.zeros(self.n_proxy)
        m[np.asarray(indices, dtype=np.int64)] = 1.0
        return np.flatnonzero(self.interpolate(m) >= threshold)


def _as_mesh(m: Any, what: str) -> Mesh:
    found = Mesh.coerce(m)
    if found is not None:
        return found
    raise FalloffError(f"the {what} must be a Mesh, a trimesh or a mesh file path, got {type(m).__name__}")


def closest_points(proxy: Mesh, points: Any, *, tolerance: float | None = DEFAULT_TOLERANCE) -> Correspondence:
    """Closest point on ``proxy``'s surface for each of ``points`` (triangle and barycentrics).

    Parameters
    ----------
    proxy : Mesh
        The light mesh the regions were painted on (needs faces).
    points : (n, 3) array_like
        Usually the dense mesh's vertices.
    tolerance : float or None
        Largest allowed distance from a point to the proxy surface, as a fraction of the proxy's
        bounding-box diagonal; a point farther away means the meshes are not the same shape (or
        not in the same place) and raises :class:`~falloff.engine.errors.MeshError`. None: no check.

    Returns
    -------
    Correspondence
    """
    o3d = import_open3d()  # lazy: ~1 s import

    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise MeshError(f"points must be an (n, 3) array, got shape {p.shape}")
    if proxy.n_faces == 0:
        raise MeshError(f"the proxy mesh {proxy.name} has no faces; region transfer needs a surface")
    origin = proxy.vertices.mean(axis=0)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.ascontiguousarray(proxy.vertices - origin, dtype=np.float32)),
        o3d.core.Tensor(np.ascontiguousarray(proxy.faces, dtype=np.uint32)),
    )
    res = scene.compute_closest_points(o3d.core.Tensor(np.ascontiguousarray(p - origin, dtype=np.float32)))
    tri = res["primitive_ids"].numpy().astype(np.int64)
    uv = res["primitive_uvs"].numpy().astype(np.float64)
    # open3d: point = (1 - u - v) * v0 + u * v1 + v * v2
    bary = np.stack([1.0 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]], axis=1)
    np.clip(bary, 0.0, 1.0, out=bary)
    s = bary.sum(axis=1, keepdims=True)
    bary = np.where(s > 0, bary / np.where(s > 0, s, 1.0), 1.0 / 3.0)
    corners = proxy.faces[tri]
    closest = np.einsum("ij,ijk->ik", bary, proxy.vertices[corners])
    dist = np.linalg.norm(closest - p, axis=1)
    if tolerance is not None and len(p):
        limit = float(tolerance) * proxy.scale
        worst = int(np.argmax(dist))
        if dist[worst] > limit:
            far = int((dist > limit).sum())
            raise MeshError(
                f"{far} of {len(p)} target vertices lie farther than {limit:.4g} from the proxy {proxy.name} "
                f"(up to {dist[worst]:.4g} at vertex {worst}); the meshes are not the same shape in the same "
                "place. Align them, or pass a larger tolerance"
            )
    return Correspondence(corners=corners, bary=bary, distance=dist, n_proxy=proxy.n_vertices)


def _transfer(deformer: Deformer, corr: Correspondence, threshold: float) -> Deformer:
    new = deformer.copy()
    focal = corr.transfer_mask(deformer.focal, threshold) if len(deformer.focal) else None
    falloff = corr.transfer_mask(deformer.falloff, threshold) if len(deformer.falloff) else None
    idx, val = deformer.offsets
    off = None
    if len(idx):
        q = np.zeros(corr.n_proxy)
        q[idx] = val
        v = corr.interpolate(q)
        keep = np.flatnonzero(v != 0.0)
        off = (keep, v[keep])
    idx, val = deformer.overrides
    ov = None
    if len(idx):
        has = np.zeros(corr.n_proxy)
        has[idx] = 1.0
        q = np.zeros(corr.n_proxy)
        q[idx] = val
        cover = corr.interpolate(has)
        keep = np.flatnonzero(cover >= threshold)
        ov = (keep, np.clip(corr.interpolate(q)[keep] / cover[keep], 0.0, 1.0))
    new.clear_offsets()
    new.clear_overrides()
    new.focal = focal
    new.falloff = falloff
    if off is not None:
        new.set_offsets(*off)
    if ov is not None:
        new.set_overrides(*ov)
    return new


def transfer_regions(
    proxy_mesh: Any,
    dense_mesh: Any,
    deformer: Deformer,
    *,
    threshold: float = THRESHOLD,
    tolerance: float | None = DEFAULT_TOLERANCE,
    correspondence: Correspondence | None = None,
) -> Deformer:
    """A copy of ``deformer`` whose regions and corrections are carried onto ``dense_mesh``.

    Parameters
    ----------
    proxy_mesh : Mesh, trimesh or path
        The mesh ``deformer``'s regions index.
    dense_mesh : Mesh, trimesh or path
        Same shape, any tessellation (usually finer).
    deformer : Deformer
        Left unchanged. An empty (to be inferred) region stays empty.
    threshold : float
        Interpolated mask value from which a dense vertex is in the region (0.5).
    tolerance : float or None
        See :func:`closest_points`.
    correspondence : Correspondence, optional
        Reuse closest points already computed (for several deformers on the same pair of meshes).

    Returns
    -------
    Deformer
        Same name, metric, warp, limits, control and position; regions index ``dense_mesh``.
    """
    proxy = _as_mesh(proxy_mesh, "proxy mesh")
    dense = _as_mesh(dense_mesh, "dense mesh")
    deformer.validate(proxy)
    corr = correspondence if correspondence is not None else closest_points(proxy, dense.vertices, tolerance=tolerance)
    if corr.n_proxy != proxy.n_vertices or len(corr.bary) != dense.n_vertices:
        raise FalloffError("the correspondence was computed for other meshes")
    return _transfer(deformer, corr, threshold)


def transfer_rig(
    rig: Rig,
    dense_mesh: Any,
    *,
    threshold: float = THRESHOLD,
    tolerance: float | None = DEFAULT_TOLERANCE,
) -> Rig:
    """A new Rig on ``dense_mesh`` with every deformer of ``rig`` transferred (one closest-point pass).

    Colours, hidden and locked flags and the blend mode are kept; ``rig`` is left unchanged.
    """
    dense = _as_mesh(dense_mesh, "dense mesh")
    corr = closest_points(rig.mesh, dense.vertices, tolerance=tolerance)
    record = rig.to_record(weights=False)
    for r in record.deformers:
        r.deformer.validate(rig.mesh)
    moved = tuple(dataclasses.replace(r, deformer=_transfer(r.deformer, corr, threshold)) for r in record.deformers)
    return Rig.from_record(RigRecord(dense, record.blend, moved))
