"""Selection math for the painting tools: brush, grow/shrink/invert, marquee, lasso, primitives.

Everything here is plain numpy on a :class:`~falloff.engine.Mesh` and returns a bool mask of
length ``mesh.n_vertices``; nothing imports Jupyter. The widget turns mouse events into calls of
these functions and hands the masks to the Rig.

Screen-space tools take a camera *view-projection* matrix ``vp`` (4 x 4, column-vector
convention: ``clip = vp @ [x, y, z, 1]``, the product ``projection @ view`` as three.js builds it)
and shapes in normalized device coordinates (NDC: x right, y up, both in [-1, 1]). With
``visible_only`` they keep only the vertices that the camera sees, tested by casting a ray from
the camera to each candidate vertex with open3d's ``RaycastingScene`` (imported lazily).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ._checks import as_mask
from .distance import distance_field
from .errors import RegionError
from .mesh import import_open3d

if TYPE_CHECKING:
    from .mesh import Mesh

__all__ = [
    "box",
    "brush",
    "grow",
    "invert",
    "lasso",
    "look_at",
    "marquee",
    "nearest_vertex",
    "perspective",
    "pick",
    "project",
    "shrink",
    "sphere",
    "visible",
]


def _mask(mesh: Mesh, selection: Any) -> np.ndarray:
    """Return ``selection`` (bool mask, indices or None) as a bool mask of length n."""
    return as_mask(selection, mesh.n_vertices, "selection")


def nearest_vertex(mesh: Mesh, point: Any, face: int | None = None) -> int:
    """Return the vertex closest to ``point``, among ``face``'s corners when a face is given.

    Parameters
    ----------
    mesh : Mesh
    point : (3,) array_like
        A point on (or near) the surface, e.g. a picked hit point.
    face : int, optional
        The picked face; its corners are the candidates (cheaper and exact for a pick).
    """
    p = np.asarray(point, dtype=np.float64).reshape(3)
    if face is not None:
        corners = mesh.faces[int(face)]
        d = np.linalg.norm(mesh.vertices[corners] - p, axis=1)
        return int(corners[int(np.argmin(d))])
    return int(mesh.kdtree.query(p)[1])


def brush(
    mesh: Mesh, point: Any, radius: float, *, face: int | None = None, metric: str = "surface"
) -> np.ndarray:
    """Vertices within ``radius`` of ``point``, measured over the surface (no bleeding through).

    The distance front starts at the picked face's corners with their straight-line distance to
    the hit point as initial values and stops at ``radius`` (``distance_field(..., limit=radius)``),
    so the cost is proportional to the brushed area, and a brush on a finger never reaches the
    next finger. The vertex nearest to the hit is always selected, so a dab is never empty.

    Parameters
    ----------
    mesh : Mesh
    point : (3,) array_like
        Hit point on the surface (world coordinates of the mesh).
    radius : float
        Brush radius, in mesh units.
    face : int, optional
        The face the point lies on (the pick's ``faceIndex``). Without it the nearest vertex seeds
        the front.
    metric : str
        Distance metric for the brush footprint; "surface" by default.

    Returns
    -------
    (n,) bool
    """
    p = np.asarray(point, dtype=np.float64).reshape(3)
    if not np.all(np.isfinite(p)):
        raise RegionError("the brush point must be finite; pick a point on the mesh")
    if not (radius >= 0):
        raise RegionError(f"the brush radius must be >= 0, got {radius}")
    if face is not None:
        if not 0 <= int(face) < mesh.n_faces:
            raise RegionError(f"face index {face} is out of range [0, {mesh.n_faces})")
        seeds = np.unique(mesh.faces[int(face)])
    else:
        seeds = np.array([int(mesh.kdtree.query(p)[1])])
    initial = np.linalg.norm(mesh.vertices[seeds] - p, axis=1)
    out = np.zeros(mesh.n_vertices, dtype=bool)
    out[seeds[int(np.argmin(initial))]] = True
    if radius > 0 and np.any(initial <= radius):
        d = distance_field(mesh, seeds, metric, initial=initial, limit=float(radius))
        out |= d <= radius
    return out


def grow(mesh: Mesh, selection: Any, steps: int = 1) -> np.ndarray:
    """Add every neighbour of the selection, ``steps`` rings deep."""
    m = _mask(mesh, selection)
    adj = mesh.adjacency
    for _ in range(int(steps)):
        m = m | (adj @ m.astype(np.int8) > 0)
    return m


def shrink(mesh: Mesh, selection: Any, steps: int = 1) -> np.ndarray:
    """Remove every selected vertex that has an unselected neighbour, ``steps`` rings deep."""
    m = _mask(mesh, selection)
    return ~grow(mesh, ~m, steps) & m


def invert(mesh: Mesh, selection: Any) -> np.ndarray:
    """Every vertex not in the selection."""
    return ~_mask(mesh, selection)


def sphere(mesh: Mesh, center: Any, radius: float) -> np.ndarray:
    """Vertices inside a ball (straight-line distance <= radius)."""
    c = np.asarray(center, dtype=np.float64).reshape(3)
    return np.linalg.norm(mesh.vertices - c, axis=1) <= float(radius)


def box(mesh: Mesh, center: Any, half_extents: Any, rotation: Any = None) -> np.ndarray:
    """Vertices inside an oriented box.

    Parameters
    ----------
    center : (3,) array_like
    half_extents : float or (3,) array_like
        Half the box size along its local axes.
    rotation : (3, 3) array_like, optional
        Columns are the box's local axes in world space; identity (axis-aligned) by default.
    """
    c = np.asarray(center, dtype=np.float64).reshape(3)
    h = np.broadcast_to(np.asarray(half_extents, dtype=np.float64), (3,))
    local = mesh.vertices - c
    if rotation is not None:
        local = local @ np.asarray(rotation, dtype=np.float64).reshape(3, 3)
    return np.all(np.abs(local) <= h, axis=1)


# ---------------------------------------------------------------------------------------------
# camera matrices (three.js conventions)


def look_at(eye: Any, target: Any, up: Any = (0.0, 1.0, 0.0)) -> np.ndarray:
    """View matrix (world -> camera) of a camera at ``eye`` looking at ``target``."""
    eye = np.asarray(eye, dtype=np.float64)
    f = np.asarray(target, dtype=np.float64) - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(s) < 1e-12:
        s = np.cross(f, [0.0, 0.0, 1.0])
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = s, u, -f
    view[:3, 3] = -view[:3, :3] @ eye
    return view


def perspective(fov_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """Perspective projection matrix as three.js's ``PerspectiveCamera`` builds it."""
    t = 1.0 / np.tan(np.radians(fov_deg) / 2.0)
    p = np.zeros((4, 4))
    p[0, 0] = t / aspect
    p[1, 1] = t
    p[2, 2] = -(far + near) / (far - near)
    p[2, 3] = -2.0 * far * near / (far - near)
    p[3, 2] = -1.0
    return p


def project(mesh: Mesh, vp: Any) -> tuple[np.ndarray, np.ndarray]:
    """Project the vertices to NDC.

    Returns
    -------
    ndc : (n, 3) float64
        x, y in [-1, 1] inside the view, z the NDC depth.
    in_front : (n,) bool
        Vertices inside the view frustum's depth range (in front of the camera, before far).
    """
    m = np.asarray(vp, dtype=np.float64).reshape(4, 4)
    v = mesh.vertices
    clip = v @ m[:3, :3].T + m[:3, 3]
    w = v @ m[3, :3] + m[3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = clip / w[:, None]
    in_front = (w > 0) & (ndc[:, 2] >= -1) & (ndc[:, 2] <= 1)
    return ndc, in_front


def visible(mesh: Mesh, vp: Any, candidates: Any = None, *, tolerance: float = 1e-3) -> np.ndarray:
    """Vertices that the camera sees: no surface between the camera and the vertex.

    A ray from the camera (the near plane point under the vertex) is cast to each candidate with
    open3d's ``RaycastingScene``; the vertex is visible when the first hit is at (or within
    ``tolerance * mesh.scale`` of) the vertex itself.

    Parameters
    ----------
    vp : (4, 4) array_like
        View-projection matrix.
    candidates : selection, optional
        Only test these vertices (the others are reported not visible). All vertices by default.
    tolerance : float
        Relative depth slack (fraction of the mesh's bounding-box diagonal).
    """
    o3d = import_open3d()  # lazy: ~1 s import

    cand = np.ones(mesh.n_vertices, dtype=bool) if candidates is None else _mask(mesh, candidates)
    out = np.zeros(mesh.n_vertices, dtype=bool)
    idx = np.flatnonzero(cand)
    if idx.size == 0 or mesh.n_faces == 0:
        return out
    m = np.asarray(vp, dtype=np.float64).reshape(4, 4)
    inv = np.linalg.inv(m)
    ndc, _ = project(mesh, m)
    xy = ndc[idx, :2]
    near = np.c_[xy, -np.ones(len(idx)), np.ones(len(idx))] @ inv.T
    near = near[:, :3] / near[:, 3:4]
    target = mesh.vertices[idx]
    ray = target - near
    dist = np.linalg.norm(ray, axis=1)
    ok = dist > 0
    direction = np.zeros_like(ray)
    direction[ok] = ray[ok] / dist[ok, None]
    scene = mesh.raycasting_scene
    rays = o3d.core.Tensor(np.c_[near, direction].astype(np.float32))
    t_hit = scene.cast_rays(rays)["t_hit"].numpy().astype(np.float64)
    slack = tolerance * float(mesh.scale)
    out[idx] = ok & (t_hit >= dist - slack)
    return out


def pick(mesh: Mesh, vp: Any, ndc: Any) -> tuple[int, np.ndarray] | None:
    """The surface point under a screen position: ``(face, point)``, or None off the mesh.

    Casts the ray through ``ndc`` (x, y in [-1, 1]) of the camera with view-projection ``vp``
    against the mesh (open3d ``RaycastingScene``, built once per mesh).
    """
    o3d = import_open3d()  # lazy: ~1 s import
    with np.errstate(invalid="ignore", divide="ignore"):
        origin, direction = view_ray(vp, ndc)
    if not (np.isfinite(origin).all() and np.isfinite(direction).all()):
        return None
    ans = mesh.raycasting_scene.cast_rays(o3d.core.Tensor(np.r_[origin, direction][None, :].astype(np.float32)))
    t = float(ans["t_hit"].numpy()[0])
    if not np.isfinite(t):
        return None
    face = int(ans["primitive_ids"].numpy()[0])
    return face, origin + t * direction


def view_ray(vp: Any, ndc: Any) -> tuple[np.ndarray, np.ndarray]:
    """The camera ray through a screen position.

    Parameters
    ----------
    vp : (4, 4) array_like
        View-projection matrix of the camera.
    ndc : (2,) array_like
        x, y in [-1, 1].

    Returns
    -------
    origin : (3,) float64
        On the near plane.
    direction : (3,) float64
        Unit length (NaN for a degenerate camera).
    """
    m = np.asarray(vp, dtype=np.float64).reshape(4, 4)
    inv = np.linalg.inv(m)
    x, y = (float(c) for c in np.asarray(ndc, dtype=np.float64).reshape(2))
    ends = np.array([[x, y, -1.0, 1.0], [x, y, 1.0, 1.0]]) @ inv.T
    ends = ends[:, :3] / ends[:, 3:4]
    d = ends[1] - ends[0]
    return ends[0], d / np.linalg.norm(d)


def marquee(mesh: Mesh, vp: Any, corner_a: Any, corner_b: Any, *, visible_only: bool = True) -> np.ndarray:
    """Vertices whose projection falls inside the screen rectangle spanned by two NDC corners.

    Parameters
    ----------
    vp : (4, 4) array_like
        View-projection matrix of the camera the user looked through.
    corner_a, corner_b : (2,) array_like
        Opposite rectangle corners in NDC (any order).
    visible_only : bool
        Keep only vertices the camera sees (occlusion test, :func:`visible`).
    """
    a = np.asarray(corner_a, dtype=np.float64).reshape(2)
    b = np.asarray(corner_b, dtype=np.float64).reshape(2)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    ndc, front = project(mesh, vp)
    with np.errstate(invalid="ignore"):
        inside = front & np.all((ndc[:, :2] >= lo) & (ndc[:, :2] <= hi), axis=1)
    return visible(mesh, vp, inside) if visible_only else inside


def _in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd rule point-in-polygon test, vectorized over points."""
    x, y = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    px, py = polygon[:, 0], polygon[:, 1]
    qx, qy = np.roll(px, -1), np.roll(py, -1)
    for x0, y0, x1, y1 in zip(px, py, qx, qy, strict=True):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xc)
    return inside


def lasso(mesh: Mesh, vp: Any, polygon: Any, *, visible_only: bool = True) -> np.ndarray:
    """Vertices whose projection falls inside a free-form screen polygon (NDC, closed implicitly).

    Parameters
    ----------
    vp : (4, 4) array_like
        View-projection matrix.
    polygon : (k, 2) array_like
        The lasso path in NDC, k >= 3.
    visible_only : bool
        Keep only vertices the camera sees (occlusion test, :func:`visible`).
    """
    poly = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    if len(poly) < 3:
        return np.zeros(mesh.n_vertices, dtype=bool)
    ndc, front = project(mesh, vp)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    with np.errstate(invalid="ignore"):
        cand = front & np.all((ndc[:, :2] >= lo) & (ndc[:, :2] <= hi), axis=1)
    inside = np.zeros(mesh.n_vertices, dtype=bool)
    idx = np.flatnonzero(cand)
    inside[idx] = _in_polygon(ndc[idx, :2], poly)
    return visible(mesh, vp, inside) if visible_only else inside
