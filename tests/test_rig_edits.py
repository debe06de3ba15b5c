"""engine/rig_edits.py: each edit of a deformer's inputs or weights is checked, refused when locked, one undo step."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, RegionError, Rig, RigError, Warp
from falloff.engine.controls import MatrixControl

from .geometry import grid


@pytest.fixture
def rig() -> Rig:
    v, f, col, _ = grid(7, 7)
    return Rig(Mesh(v, f, name="sheet"), [Deformer("d", focal=col == 0, falloff=(col > 0) & (col < 4), metric="edges")])


def test_painting_a_region_is_one_undo_step(rig):
    d = rig["d"]
    before = (d.focal.copy(), d.falloff.copy())
    moved = d.falloff[:3]
    rig.paint_region("d", moved, "focal")
    assert set(moved) <= set(d.focal) and not set(moved) & set(d.falloff)
    rig.undo()
    np.testing.assert_array_equal(d.focal, before[0])
    np.testing.assert_array_equal(d.falloff, before[1])
    with pytest.raises(RegionError, match="out of range"):
        rig.paint_region("d", [10_000], "focal")


def test_set_regions_keeps_what_is_not_given(rig):
    d = rig["d"]
    falloff = d.falloff.copy()
    rig.set_regions("d", focal=[0, 7])
    np.testing.assert_array_equal(d.focal, [0, 7])
    np.testing.assert_array_equal(d.falloff, falloff)


def test_a_locked_deformer_refuses_every_edit_and_names_the_unlock(rig):
    rig.set_locked("d", True)
    for edit in (
        lambda: rig.set_regions("d", focal=[1]),
        lambda: rig.set_metric("d", "space"),
        lambda: rig.set_warp("d", Warp.linear()),
        lambda: rig.set_limits("d", 0.5),
        lambda: rig.set_weights("d", [0], 0.5),
        lambda: rig.add_weights("d", [0], 0.1),
        lambda: rig.smooth_weights("d", [0]),
        lambda: rig.clear_edits("d"),
    ):
        with pytest.raises(RigError, match=r"set_locked\('d', False\)"):
            edit()


def test_weight_edits_are_stored_as_corrections(rig):
    w0 = rig.deformer_weights("d")
    rig.set_weights("d", [5, 3], [0.2, 0.9])
    got = rig.deformer_weights("d")
    assert got[3] == 0.9 and got[5] == 0.2
    rig.add_weights("d", [3, 10], -0.25)  # 3 has an override: it moves; 10 gets an offset
    got = rig.deformer_weights("d")
    assert got[3] == pytest.approx(0.65) and got[10] == pytest.approx(min(1.0, max(0.0, w0[10] - 0.25)))
    rig.clear_edits("d")
    np.testing.assert_array_equal(rig.deformer_weights("d"), w0)
    assert len(rig["d"].offsets[0]) == len(rig["d"].overrides[0]) == 0


def test_a_control_needs_deform_and_position(rig):
    with pytest.raises(RigError, match="deform"):
        rig.set_control("d", object())
    rig.set_control("d", MatrixControl())
    with rig.edit_control("d") as joint:
        joint.translate((0, 0, 1))
    assert rig.can_undo
    rig.undo()
    np.testing.assert_array_equal(rig["d"].control.matrix, np.eye(4))
