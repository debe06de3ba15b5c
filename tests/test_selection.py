"""Selection tools: brush over the surface, grow/shrink/invert, marquee/lasso with occlusion, primitives.

Expected sets are derived independently: analytic disks and triangles on a flat grid, the
visible hemisphere of a sphere, a folded strip whose arms are close in space but far apart
over the surface.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from falloff.engine import Mesh, RegionError
from falloff.engine import selection as S

from .geometry import grid


def plane(n: int = 41, size: float = 2.0) -> Mesh:
    """A flat n x n vertex grid (tests/geometry.grid) in the z = 0 plane, centred at the origin."""
    v, f, _, _ = grid(n, n, size, size)
    return Mesh(v - [size / 2, size / 2, 0.0], f)


def folded_strip(n: int = 60, gap: float = 0.05) -> Mesh:
    """A long strip folded into a U: two flat arms ``gap`` apart in z, joined at x = 1."""
    # arc-length parameter s along the strip, width along y
    s = np.linspace(0.0, 2.0 + np.pi * gap / 2, 2 * n + 1)
    ys = np.linspace(0.0, 0.2, 5)
    pts = []
    for si in s:
        if si <= 1.0:
            p = (si, 0.0)
        elif si <= 1.0 + np.pi * gap / 2:
            t = (si - 1.0) / (gap / 2)
            p = (1.0 + gap / 2 * np.sin(t), gap / 2 - gap / 2 * np.cos(t))
        else:
            p = (1.0 - (si - 1.0 - np.pi * gap / 2), gap)
        pts.append(p)
    pts = np.array(pts)
    v = np.array([[px, y, pz] for px, pz in pts for y in ys])
    m = len(ys)
    faces = []
    for i in range(len(pts) - 1):
        for j in range(m - 1):
            a, b, c, d = i * m + j, (i + 1) * m + j, (i + 1) * m + j + 1, i * m + j + 1
            faces += [(a, b, c), (a, c, d)]
    return Mesh(v, np.array(faces)), s.repeat(m)


def test_brush_on_plane_is_a_disk():
    m = plane()
    center = np.array([0.013, -0.021, 0.0])
    # the face under the point: the one whose centroid is nearest (a right-triangle grid)
    face = int(np.argmin(np.linalg.norm(m.vertices[m.faces].mean(axis=1) - center, axis=1)))
    r = 0.4
    sel = S.brush(m, center, r, face=face)
    d = np.linalg.norm(m.vertices - center, axis=1)
    assert sel[d < 0.95 * r].all()
    assert not sel[d > 1.05 * r].any()


def test_brush_does_not_bleed_across_a_fold():
    m, s = folded_strip()
    # a point on the lower arm at x = 0.9; the upper arm right above it is 0.05 away in space
    # but ~0.28 away over the surface
    lower = (m.vertices[:, 2] < 1e-9) & (m.vertices[:, 0] < 1.0)
    i = int(np.argmin(np.where(lower, np.abs(m.vertices[:, 0] - 0.9) + np.abs(m.vertices[:, 1] - 0.1), 9)))
    sel = S.brush(m, m.vertices[i], 0.15)
    upper = m.vertices[:, 2] > 0.05 - 1e-9
    assert sel.sum() > 5
    assert not sel[upper].any()
    # through space the same radius reaches the upper arm
    assert S.sphere(m, m.vertices[i], 0.15)[upper].any()


def test_brush_tiny_radius_selects_the_nearest_vertex():
    m = plane(11)
    sel = S.brush(m, m.vertices[60] + [0.01, 0.0, 0.0], 1e-6)
    assert np.flatnonzero(sel).tolist() == [60]


def test_brush_rejects_bad_input():
    m = plane(5)
    with pytest.raises(RegionError):
        S.brush(m, [np.nan, 0, 0], 0.1)
    with pytest.raises(RegionError):
        S.brush(m, [0, 0, 0], 0.1, face=10**6)


def test_grow_shrink_invert_on_grid():
    n = 11
    m = plane(n)
    center = (n // 2) * n + n // 2
    g = S.grow(m, [center])
    # a vertex of this triangulation has 6 neighbours
    assert g.sum() == 7
    g2 = S.grow(m, [center], steps=2)
    assert g2.sum() > g.sum()
    assert np.array_equal(S.shrink(m, g), np.eye(1, n * n, center, dtype=bool)[0])
    assert not S.shrink(m, [center]).any()
    inv = S.invert(m, g)
    assert inv.sum() == n * n - 7 and not (inv & g).any()
    with pytest.raises(RegionError):
        S.grow(m, np.ones(3, dtype=bool))


def test_sphere_and_box():
    m = plane(21)
    c = np.array([0.3, -0.2, 0.0])
    d = np.linalg.norm(m.vertices - c, axis=1)
    assert np.array_equal(S.sphere(m, c, 0.35), d <= 0.35)
    b = S.box(m, c, [0.2, 0.1, 1.0])
    expect = (np.abs(m.vertices[:, 0] - 0.3) <= 0.2) & (np.abs(m.vertices[:, 1] + 0.2) <= 0.1)
    assert np.array_equal(b, expect)
    # a box rotated 90 degrees about z swaps its x and y extents
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    b2 = S.box(m, c, [0.1, 0.2, 1.0], rotation=rot)
    assert np.array_equal(b2, expect)


def test_projection_matches_pinhole_model():
    # camera at z = 5 looking at the origin, 90 degree fov, square view: ndc = (x, y) / depth
    vp = S.perspective(90.0, 1.0, 0.1, 100.0) @ S.look_at([0, 0, 5], [0, 0, 0])
    m = Mesh(np.array([[1.0, 0.5, 4.0], [2.0, -1.0, 1.0], [0.0, 0.0, 6.0]]), np.array([[0, 1, 2]]))
    ndc, front = S.project(m, vp)
    np.testing.assert_allclose(ndc[0, :2], [1.0, 0.5])
    np.testing.assert_allclose(ndc[1, :2], [0.5, -0.25])
    assert front.tolist() == [True, True, False]  # the last point is behind the camera


def test_marquee_and_lasso_on_a_plane():
    m = plane(31)
    vp = S.perspective(60.0, 1.0, 0.01, 100.0) @ S.look_at([0, 0, 3], [0, 0, 0])
    ndc, _ = S.project(m, vp)
    sel = S.marquee(m, vp, [0.1, -0.2], [-0.3, 0.25])
    expect = (ndc[:, 0] >= -0.3) & (ndc[:, 0] <= 0.1) & (ndc[:, 1] >= -0.2) & (ndc[:, 1] <= 0.25)
    assert expect.sum() > 10 and np.array_equal(sel, expect)
    # lasso: a triangle; expected set by barycentric coordinates
    tri = np.array([[-0.4, -0.4], [0.5, -0.3], [0.0, 0.45]])
    sel = S.lasso(m, vp, tri)
    a, b, c = tri
    mat = np.c_[b - a, c - a]
    uv = np.linalg.solve(mat, (ndc[:, :2] - a).T).T
    inside = (uv[:, 0] > 1e-9) & (uv[:, 1] > 1e-9) & (uv.sum(axis=1) < 1 - 1e-9)
    boundary = (np.abs(uv[:, 0]) < 1e-6) | (np.abs(uv[:, 1]) < 1e-6) | (np.abs(uv.sum(axis=1) - 1) < 1e-6)
    assert inside.sum() > 10
    assert np.array_equal(sel[~boundary], inside[~boundary])
    assert not S.lasso(m, vp, tri[:2]).any()


def test_marquee_selects_only_the_visible_side_of_a_sphere():
    ico = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    m = Mesh(ico.vertices, ico.faces)
    eye = np.array([0.3, 0.2, 4.0])
    vp = S.perspective(45.0, 1.3, 0.01, 100.0) @ S.look_at(eye, [0, 0, 0])
    sel = S.marquee(m, vp, [-1, -1], [1, 1])
    # a vertex of a convex polytope is seen exactly when one of its faces faces the eye
    tri = m.vertices[m.faces]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    to_eye = eye - tri.mean(axis=1)
    facing = np.einsum("ij,ij->i", normals, to_eye / np.linalg.norm(to_eye, axis=1)[:, None])
    best = np.full(m.n_vertices, -np.inf)
    for k in range(3):
        np.maximum.at(best, m.faces[:, k], facing)
    assert sel[best > 0.02].all()
    assert not sel[best < -0.02].any()
    assert 0.3 * m.n_vertices < sel.sum() < 0.6 * m.n_vertices
    everything = S.marquee(m, vp, [-1, -1], [1, 1], visible_only=False)
    assert everything.sum() == m.n_vertices
    # a lasso over the whole view agrees with the marquee
    square = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float) * 1.01
    assert np.array_equal(S.lasso(m, vp, square), sel)


def test_nearest_vertex():
    m = plane(5)
    assert S.nearest_vertex(m, m.vertices[7] + 0.01) == 7
    f = int(np.flatnonzero((m.faces == 7).any(axis=1))[0])
    assert S.nearest_vertex(m, m.vertices[7] + 0.01, face=f) == 7


def test_pick_hits_the_front_surface():
    m = plane(21)
    vp = S.perspective(60.0, 1.0, 0.01, 100.0) @ S.look_at([0.1, 0.0, 3.0], [0.1, 0.0, 0.0])
    hit = S.pick(m, vp, [0.0, 0.0])
    assert hit is not None
    face, point = hit
    np.testing.assert_allclose(point, [0.1, 0.0, 0.0], atol=1e-5)
    tri = m.vertices[m.faces[face]]
    assert tri[:, 0].min() - 1e-9 <= 0.1 <= tri[:, 0].max() + 1e-9
    assert S.pick(m, vp, [0.99, 0.99]) is None  # off the 2 x 2 plane
    # on a sphere the ray hits the near side
    ico = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    sph = Mesh(ico.vertices, ico.faces)
    vp = S.perspective(45.0, 1.0, 0.01, 100.0) @ S.look_at([0, 0, 4], [0, 0, 0])
    _, p = S.pick(sph, vp, [0.0, 0.0])
    assert p[2] > 0.98
