"""engine/record.py: a rig as plain data; stored weights are trusted only while they still describe it."""

from __future__ import annotations

import numpy as np
from falloff.engine import Deformer, Mesh
from falloff.engine.record import DeformerRecord, RigRecord

from .geometry import grid


def test_weights_are_trusted_only_with_a_matching_fingerprint_size_and_range():
    v, f, col, _ = grid(4, 4)
    mesh = Mesh(v, f)
    d = Deformer("d", focal=col == 0, falloff=(col > 0) & (col < 3), metric="edges")
    w = d.weights(mesh)
    fp = d.fingerprint()
    assert DeformerRecord(d, weights=w, fingerprint=fp).trusted_weights(16) is w
    assert DeformerRecord(d, weights=w).trusted_weights(16) is None  # no fingerprint
    assert DeformerRecord(d, weights=w, fingerprint=fp).trusted_weights(17) is None  # another mesh
    assert DeformerRecord(d, weights=np.full(16, 1.5), fingerprint=fp).trusted_weights(16) is None
    assert DeformerRecord(d, weights=np.full(16, np.nan), fingerprint=fp).trusted_weights(16) is None
    stale = DeformerRecord(d, weights=w, fingerprint=fp)
    d.falloff = (col > 0) & (col < 2)  # an edit after the weights were stored
    assert stale.trusted_weights(16) is None


def test_a_record_defaults_to_normalize_and_no_deformers():
    v, f, _, _ = grid(2, 2)
    r = RigRecord(Mesh(v, f))
    assert r.blend == "normalize" and r.deformers == () and r.blended is None
