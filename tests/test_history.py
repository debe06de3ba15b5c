"""``history.py``: a rig's undo history and change events: transactions, undo/redo, observers, and
the state captures they are made of.

``History`` is the Rig's mixin, so it is exercised through a Rig; the captures are tested on a
Deformer on its own.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from falloff.engine import Deformer, FalloffError, Rig, Warp
from falloff.engine.controls import MatrixControl
from falloff.engine.history import RigChange, capture, restore, same_state, state_what
from falloff.engine.rig import RigError

from .rigs import left_right_rig, sheet13, x_band, x_column


@pytest.fixture(scope="module")
def mesh():
    return sheet13()


@pytest.fixture
def rig(mesh) -> Rig:
    return left_right_rig(mesh)


# ---------------------------------------------------------------------------- undo / redo


def test_undo_redo_walks_every_kind_of_edit(mesh, rig):
    snapshots = []

    def snap():
        snapshots.append((rig.names, rig.colors, rig.hidden, rig.locked, rig.blend, rig.weights()))

    snap()
    steps = [
        lambda: rig.set_regions("left", focal=x_column(mesh, 0.1), falloff=x_band(mesh, 0.1, 0.7)),
        lambda: rig.paint_region("left", x_column(mesh, 0.2), "focal"),
        lambda: rig.set_metric("left", "space"),
        lambda: rig.set_warp("left", Warp.linear()),
        lambda: rig.set_limits("right", max_weight=0.8, min_weight=0.1),
        lambda: rig.set_weights("right", [0, 1, 2], 0.7),
        lambda: rig.add_weights("left", [3, 4], 0.2),
        lambda: rig.smooth_weights("left", x_band(mesh, 0.1, 0.7)),
        lambda: rig.set_position("left", (0, 0, 1)),
        lambda: rig.set_control("right", MatrixControl(pivot=(1.2, 0.6, 0))),
        lambda: rig.add(Deformer("mid", focal=x_column(mesh, 0.6), falloff=x_band(mesh, 0.3, 0.9), metric="edges")),
        lambda: rig.rename("mid", "middle"),
        lambda: rig.set_color("middle", "#123456"),
        lambda: rig.reorder(["middle", "left", "right"]),
        lambda: rig.set_locked("left"),
        lambda: rig.set_hidden("right"),
        lambda: setattr(rig, "blend", "anchor"),
        lambda: rig.remove("right"),
        lambda: rig.clear_edits("middle"),
    ]
    for step in steps:
        step()
        snap()
    n = len(rig.history)
    assert n == len(steps) - 1  # clear_edits on a deformer with no edits changes nothing
    snapshots.pop()  # the no-op step's snapshot; snapshots[-1] is the current state

    def same(a, b):
        return a[:5] == b[:5] and np.array_equal(a[5], b[5])

    for i in range(len(snapshots) - 2, -1, -1):
        assert rig.undo() is not None
        now = (rig.names, rig.colors, rig.hidden, rig.locked, rig.blend, rig.weights())
        assert same(now, snapshots[i]), f"undo to step {i}"
    assert rig.undo() is None and not rig.can_undo
    for i in range(1, len(snapshots)):
        assert rig.redo() is not None
        now = (rig.names, rig.colors, rig.hidden, rig.locked, rig.blend, rig.weights())
        assert same(now, snapshots[i]), f"redo to step {i}"
    # A new edit after undo clears the redo stack.
    rig.undo()
    rig.set_color("middle", "#000000")
    assert not rig.can_redo


def test_undo_restores_the_same_objects(mesh, rig):
    d = rig["left"]
    ctl = MatrixControl(pivot=(0, 0.6, 0))
    rig.set_control("left", ctl)
    with rig.edit_control("left") as joint:
        joint.translate((0, 0, 1))
    moved = rig.deform()
    rig.undo()
    assert rig["left"] is d and d.control is ctl and ctl.is_identity()
    rig.redo()
    np.testing.assert_array_equal(rig.deform(), moved)


def test_transaction_is_one_step_and_rolls_back_on_error(mesh, rig):
    before = rig.weights()
    with rig.transaction("stroke"):
        rig.paint_region("left", [20, 21], "focal")
        rig.paint_region("left", [22], "focal")
        rig["right"].min_weight = 0.2  # straight on the deformer: captured too
    assert rig.history[-1] == "stroke" and len(rig.history) == 1
    rig.undo()
    np.testing.assert_array_equal(rig.weights(), before)
    assert rig["right"].min_weight == 0.0
    with pytest.raises(FalloffError):
        with rig.transaction("bad"):
            rig.set_metric("left", "space")
            rig.set_metric("left", "telepathy")
    assert rig["left"].metric == "edges" and not rig.can_undo
    # Manual enter/exit, as a widget does across mouse events.
    cm = rig.transaction("drag")
    cm.__enter__()
    rig.paint_region("left", [30], "focal")
    with pytest.raises(RigError):
        rig.undo()
    cm.__exit__(None, None, None)
    assert rig.history == ["drag"]


# ---------------------------------------------------------------------------------- events


def test_observe_reports_changes(mesh, rig):
    seen: list[RigChange] = []
    stop = rig.observe(seen.append)
    rig.set_regions("left", focal=x_column(mesh, 0.1))
    assert seen[-1].what >= {"weights", "deform"} and seen[-1].names == ("left",) and seen[-1].source == "edit"
    rig.set_color("right", "#000000")
    assert seen[-1].what == {"display"} and seen[-1].names == ("right",)
    rig.add(Deformer("extra"))
    assert "structure" in seen[-1].what and "extra" in seen[-1].names
    rig.undo()
    assert seen[-1].source == "undo" and "structure" in seen[-1].what
    rig.redo()
    assert seen[-1].source == "redo"
    rig.set_control("left", MatrixControl())
    with rig.edit_control("left") as c:
        c.translate((1, 0, 0))
    assert seen[-1].what == {"deform"}
    n = len(seen)
    with rig.transaction("two"):
        rig.set_metric("left", "space")
        rig.set_metric("right", "space")
    assert len(seen) == n + 1 and set(seen[-1].names) == {"left", "right"}
    stop()
    rig.set_metric("left", "edges")
    assert len(seen) == n + 1

    def broken(change):
        raise RuntimeError("view crashed")

    rig.observe(broken)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rig.set_metric("left", "space")
    assert any("view crashed" in str(w.message) for w in caught)
    assert rig["left"].metric == "space"


# ------------------------------------------------------------------------ captured states


def _edited(mesh) -> Deformer:
    d = Deformer("d", focal=x_column(mesh, 0.0), falloff=x_band(mesh, 0.0, 0.6), metric="edges")
    d.control = MatrixControl(pivot=(0, 0.6, 0))
    return d


def test_capture_is_a_copy_and_same_state_tells_every_input_apart(mesh):
    d = _edited(mesh)
    s = capture(d)
    assert same_state(s, capture(d))
    d.focal = x_column(mesh, 0.1)
    assert not same_state(s, capture(d)) and np.array_equal(s["focal"], x_column(mesh, 0.0))  # a copy
    edits = [
        lambda e: setattr(e, "metric", "space"),
        lambda e: setattr(e, "warp", Warp.linear()),
        lambda e: e.set_limits(0.8, 0.1),
        lambda e: e.set_offsets([3], [0.1]),
        lambda e: e.set_overrides([4], [0.5]),
        lambda e: setattr(e, "position", (0.0, 0.0, 1.0)),
        lambda e: e.control.translate((0, 0, 1)),
        lambda e: setattr(e, "control", MatrixControl(pivot=(0, 0.6, 0))),  # equal, but another object
    ]
    for i, edit in enumerate(edits):
        e = _edited(mesh)
        before = capture(e)
        edit(e)
        assert not same_state(before, capture(e)), i


def test_restore_puts_a_deformer_back_in_place(mesh):
    d = _edited(mesh)
    ctl = d.control
    expect = Deformer.from_dict(d.to_dict()).weights(mesh)  # an untouched twin's weights
    s = capture(d)
    d.falloff = x_band(mesh, 0.0, 1.0)
    d.metric = "space"
    d.warp = Warp.linear()
    d.set_limits(0.5, 0.2)
    d.set_offsets([30], [0.3])
    d.set_overrides([31], [0.9])
    d.position = (1, 1, 1)
    ctl.translate((0, 0, 2))
    d.control = None
    restore(d, s)
    assert same_state(capture(d), s)
    assert d.control is ctl and ctl.is_identity()  # the same control object, moved back
    np.testing.assert_array_equal(d.weights(mesh), expect)


def test_state_what_separates_a_pose_from_a_weight_change(mesh):
    d = _edited(mesh)
    s = capture(d)
    d.control.rotate(30.0)
    assert state_what(s, capture(d)) == {"deform"}  # posing moves points, weights stay
    d.focal = x_column(mesh, 0.1)
    assert state_what(s, capture(d)) == {"deform", "weights"}
    # With no focal and no unaffected region the control's position stands in: moving it changes weights.
    free = Deformer("free", falloff=np.arange(mesh.n_vertices), position=(0.3, 0.3, 0.0))
    s = capture(free)
    free.position = (0.9, 0.3, 0.0)
    assert "weights" in state_what(s, capture(free))


def test_history_keeps_max_undo_steps_and_can_forget_them(mesh):
    rig = Rig(mesh, [Deformer("d")], max_undo=3)
    for c in ("#000001", "#000002", "#000003", "#000004", "#000005"):
        rig.set_color("d", c)
    assert len(rig.history) == 3 and rig.can_undo and not rig.can_redo
    while rig.undo() is not None:
        pass
    assert rig.color("d") == "#000002" and rig.can_redo  # the two oldest steps were dropped
    rig.clear_history()
    assert rig.history == [] and not rig.can_undo and not rig.can_redo


def test_observe_refuses_what_cannot_be_called_and_unobserve_is_quiet(rig, raises):
    with raises(RigError, "callable"):
        rig.observe("print")
    seen: list[RigChange] = []
    kept: list[RigChange] = []
    rig.observe(seen.append)
    rig.observe(kept.append)
    rig.unobserve(seen.append)  # another bound-method object, equal to the one observing
    rig.unobserve(print)  # never observing: no error
    rig.set_color("left", "#000000")
    assert seen == [] and len(kept) == 1
