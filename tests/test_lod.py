"""engine/lod.py: the drawn level of detail and vertex normals, checked by hand geometry and against Mesh."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Mesh, MeshError
from falloff.engine.lod import level_of_detail, vertex_normals

from .geometry import MESHES, grid, icosphere


def test_a_mesh_within_the_budget_is_drawn_whole():
    V, F = icosphere(3)
    lod = level_of_detail(Mesh(V, F), len(F))
    assert not lod.reduced
    np.testing.assert_array_equal(lod.vertices, np.arange(len(V)))
    np.testing.assert_array_equal(lod.faces, F)
    assert not level_of_detail(Mesh(V, F), None).reduced


def test_a_sphere_keeps_its_shape_orientation_and_own_vertices():
    V, F = icosphere(5)  # 20,480 faces
    lod = level_of_detail(Mesh(V, F), 4000)
    assert lod.reduced and 1000 < len(lod.faces) <= 4000
    assert len(np.unique(lod.vertices)) == len(lod.vertices)  # each original vertex once
    P = V[lod.vertices]  # drawn vertices are the sphere's own, so on the unit sphere
    tri = P[lod.faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    # outward, as trimesh's icosphere faces are: all but slivers point away from the centre
    areas = 0.5 * np.linalg.norm(cross, axis=1)
    inward = np.einsum("ij,ij->i", cross, tri.mean(axis=1)) <= 0
    assert areas[inward].sum() < 1e-4 * areas.sum()
    # the area of the inscribed polyhedron: the sphere's 4 pi to 1 % (no holes, no double layers)
    assert 0.99 * 4 * np.pi < areas.sum() < 1.01 * 4 * np.pi
    # every original vertex is near a drawn one (no region of the sphere is lost)
    d = np.linalg.norm(V[:, None, :] - P[None, :, :], axis=2).min(axis=1)
    assert d.max() < 4 * np.sqrt(4 * np.pi / len(lod.faces))


def test_close_parts_are_never_joined():
    # two flat 30 x 30 grids 1/100 apart: any grid cell the budget allows is wider than the gap
    V, F, _, _ = grid(30, 30)
    V2 = V + [0.0, 0.0, 0.01]
    mesh = Mesh(np.vstack([V, V2]), np.vstack([F, F + len(V)]))
    lod = level_of_detail(mesh, 400)
    assert lod.reduced and len(lod.faces) <= 400
    part = (lod.vertices >= len(V)).astype(int)[lod.faces]
    assert np.all(part.min(axis=1) == part.max(axis=1)), "a drawn face joins the two grids"
    assert set(part[:, 0]) == {0, 1}  # both grids are drawn


def test_bad_budget_names_the_fix():
    V, F, _, _ = grid(4, 4)
    with pytest.raises(MeshError, match="None: draw every face"):
        level_of_detail(Mesh(V, F), 0)


def test_vertex_normals_by_hand_and_as_mesh():
    V, F, _, _ = grid(5, 4)
    n = vertex_normals(V, F)  # a flat grid in z = 0, faces counter-clockwise seen from +z
    np.testing.assert_allclose(n, np.tile([0.0, 0.0, 1.0], (len(V), 1)), atol=1e-12)
    mesh = Mesh.load(MESHES / "homer.obj")
    np.testing.assert_allclose(vertex_normals(mesh.vertices, mesh.faces), mesh.vertex_normals, atol=1e-12)
    lone = vertex_normals(np.vstack([V, [[9.0, 9.0, 9.0]]]), F)  # a vertex no face touches
    np.testing.assert_array_equal(lone[-1], 0.0)
