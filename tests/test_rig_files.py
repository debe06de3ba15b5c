"""engine/rig_files.py: a rig to and from its record, project files, exports and imported weights."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, Rig, RigError
from falloff.engine.export import read_weights, write_npz

from .geometry import grid


def _rig() -> Rig:
    v, f, col, row = grid(6, 6)
    rig = Rig(Mesh(v, f, name="sheet"), blend="anchor")
    rig.add(Deformer("a", focal=col == 0, falloff=(col > 0) & (col < 3), metric="edges"), color="#112233")
    rig.add(Deformer("b", focal=row == 5, falloff=(row > 1) & (row < 5), metric="edges"), locked=True)
    return rig


def test_the_record_round_trip_keeps_everything_and_computes_nothing():
    rig = _rig()
    rec = rig.to_record()
    assert [r.deformer.name for r in rec.deformers] == ["a", "b"] and rec.blend == "anchor"
    np.testing.assert_array_equal(rec.blended, rig.weights())
    copies = rec.__class__(
        rec.model,
        rec.blend,
        tuple(
            r.__class__(r.deformer.copy(), r.color, r.hidden, r.locked, r.weights, r.fingerprint) for r in rec.deformers
        ),
    )
    back = Rig.from_record(copies)
    assert back.colors[0] == "#112233" and back.locked == [False, True] and not back.can_undo
    np.testing.assert_array_equal(back.weights(), rig.weights())
    assert back.stats["computed"] == 0  # the stored weights still match their deformers


def test_a_record_without_weights_holds_no_matrix():
    rec = _rig().to_record(weights=False)
    assert rec.blended is None and all(r.weights is None for r in rec.deformers)


def test_export_weights_by_extension_and_import_them_back(tmp_path):
    rig = _rig()
    rig.export_weights(tmp_path / "w.npz")
    w, names = read_weights(tmp_path / "w.npz")
    np.testing.assert_array_equal(w, rig.weights())
    assert names == ["a", "b"]
    other = Rig(rig.mesh)
    with pytest.raises(RigError, match="create=True"):
        other.import_weights(tmp_path / "w.npz")
    assert other.import_weights(tmp_path / "w.npz", create=True) == ["a", "b"]
    np.testing.assert_array_equal(other.raw_weights(), np.clip(w, 0, 1))
    assert other.history == ["import w.npz"]  # one undo step, the new deformers included


def test_importing_into_a_locked_deformer_is_refused(tmp_path):
    rig = _rig()
    write_npz(tmp_path / "b.npz", np.zeros((rig.mesh.n_vertices, 1)), ["b"])
    with pytest.raises(RigError, match="locked"):
        rig.import_weights(tmp_path / "b.npz")
