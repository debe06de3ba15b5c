"""``controls/surface.py``: patch controls and closest points on triangles (trimesh the peer)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from falloff.engine import ControlError
from falloff.engine.controls import SurfaceControl, closest_points_on_triangles

from .geometry import QUAD_F, QUAD_V, cloud

POINTS = cloud()

def test_surface_identity_and_translation():
    c = SurfaceControl(QUAD_V, QUAD_F)
    assert np.array_equal(c.deform(POINTS), POINTS)
    c.translate((0.5, 0.5, 0.5))
    np.testing.assert_allclose(c.deform(POINTS), POINTS + 0.5, atol=1e-12)
    np.testing.assert_allclose(c.position, [0.5, 0.5, 0.0])


def test_surface_points_follow_barycentric_displacement():
    deformed = QUAD_V.copy()
    deformed[2] += [0.0, 0.0, 1.0]  # lift corner (1, 1)
    c = SurfaceControl(QUAD_V, QUAD_F, deformed)
    # Above triangle (0, 1, 2) at (0.75, 0.25): barycentric weight of corner 2 is y = 0.25.
    # Above triangle (0, 2, 3) at (0.25, 0.75): weight of corner 2 is x = 0.25.
    # Beyond the patch at (2, 2, 3): closest point is corner 2 itself -> full displacement.
    # Beyond edge x = 1 at (3, 0.5, 0): closest point (1, 0.5) on edge 1-2 -> 0.5.
    p = np.array([[0.75, 0.25, 2.0], [0.25, 0.75, -1.0], [2.0, 2.0, 3.0], [3.0, 0.5, 0.0]])
    expect = p + np.array([[0, 0, 0.25], [0, 0, 0.25], [0, 0, 1.0], [0, 0, 0.5]])
    np.testing.assert_allclose(c.deform(p), expect, atol=1e-12)


def test_closest_points_on_triangles_matches_trimesh():
    tri = np.random.default_rng(4).uniform(-1, 1, size=(12, 3, 3))
    face, bary = closest_points_on_triangles(POINTS, tri)
    assert np.all(bary >= 0) and np.allclose(bary.sum(axis=1), 1.0)
    mine = np.einsum("pk,pkc->pc", bary, tri[face])
    # trimesh's per-triangle closest point, then the nearest over all triangles.
    best = np.full(len(POINTS), np.inf)
    for f in range(len(tri)):
        cp = trimesh.triangles.closest_point(np.repeat(tri[f : f + 1], len(POINTS), axis=0), POINTS)
        best = np.minimum(best, np.linalg.norm(cp - POINTS, axis=1))
    np.testing.assert_allclose(np.linalg.norm(mine - POINTS, axis=1), best, atol=1e-9)


def test_surface_rejects_bad_input():
    with pytest.raises(ControlError, match="index"):
        SurfaceControl(QUAD_V, [[0, 1, 9]])
    with pytest.raises(ControlError):
        SurfaceControl(QUAD_V, [[0.5, 1, 2]])
    with pytest.raises(ControlError):
        SurfaceControl(QUAD_V, QUAD_F, QUAD_V[:3])


def test_tree_narrowed_search_equals_brute_force():
    # 60,000 points x 40 triangles is past the 2,000,000 pairs where a KD-tree narrows the search;
    # 3,000 points at a time stay below it and are compared with every triangle.
    tri = np.random.default_rng(3).uniform(-1, 1, size=(40, 3, 3))
    pts = np.random.default_rng(2).uniform(-3, 3, size=(60_000, 3))
    tree = closest_points_on_triangles(pts, tri)
    for start in range(0, len(pts), 3000):
        face, bary = closest_points_on_triangles(pts[start : start + 3000], tri)
        np.testing.assert_array_equal(tree[0][start : start + 3000], face)
        np.testing.assert_array_equal(tree[1][start : start + 3000], bary)
