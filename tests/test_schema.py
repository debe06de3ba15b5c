"""engine/io/schema.py: the project file's schema, its cell codecs, and the one way a reader opens a file."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, ProjectFileError, Rig
from falloff.engine.io import schema

from .geometry import grid


def _project(tmp_path):
    v, f, col, _row = grid(5, 5)
    rig = Rig(Mesh(v, f, name="sheet"), [Deformer("a", focal=col < 1, falloff=(col >= 1) & (col < 3), metric="edges")])
    p = tmp_path / "p.falloff"
    rig.save(p)
    return p


def test_encode_then_decode_gives_the_array_back_and_a_wrong_size_is_refused():
    a = np.arange(12, dtype=np.float64).reshape(4, 3) / 7.0
    blob = schema.encode_array(a, "<f8")
    assert len(blob) == 12 * 8
    np.testing.assert_array_equal(schema.decode_array(blob, "<f8", (4, 3), "x", "f"), a)
    with pytest.raises(ProjectFileError, match="should hold 96 bytes"):
        schema.decode_array(blob[:-8] + b"", "<f8", (4, 3), "x", "f")
    with pytest.raises(ProjectFileError, match="not a binary blob"):
        schema.decode_array("text", "<f8", (1,), "x", "f")
    with pytest.raises(ProjectFileError, match="invalid declared size"):
        schema.decode_array(blob, "<f8", (-1, 3), "x", "f")


def test_opened_yields_the_meta_table_of_a_sound_file(tmp_path):
    p = _project(tmp_path)
    with schema.opened(p) as (con, meta):
        assert meta["format"] == schema.FORMAT
        assert meta["schema_version"] == schema.MESH_SCHEMA  # a mesh project stays readable by older falloff
        (n,) = schema.one_row(con, "SELECT n_vertices FROM mesh", "mesh", str(p))
        assert n == 25


def test_opened_refuses_a_view_the_writer_never_makes(tmp_path):
    p = _project(tmp_path)
    con = sqlite3.connect(p)
    con.execute("CREATE VIEW v AS SELECT 1")
    con.commit()
    con.close()
    with pytest.raises(ProjectFileError, match="never writes"), schema.opened(p):
        pass


def test_opened_turns_sqlite_errors_in_the_block_into_project_file_errors(tmp_path):
    p = _project(tmp_path)
    with pytest.raises(ProjectFileError, match="damaged"), schema.opened(p) as (con, _meta):
        con.execute("SELECT nothing FROM nowhere")


@pytest.mark.parametrize(
    ("content", "words"),
    [
        (b"", "empty"),
        (b"hello world" * 20, "not an SQLite database"),
        (b"SQLite format 3\x00" + b"\x00" * 20, "truncated"),
    ],
)
def test_check_header_names_what_is_wrong(tmp_path, content, words):
    p = tmp_path / "bad.falloff"
    p.write_bytes(content)
    with pytest.raises(ProjectFileError, match=words):
        schema.check_header(str(p))


def test_text_cells_are_text_of_bounded_length():
    assert schema.text_cell("ab", "a name", "f") == "ab"
    with pytest.raises(ProjectFileError, match="must be text"):
        schema.text_cell(b"ab", "a name", "f")
    with pytest.raises(ProjectFileError, match="3 characters long"):
        schema.text_cell("abc", "a name", "f", limit=2)
