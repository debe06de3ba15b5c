"""widget/pose.py: pose sliders that always show the control's actual state."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import paint as P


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
