"""widget/pose.py: pose sliders that always show the control's actual state."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, Rig
from falloff.engine import controls as CT
from falloff.engine import paint as P
from falloff.widget.pose import PosePanel

from .geometry import grid


def test_pose_sliders_follow_the_control_after_undo_redo_and_code(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=np.arange(100, 300))
    ed.set_display("deformed")
    ed.set_control_kind("matrix")
    rz = ed.pose_sliders[5]
    rz.value = 30.0
    ed.span.commit()
    assert ed.rig.history[-1] == "move d"
    ed.undo()
    assert rz.value == 0.0 and ed.rig[0].control.is_identity()
    ed.redo()
    assert rz.value == pytest.approx(30.0) and ed.pose.fields[5].value == pytest.approx(30.0)
    with ed.rig.edit_control("d") as j:  # from code
        j.rotate(15, (1, 0, 0))
    t, r = P.control_pose(ed.rig[0].control)
    np.testing.assert_allclose([s.value for s in ed.pose_sliders[3:]], r, atol=1e-9)
    ed.reset_pose()
    assert ed.rig[0].control.is_identity() and all(s.value == 0 for s in ed.pose_sliders)
    # a number typed into the field poses the joint
    ed.pose.fields[4].value = 12.5
    ed.span.commit()
    np.testing.assert_allclose(P.control_pose(ed.rig[0].control)[1], [0, 12.5, 0], atol=1e-9)
    assert ed.pose_sliders[4].value == pytest.approx(12.5)
    # fine mode: the slider spans +-10 degrees round its value
    ed.pose.set_fine(True)
    assert ed.pose_sliders[4].min == pytest.approx(2.5) and ed.pose_sliders[4].max == pytest.approx(22.5)
    ed.pose.set_fine(False)
    assert ed.pose_sliders[4].max == 180


class Calls:
    """The callbacks a PosePanel is given, recording what they receive."""

    def __init__(self) -> None:
        self.poses: list[tuple[list[float], list[float]]] = []
        self.rests = 0

    def on_pose(self, t: np.ndarray, r: np.ndarray) -> None:
        self.poses.append((list(t), list(r)))

    def on_rest(self) -> None:
        self.rests += 1


def test_show_reads_the_controls_pose_and_calls_nothing_back():
    calls = Calls()
    panel = PosePanel(2.0, calls.on_pose, calls.on_rest)
    panel.show(None)
    assert np.all(panel.values == 0) and all(s.disabled for s in panel.sliders) and panel.rest_button.disabled
    assert "no control" in panel.hint.value
    panel.show(CT.MatrixControl(pivot=[0.0, 0.0, 0.0]).translate([0.1, 0.2, 0.3]))
    np.testing.assert_allclose(panel.values, [0.1, 0.2, 0.3, 0, 0, 0], atol=1e-12)
    panel.show(CT.MatrixControl(pivot=[1.0, 0.0, 0.0]).rotate(30.0, (0.0, 0.0, 1.0)))
    np.testing.assert_allclose(panel.values, [0, 0, 0, 0, 0, 30.0], atol=1e-9)
    np.testing.assert_allclose([f.value for f in panel.fields], [0, 0, 0, 0, 0, 30.0], atol=1e-9)
    assert not any(s.disabled for s in panel.sliders) and not panel.rest_button.disabled
    assert calls.poses == [] and calls.rests == 0


def test_moves_span_a_quarter_of_the_mesh_and_a_far_pose_still_shows():
    panel = PosePanel(2.0, lambda t, r: None, lambda: None)
    assert [(s.min, s.max) for s in panel.sliders[:3]] == [(-0.5, 0.5)] * 3
    assert [(s.min, s.max) for s in panel.sliders[3:]] == [(-180.0, 180.0)] * 3
    panel.show(CT.MatrixControl(pivot=[0.0, 0.0, 0.0]).translate([3.0, 0.0, 0.0]))
    assert panel.sliders[0].value == pytest.approx(3.0) and panel.sliders[0].max >= 3.0
    # fine: a move slider spans 5 % of its full range round its value, 0.025 each side here
    panel.set_fine(True)
    assert panel.fine_box.value
    assert panel.sliders[0].min == pytest.approx(2.975) and panel.sliders[0].max == pytest.approx(3.025)


def test_a_lattice_moves_but_does_not_turn():
    v, f, _, _ = grid(5, 5, 1.0, 1.0)
    rig = Rig(Mesh(v, f), [Deformer("d", focal=[12], falloff=np.arange(25))])
    panel = PosePanel(rig.mesh.scale, lambda t, r: None, lambda: None)
    panel.show(P.default_control(rig, "d", "lattice"))
    assert [s.disabled for s in panel.sliders] == [False] * 3 + [True] * 3


def test_the_user_sets_a_pose_with_a_slider_a_field_or_rest():
    calls = Calls()
    panel = PosePanel(2.0, calls.on_pose, calls.on_rest)
    panel.show(CT.MatrixControl(pivot=[0.0, 0.0, 0.0]))
    panel.sliders[1].value = 0.25
    assert calls.poses[-1] == ([0.0, 0.25, 0.0], [0.0, 0.0, 0.0])
    assert panel.fields[1].value == pytest.approx(0.25)  # the number follows the slider
    panel.fields[3].value = 45.0
    assert calls.poses[-1] == ([0.0, 0.25, 0.0], [45.0, 0.0, 0.0]) and panel.sliders[3].value == 45.0
    panel.rest_button.click()
    assert calls.rests == 1 and len(calls.poses) == 2
