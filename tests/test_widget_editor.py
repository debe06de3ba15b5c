"""widget/editor.py: WeightEditor built from a Rig, a Mesh or a path, its first draw and status.

The editor's rooms have their own files: test_widget_gestures.py, test_widget_actions.py,
test_widget_view.py, test_widget_redraw.py, test_widget_pose.py, test_widget_keys.py,
test_widget_state.py, test_widget_layout.py, test_widget_panel.py, test_widget_netview.py."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Mesh
from falloff.widget import WeightEditor
from falloff.widget import colors as C

from .geometry import MESHES

WOODY = MESHES / "woody.obj"


def test_accepts_rig_mesh_or_path():
    ed = WeightEditor(str(WOODY))
    assert ed.rig.names == ["deformer1"] and ed.rig.blend == "anchor"
    assert ed.mesh.n_vertices == 694 and not ed.rig.can_undo
    ed.close()
    m = Mesh.load(WOODY)
    ed = WeightEditor(m)
    assert ed.mesh is m
    ed.close()
    with pytest.raises(TypeError):
        WeightEditor(42)


def test_first_draw_and_status(editor):
    assert editor.draws >= 1 and editor.last_error is None
    rgb = editor.viewport.last_colors
    np.testing.assert_allclose(rgb, np.tile(C.UNAFFECTED_RGB, (editor.mesh.n_vertices, 1)), atol=1e-6)
    assert "441 vertices" in editor.status.value and "recompute" in editor.status.value
