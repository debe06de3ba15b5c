"""Mesh: validation, loading, and the cached structures, checked against trimesh and by hand."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from falloff.engine import EmptyMeshError, FalloffError, Mesh, MeshError, MeshFileError
from falloff.engine.mesh import DegenerateFacesWarning

from .geometry import MESHES, grid

# Vertex and face counts from data/meshes/README.md (independent of our loader).
SHARED = {
    "woody": (694, 1267),
    "cow": (2903, 5804),
    "spot": (2930, 5856),
    "homer": (6002, 12000),
    "cheburashka": (6669, 13334),
    "fandisk": (6475, 12946),
    "stanford-bunny": (35947, 69451),
    "ogre": (62194, 124008),
}


def test_square_from_arrays():
    m = Mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    assert m.n_vertices == 4 and m.n_faces == 2
    assert m.vertices.dtype == np.float64 and m.faces.dtype == np.int64
    assert sorted(map(tuple, m.edges.tolist())) == [(0, 1), (0, 2), (0, 3), (1, 2), (2, 3)]
    assert np.allclose(sorted(m.edge_lengths), [1, 1, 1, 1, np.sqrt(2)])
    assert sorted(m.neighbors(0).tolist()) == [1, 2, 3]
    assert len(m.boundary_edges) == 4
    assert np.allclose(m.face_areas, 0.5)
    assert np.allclose(m.face_normals, [0, 0, 1])
    assert m.n_components == 1


def test_quads_and_ngons_are_triangulated():
    quad = Mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    assert quad.n_faces == 2 and np.isclose(quad.face_areas.sum(), 1.0)
    # a pentagon and a triangle in one ragged list
    V = [[np.cos(t), np.sin(t), 0] for t in np.linspace(0, 2 * np.pi, 6)[:-1]] + [[0, 0, 1]]
    m = Mesh(V, [[0, 1, 2, 3, 4], [0, 1, 5]])
    assert m.n_faces == 4
    pentagon_area = 0.5 * 5 * np.sin(2 * np.pi / 5)
    assert np.isclose(m.face_areas[:3].sum(), pentagon_area)


@pytest.mark.parametrize(
    "vertices, faces, error, words",
    [
        ([], [], EmptyMeshError, "no vertices"),
        ([[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]], [[0, 1, 2]], MeshError, "NaN"),
        ([[0, 0, 0], [np.inf, 0, 0], [0, 1, 0]], [[0, 1, 2]], MeshError, "infinite"),
        ([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], MeshError, "shape"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 3]], MeshError, "vertex 3"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, -1, 2]], MeshError, "vertex -1"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1]], MeshError, "faces"),
        ([["a", 0, 0]], [], MeshError, "numbers"),
    ],
)
def test_bad_geometry_is_a_clear_error(vertices, faces, error, words):
    with pytest.raises(error, match=words):
        Mesh(vertices, faces)


def test_errors_are_falloff_errors_and_builtin_errors():
    with pytest.raises(FalloffError):
        Mesh([], [])
    with pytest.raises(ValueError):
        Mesh([[np.nan, 0, 0]], [])


def test_degenerate_faces_are_reported():
    V = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]]
    with pytest.warns(DegenerateFacesWarning, match="1 zero-area"):
        m = Mesh(V, [[0, 1, 2], [0, 1, 3]])
    assert m.degenerate_faces.tolist() == [0]


def test_point_cloud_has_no_faces():
    m = Mesh(np.random.default_rng(0).random((10, 3)))
    assert m.n_faces == 0 and len(m.edges) == 0 and m.n_components == 10


@pytest.mark.parametrize("name", sorted(SHARED))
def test_shared_meshes_load_in_file_order(name):
    m = Mesh.load(MESHES / f"{name}.obj")
    assert (m.n_vertices, m.n_faces) == SHARED[name]
    # vertex order is the file's: compare with the OBJ's own "v" lines
    with open(MESHES / f"{name}.obj") as fh:
        first = next(line for line in fh if line.startswith("v "))
    assert np.allclose(m.vertices[0], [float(x) for x in first.split()[1:4]])
    assert m.name == name


def test_edges_and_components_agree_with_trimesh():
    m = Mesh.load(MESHES / "ogre.obj")
    tm = trimesh.Trimesh(m.vertices, m.faces, process=False)
    assert len(m.edges) == len(tm.edges_unique)
    assert m.n_components == 44  # data/meshes README and GEODESICS.md: ogre has 44 parts
    assert len(m.degenerate_faces) == 4
    bunny = Mesh.load(MESHES / "stanford-bunny.obj")
    assert len(bunny.boundary_edges) > 0  # the bunny is open (holes)


def test_graph_is_symmetric_with_edge_lengths():
    V, F, _, _ = grid(4, 5)
    m = Mesh(V, F)
    g = m.graph
    assert (g != g.T).nnz == 0
    i, j = m.edges[0]
    assert np.isclose(g[i, j], np.linalg.norm(V[i] - V[j]))


def test_example_mesh_ships_with_the_package():
    m = Mesh.example("spot")
    assert (m.n_vertices, m.n_faces) == SHARED["spot"]
    with pytest.raises(MeshFileError, match="spot"):
        Mesh.example("nope")


def test_load_errors(tmp_path):
    with pytest.raises(MeshFileError, match="no mesh file"):
        Mesh.load(tmp_path / "missing.obj")
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(MeshFileError, match="unknown mesh format"):
        Mesh.load(tmp_path / "notes.txt")
    (tmp_path / "garbage.ply").write_bytes(b"ply\nformat nonsense\n\x00\x01\x02")
    with pytest.raises((MeshFileError, EmptyMeshError)):
        Mesh.load(tmp_path / "garbage.ply")
    (tmp_path / "empty.obj").write_text("# nothing here\n")
    with pytest.raises((MeshFileError, EmptyMeshError)):
        Mesh.load(tmp_path / "empty.obj")


@pytest.mark.parametrize("ext", ["ply", "stl", "off", "glb"])
def test_other_formats_round_trip_through_trimesh(tmp_path, ext):
    V, F, _, _ = grid(5, 4)
    tm = trimesh.Trimesh(V, F, process=False)
    path = tmp_path / f"grid.{ext}"
    tm.export(path)
    m = Mesh.load(path)
    # STL stores triangle soup: compare surface area, which any vertex ordering keeps
    assert np.isclose(m.face_areas.sum(), 1.0)


def test_trimesh_and_open3d_bridges():
    V, F, _, _ = grid(3, 3)
    m = Mesh(V, F)
    assert np.array_equal(Mesh.from_trimesh(m.to_trimesh()).faces, F)
    back = Mesh.from_open3d(m.to_open3d())
    assert np.allclose(back.vertices, V) and np.array_equal(back.faces, F)


def test_check_and_clean_duplicated_vertices():
    # two triangles that share an edge geometrically but not by index
    V = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    m = Mesh(V, [[0, 1, 2], [3, 5, 4]])
    report = m.report()
    assert report["duplicated_vertices"] == 2 and report["components"] == 2
    clean, index_map = m.cleaned()
    assert clean.n_vertices == 4 and clean.n_components == 1
    assert np.allclose(clean.vertices[index_map], m.vertices)
