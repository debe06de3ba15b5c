"""engine/lod.py: the drawn level of detail and vertex normals, checked by hand geometry and against Mesh."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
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


# -- closed in, closed out: the drawn surface of a watertight mesh has no hole ------------------


def _one_sided_edges(faces: np.ndarray) -> np.ndarray:
    """Edges (e, 2) used by exactly one face, found by trimesh's own edge grouping (a peer)."""
    edges = trimesh.geometry.faces_to_edges(np.asarray(faces)).copy()
    edges.sort(axis=1)
    return edges[trimesh.grouping.group_rows(edges, require_count=1)]


def _boundary_loops(faces: np.ndarray) -> int:
    """How many closed loops the one-sided edges make (connected pieces of the boundary graph)."""
    edges = _one_sided_edges(faces)
    return len(trimesh.graph.connected_components(edges, min_len=1)) if len(edges) else 0


def _bumpy_cigar() -> tuple[np.ndarray, np.ndarray]:
    """A closed icosphere(6) stretched 3 : 1 : 0.4 with bumps: thin, elongated, wavy."""
    V, F = icosphere(6)
    bumps = 1.0 + 0.15 * np.sin(7.0 * V[:, 0]) * np.cos(5.0 * V[:, 1]) * np.sin(3.0 * V[:, 2] + 1.0)
    return V * bumps[:, None] * [3.0, 1.0, 0.4], F


def _closed_meshes() -> dict[str, Mesh]:
    V6, F6 = icosphere(6)
    V7, F7 = icosphere(7)
    meshes = {"icosphere6": Mesh(V6, F6), "icosphere7": Mesh(V7, F7), "bumpy cigar": Mesh(*_bumpy_cigar())}
    for name in ("spot.obj", "homer.obj", "cow.obj", "fandisk.obj"):
        meshes[name] = Mesh.load(MESHES / name)
    return meshes


@pytest.fixture(scope="module")
def closed_meshes() -> dict[str, Mesh]:
    return _closed_meshes()


def _check_drawn_surface(mesh: Mesh, budget: int):
    """The LOD's own invariants: budget, original vertices, outward faces; returns it."""
    lod = level_of_detail(mesh, budget)
    assert lod.reduced and 0 < len(lod.faces) <= budget
    # every drawn vertex is one of the mesh's own, once; every face corner is a drawn vertex
    assert lod.vertices.min() >= 0 and lod.vertices.max() < mesh.n_vertices
    assert len(np.unique(lod.vertices)) == len(lod.vertices)
    assert lod.faces.min() >= 0 and lod.faces.max() < len(lod.vertices)
    # wound as the model: a drawn face's normal points the way the model's surface does at its
    # corners (the model's own vertex normals), for nearly all of the drawn area
    tri = np.asarray(mesh.vertices)[lod.vertices][lod.faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    along = np.einsum("ij,ij->i", cross, np.asarray(mesh.vertex_normals)[lod.vertices][lod.faces].sum(axis=1))
    area = np.linalg.norm(cross, axis=1)
    assert area[along > 0].sum() > 0.98 * area.sum()
    return lod


CLOSED = ["icosphere6", "icosphere7", "bumpy cigar", "spot.obj", "homer.obj", "cow.obj", "fandisk.obj"]


@pytest.mark.parametrize("name", CLOSED)
def test_a_closed_mesh_is_drawn_closed(closed_meshes, name):
    mesh = closed_meshes[name]
    # the input is watertight by a peer's judgement, so any one-sided drawn edge is a hole we cut
    assert trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).is_watertight
    for budget in (mesh.n_faces // 40, mesh.n_faces // 12, mesh.n_faces // 4, mesh.n_faces // 2):
        if budget < 100:
            continue
        lod = _check_drawn_surface(mesh, budget)
        holes = _one_sided_edges(lod.faces)
        assert len(holes) == 0, f"{name} at {budget} faces: {len(holes)} one-sided edges"


@pytest.mark.parametrize("name", ["stanford-bunny.obj", "ogre.obj"])
def test_an_open_mesh_keeps_its_own_boundary_and_no_new_hole(name):
    mesh = Mesh.load(MESHES / name)
    loops = _boundary_loops(mesh.faces)
    assert loops > 0  # open, by the same count (the bunny's holes at its base, the ogre's cuts)
    for budget in (mesh.n_faces // 40, mesh.n_faces // 12, mesh.n_faces // 4):
        lod = _check_drawn_surface(mesh, budget)
        assert _boundary_loops(lod.faces) <= loops, f"{name} at {budget} faces: a hole the model does not have"


def test_a_sheet_keeps_its_one_rim():
    # a flat 120 x 120 grid: one boundary loop, its square rim; the LOD keeps exactly that one
    V, F, _, _ = grid(120, 120)
    mesh = Mesh(V, F)
    assert _boundary_loops(F) == 1
    for budget in (800, 4000, 12000):
        lod = _check_drawn_surface(mesh, budget)
        assert _boundary_loops(lod.faces) == 1
        rim = np.unique(_one_sided_edges(lod.faces))
        P = V[lod.vertices[rim]]
        # a rim vertex stands for a grid cell on the square's edge, so it lies within a cell of it;
        # f faces over a flat unit square mean cells of side about sqrt(2 / f) (two faces a cell)
        cell = np.sqrt(2.0 / len(lod.faces))
        to_edge = np.minimum(np.minimum(P[:, 0], 1 - P[:, 0]), np.minimum(P[:, 1], 1 - P[:, 1]))
        assert to_edge.max() < 1.5 * cell


@pytest.mark.parametrize("subdivisions", [6, 7])
def test_no_wall_stands_up_on_a_sphere(subdivisions):
    # kept vertices on one great circle (an icosphere has many) make a sliver standing upright
    # between a chord and the vertex above it: no hole, but its back is seen and drawn dark (the
    # specks on the 655k sphere). A face of a polyhedron inscribed in the unit sphere with cells
    # this small lies along it: its normal within 60 degrees of the radius through its centre.
    V, F = icosphere(subdivisions)
    mesh = Mesh(V, F)
    for budget in (len(F) // 40, len(F) // 12, len(F) // 4):
        lod = _check_drawn_surface(mesh, budget)
        tri = V[lod.vertices][lod.faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        c = tri.mean(axis=1)
        cos = np.einsum("ij,ij->i", n, c) / (np.linalg.norm(n, axis=1) * np.linalg.norm(c, axis=1))
        assert np.sum(cos < 0.5) == 0, f"{np.sum(cos < 0.5)} upright faces at {budget}"
        assert len(_one_sided_edges(lod.faces)) == 0
