"""engine/meshfile.py: mesh files read with their vertices in file order, and held to what they declare."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import EmptyMeshError, MeshFileError
from falloff.engine.meshfile import READABLE, check_mesh_bytes, read_mesh_file

OBJ = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4\nf 1 4 3\n"


def test_an_obj_keeps_its_vertex_order_and_faces(tmp_path):
    p = tmp_path / "q.obj"
    p.write_bytes(OBJ)
    v, f = read_mesh_file(p)
    np.testing.assert_array_equal(v, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    np.testing.assert_array_equal(f, [[0, 1, 3], [0, 3, 2]])  # 1-based in the file


def test_missing_unknown_and_empty_files_say_what_is_wrong(tmp_path):
    with pytest.raises(MeshFileError, match="check the path"):
        read_mesh_file(tmp_path / "none.obj")
    (tmp_path / "a.xyz").write_bytes(b"1 2 3\n")
    with pytest.raises(MeshFileError, match=", ".join(READABLE)):
        read_mesh_file(tmp_path / "a.xyz")
    (tmp_path / "e.off").write_bytes(b"OFF\n0 0 0\n")
    with pytest.raises(EmptyMeshError, match="no vertices"):
        read_mesh_file(tmp_path / "e.off")


def test_an_off_file_cut_short_is_refused_before_parsing():
    whole = b"OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n"
    check_mesh_bytes(whole, ".off", "ok.off")
    with pytest.raises(MeshFileError, match="cut.off"):
        check_mesh_bytes(whole[:-8], ".off", "cut.off")
