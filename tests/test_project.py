"""engine/io/project.py: a rig's record written to and read from the SQLite project file, no Rig involved."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, ProjectFileError, Warp
from falloff.engine.io.project import project_info, read_blended, read_record, write_record
from falloff.engine.io.schema import MESH_SCHEMA
from falloff.engine.record import DeformerRecord, RigRecord

from .geometry import grid


def _record() -> RigRecord:
    v, f, col, row = grid(5, 5)
    mesh = Mesh(v, f, name="sheet")
    a = Deformer("a", focal=col == 0, falloff=(col > 0) & (col < 3), metric="edges")
    b = Deformer("b", focal=row == 4, falloff=(row > 1) & (row < 4), metric="space")
    wa, wb = a.weights(mesh), b.weights(mesh)
    blended = np.c_[wa, wb] / np.maximum(1.0, (wa + wb))[:, None]  # any matrix: the file stores what it is given
    return RigRecord(
        mesh,
        "anchor",
        (
            DeformerRecord(a, "#ff0000", False, True, wa, a.fingerprint()),
            DeformerRecord(b, "#00ff00", True, False, wb, b.fingerprint()),
        ),
        blended,
    )


def test_a_record_comes_back_as_it_was_written(tmp_path):
    rec = _record()
    p = tmp_path / "r.falloff"
    write_record(rec, p)
    back = read_record(p)
    assert back.blend == "anchor" and back.model.name == "sheet"
    np.testing.assert_array_equal(back.model.vertices, rec.model.vertices)
    np.testing.assert_array_equal(back.model.faces, rec.model.faces)
    for got, want in zip(back.deformers, rec.deformers, strict=True):
        assert (got.color, got.hidden, got.locked) == (want.color, want.hidden, want.locked)
        assert got.deformer.to_dict() == want.deformer.to_dict()
        np.testing.assert_array_equal(got.weights, want.weights)
        assert got.fingerprint == want.deformer.fingerprint()  # the checksum held
    w, names = read_blended(p)
    np.testing.assert_array_equal(w, rec.blended)
    assert names == ["a", "b"]
    assert project_info(p)["schema_version"] == MESH_SCHEMA


def test_a_record_without_weights_or_with_twin_names_is_refused_before_the_disk(tmp_path):
    rec = _record()
    p = tmp_path / "r.falloff"
    with pytest.raises(ProjectFileError, match="no weights"):
        write_record(RigRecord(rec.model, rec.blend, rec.deformers, None), p)
    twin = DeformerRecord(Deformer("a", focal=[0]), "#0000ff", False, False, rec.deformers[0].weights, "x")
    with pytest.raises(ProjectFileError, match="share a name"):
        write_record(RigRecord(rec.model, rec.blend, (*rec.deformers, twin), rec.blended), p)
    assert not p.exists()


def test_an_existing_file_that_is_not_a_project_is_kept_unless_overwritten(tmp_path):
    p = tmp_path / "notes.falloff"
    p.write_text("my notes")
    with pytest.raises(ProjectFileError, match="overwrite=True"):
        write_record(_record(), p)
    assert p.read_text() == "my notes"
    write_record(_record(), p, overwrite=True)
    assert read_record(p).blend == "anchor"


def test_a_deformer_with_the_exact_metric_saves_and_opens(tmp_path):
    v, f, col, row = grid(5, 5)
    mesh = Mesh(v, f, name="sheet")
    d = Deformer("x", focal=row == 4, falloff=(row > 0) & (row < 4), metric="exact geodesic", warp=Warp.linear())
    w = d.weights(mesh)
    p = tmp_path / "x.falloff"
    rec = DeformerRecord(d, "#ff0000", False, False, w, d.fingerprint())
    write_record(RigRecord(mesh, "normalize", (rec,), w[:, None]), p)
    got = read_record(p).deformers[0]
    assert got.deformer.metric == "exact"
    np.testing.assert_array_equal(got.deformer.weights(mesh), w)
    np.testing.assert_allclose(w, row / 4, atol=1e-12)  # a flat sheet: the straight-line fraction
