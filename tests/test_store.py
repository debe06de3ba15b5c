"""The SQLite project file (engine/store.py): bit-exact round trips, resaves, stale weights, overwriting.

Killed, concurrent and locked saves are in tests/hardening/test_save_faults.py; damaged and
hostile files in tests/hardening/test_project_files.py.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from falloff.engine import ProjectFileError, Rig, store

from .rigs import assert_same_rig, every_field_rig


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> tuple[Rig, Path]:
    rig = every_field_rig()
    path = tmp_path_factory.mktemp("store") / "face.falloff"
    rig.save(path)
    return rig, path


# ---------------------------------------------------------------------------- round trip


def test_round_trip_is_bit_exact(saved):
    rig, path = saved
    back = Rig.open(path)
    assert back.stats["computed"] == 0
    assert_same_rig(rig, back)
    assert back.stats["computed"] == 0  # the saved weights were used, nothing recomputed
    assert not back.can_undo


def test_saved_weights_are_raw_float64_blobs(saved):
    rig, path = saved
    con = sqlite3.connect(path)
    try:
        rows, cols, blob = con.execute("SELECT n_rows, n_cols, weights FROM blended").fetchone()
        assert (rows, cols) == rig.weights().shape
        assert np.frombuffer(blob, "<f8").reshape(rows, cols).tobytes() == rig.weights().tobytes()
        meta = dict(con.execute("SELECT key, value FROM meta"))
        assert meta["format"] == "falloff-project" and meta["schema_version"] == str(store.MESH_SCHEMA)
        specs = [json.loads(s) for (s,) in con.execute("SELECT spec FROM deformers ORDER BY ord")]
        assert [s["name"] for s in specs] == rig.names
    finally:
        con.close()
    w, names = store.read_blended(path)
    assert names == rig.names and w.tobytes() == rig.weights().tobytes()
    assert store.project_info(path)["schema_version"] == store.MESH_SCHEMA  # older falloff opens it


def test_resave_and_edit_after_open(saved, tmp_path):
    rig, path = saved
    back = Rig.open(path)
    back.set_regions("left1", focal=[0, 9])
    back.undo()
    second = tmp_path / "again.falloff"
    back.save(second)
    assert_same_rig(rig, Rig.open(second))


def test_stale_weights_are_recomputed(saved, tmp_path):
    rig, path = saved
    copy = tmp_path / "stale.falloff"
    copy.write_bytes(path.read_bytes())
    con = sqlite3.connect(copy)
    con.execute("UPDATE deformers SET fingerprint = 'old' WHERE name = 'wire'")
    con.commit()
    con.close()
    back = Rig.open(copy)
    assert back.weights().tobytes() == rig.weights().tobytes()
    assert back.stats["computed"] == 1


# ------------------------------------------------------------------------- overwriting


def test_refuses_to_overwrite_what_is_not_ours(tmp_path):
    rig = every_field_rig()
    notes = tmp_path / "notes.falloff"
    notes.write_text("my notes")
    with pytest.raises(ProjectFileError, match="refusing to overwrite"):
        rig.save(notes)
    assert notes.read_text() == "my notes"
    rig.save(notes, overwrite=True)
    assert_same_rig(rig, Rig.open(notes))
    # A project from a newer schema is not replaced by an older one either.
    con = sqlite3.connect(notes)
    con.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    con.commit()
    con.close()
    with pytest.raises(ProjectFileError, match="newer"):
        rig.save(notes)
    with pytest.raises(ProjectFileError, match="does not exist"):
        rig.save(tmp_path / "missing" / "x.falloff")
