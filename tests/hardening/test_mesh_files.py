"""Malformed mesh files (OBJ, PLY, STL, OFF, GLB): a clear MeshFileError, or the whole mesh.

Missing, empty, garbage, damaged lines (issue 14 items 6 and 24), files cut short anywhere: the
load fails naming the file and the line, or loads everything the file declares, never less.
"""

from __future__ import annotations

import warnings

import pytest
import trimesh
from falloff.engine import FalloffError, Mesh, MeshError, MeshFileError

from ..processes import deadline


@pytest.mark.parametrize(
    "name, content, error, words",
    [
        ("none.obj", None, MeshFileError, ("no mesh file", "check the path")),
        ("x.fbx", b"", MeshFileError, ("unknown mesh format", ".obj")),
        ("empty.obj", b"", FalloffError, ("empty",)),
        ("garbage.ply", b"\x00\xff" * 100, MeshFileError, ("cannot be read",)),
        ("nan.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", MeshError, ("nan.obj", "nan")),
        (
            "huge.ply",
            b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
            b"property float y\nproperty float z\nend_header\n" + b"\0" * 24,
            MeshFileError,
            ("cannot be read",),
        ),
        (
            "bad.stl",
            b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0\nendloop\nendfacet\nendsolid\n",
            FalloffError,
            ("bad.stl",),
        ),
        ("bad.glb", b"glTF\x02\x00\x00\x00" + b"\xff" * 40, MeshFileError, ("bad.glb",)),
    ],
    ids=[
        "missing",
        "unknown-format",
        "empty-file",
        "garbage",
        "nan-vertex",
        "declares-4e9-vertices",
        "broken-stl",
        "broken-glb",
    ],
)
def test_bad_mesh_files(tmp_path, name, content, error, words, raises):
    p = tmp_path / name
    if content is not None:
        p.write_bytes(content)
    with warnings.catch_warnings(), deadline(20):
        warnings.simplefilter("ignore")
        with raises(error, *words):
            Mesh.load(p)


def test_a_folder_is_not_a_mesh(tmp_path, raises):
    (tmp_path / "d.obj").mkdir()
    with raises(MeshFileError, "no mesh file"):
        Mesh.load(tmp_path / "d.obj")


def test_vertex_only_file_loads_as_a_point_cloud(tmp_path):
    p = tmp_path / "cloud.obj"
    p.write_text("".join(f"v {x} 0 0\n" for x in range(5)))
    m = Mesh.load(p)
    assert m.n_vertices == 5 and m.n_faces == 0


# -------------------------------------------------------------- damaged OBJ lines (items 6, 24)


@pytest.mark.parametrize(
    "text, words",
    [
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", ("index 0", "start at 1")),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", ("index 0",)),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", ("2 vertices",)),
        (b"v 0 0 0\nv 1 0 0\nv 0 1", ("line 3", "three numbers")),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", ("'x'",)),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ("bad.obj", "cannot be read", "vertex 4", "3 vertices")),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", ("vertex -4",)),
        (b"v 0 0 0\nv 1 0 0\nv 0 1j 0\nf 1 2 3\n", ("three numbers",)),
    ],
    ids=[
        "face-index-0",
        "face-index-0-first",
        "two-vertex-face",
        "cut-mid-vertex",
        "not-an-index",
        "beyond-the-vertices",
        "relative-beyond",
        "complex-coordinate",
    ],  # fmt: skip
)
def test_damaged_obj_files(tmp_path, text, words):
    """Items 6 and 24: damaged OBJ lines are errors naming the line (index 0 was a warning)."""
    p = tmp_path / "bad.obj"
    p.write_bytes(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # and no DegenerateFacesWarning on the way
        with pytest.raises(MeshFileError) as info:
            Mesh.load(p)
    for w in words:
        assert w in str(info.value), str(info.value)


def test_valid_obj_variants_still_load(tmp_path):
    """Items 6 and 24: relative indices, vt/vn references, comment lines and quads are fine."""
    p = tmp_path / "ok.obj"
    p.write_bytes(b"# c\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf -4/1 -3//1 -2/1/1 -1\n")
    m = Mesh.load(p)
    assert (m.n_vertices, m.n_faces) == (4, 2)


# --------------------------------------------------------------------------- cut short (item 6)


def _icosphere(subdivisions: int = 1) -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions)


@pytest.mark.parametrize("fmt", ["ply", "off"])
def test_text_meshes_cut_short_never_load_smaller(tmp_path, fmt):
    """Item 6: an ASCII PLY or OFF cut anywhere either fails or loads whole (all it declares)."""
    m = _icosphere(1)
    data = (
        trimesh.exchange.ply.export_ply(m, encoding="ascii")
        if fmt == "ply"
        else trimesh.exchange.off.export_off(m).encode()
    )
    body = data.index(b"end_header") + 11 if fmt == "ply" else data.index(b"\n", 4) + 1
    p = tmp_path / f"cut.{fmt}"
    cuts = sorted({*range(body, len(data), 7), *[i + 1 for i in range(body, len(data)) if data[i] == 10]})
    loaded = failed = 0
    for cut in cuts:
        p.write_bytes(data[:cut])
        try:
            got = Mesh.load(p)
        except MeshFileError as exc:
            assert "cut short" in str(exc) or "damaged" in str(exc), str(exc)
            failed += 1
        else:  # only cuts inside the final line's trailing characters can still be whole
            assert (got.n_vertices, got.n_faces) == (len(m.vertices), len(m.faces)), cut
            loaded += 1
    assert failed > 0.9 * len(cuts)


@pytest.mark.parametrize("fmt", ["ply", "stl", "glb"])
def test_binary_meshes_cut_short_never_load_smaller(tmp_path, fmt):
    """Item 6: binary PLY, STL and GLB cut anywhere fail with MeshFileError or load whole."""
    m = _icosphere(1)
    data = {
        "ply": lambda: trimesh.exchange.ply.export_ply(m, encoding="binary"),
        "stl": lambda: trimesh.exchange.stl.export_stl(m),
        "glb": lambda: trimesh.exchange.gltf.export_glb(trimesh.Scene(m)),
    }[fmt]()
    p = tmp_path / f"cut.{fmt}"
    for cut in range(0, len(data), 13):
        p.write_bytes(data[:cut])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                got = Mesh.load(p)
            except FalloffError:
                continue
        assert (got.n_vertices, got.n_faces) == (len(m.vertices), len(m.faces)), cut
