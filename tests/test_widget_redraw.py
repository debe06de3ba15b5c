"""widget/redraw.py: redraws on the worker, the deformed positions and the control marker, errors."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.widget import colors as C


def test_deformed_mode_follows_the_control(editor):
    ed = editor
    ed.rig.set_regions(
        "d", focal=[220], falloff=np.flatnonzero(np.linalg.norm(ed.mesh.vertices - ed.mesh.vertices[220], axis=1) < 0.6)
    )
    ed.set_display("deformed")
    ed.set_control_kind("matrix")
    ed.pose_sliders[2].value = 0.2  # Move Z
    ed.wait()
    p = np.asarray(ed.viewport.position_attr.array)
    np.testing.assert_allclose(p, ed.rig.deform(), atol=1e-6)
    assert p[220, 2] == pytest.approx(0.2, abs=1e-6)
    pivot = ed.rig["d"].control.pivot
    assert ed.viewport.control_marker.visible
    np.testing.assert_allclose(ed.viewport.control_marker.position, pivot + [0, 0, 0.2], atol=1e-9)
    ed.pose_sliders[2].value = 0.3
    ed.span.commit()
    assert ed.rig.history[-1] == "move d" and ed.rig.history.count("move d") == 1  # one drag, one step
    ed.set_display("regions")
    ed.wait()
    np.testing.assert_allclose(np.asarray(ed.viewport.position_attr.array), ed.mesh.vertices, atol=1e-6)
    assert not ed.viewport.control_marker.visible


def test_recompute_error_shows_and_editor_stays_usable(editor, monkeypatch):
    ed = editor
    real = ed.colors_for
    calls = {"n": 0}

    def broken(display):
        calls["n"] += 1
        if calls["n"] == 1:
            raise ValueError("boom")
        return real(display)

    monkeypatch.setattr(ed, "colors_for", broken)
    ed.request_recompute()
    ed.wait()
    assert "boom" in ed.status.value and ed.last_error
    ed.rig.set_regions("d", focal=[5])
    ed.wait()
    assert ed.last_error is None and "boom" not in ed.status.value


def test_a_change_from_code_redraws_what_the_display_shows(editor):
    ed = editor
    before = ed.draws
    ed.rig.set_regions("d", focal=[220])
    ed.wait()
    assert ed.draws > before
    np.testing.assert_allclose(ed.viewport.last_colors[220], C.FOCAL_RGB, atol=1e-6)
    rgb, _ = ed.colors_for("regions")
    np.testing.assert_allclose(ed.viewport.last_colors, rgb, atol=1e-6)
    before = ed.draws
    ed.request_recompute()
    ed.wait()
    assert ed.draws == before + 1 and ed.last_recompute_ms is not None


def test_a_hidden_deformer_leaves_the_blend_display(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=np.arange(ed.mesh.n_vertices))
    ed.set_display("blend")
    ed.wait()
    assert not np.allclose(ed.viewport.last_colors[220], C.UNAFFECTED_RGB, atol=1e-3)
    ed.set_hidden("d", True)  # the only deformer hidden: nothing is coloured by it
    ed.wait()
    n = ed.mesh.n_vertices
    np.testing.assert_allclose(ed.viewport.last_colors, np.tile(C.UNAFFECTED_RGB, (n, 1)), atol=1e-6)


def test_the_pivot_tool_shows_the_joint_at_rest(editor):
    ed = editor
    ed.set_control_kind("matrix")
    ed.wait()
    assert not ed.viewport.control_marker.visible  # regions display, brush tool: no marker
    ed.set_tool("pivot")
    ed.request_recompute()
    ed.wait()
    assert ed.viewport.control_marker.visible
    np.testing.assert_allclose(ed.viewport.control_marker.position, ed.rig["d"].control.pivot, atol=1e-9)


def test_evaluation_and_readout_are_the_active_deformers(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=np.arange(ed.mesh.n_vertices))
    ed.add_deformer("e")
    ed.rig.set_regions("e", focal=[0], falloff=np.arange(ed.mesh.n_vertices))
    assert ed.active == "e"
    np.testing.assert_array_equal(ed.evaluation().weights, ed.rig["e"].evaluate(ed.mesh).weights)
    np.testing.assert_array_equal(ed.evaluation("d").weights, ed.rig["d"].evaluate(ed.mesh).weights)
    assert ed.readout_values(0)["weight"] == 1.0 and ed.readout_values(220)["weight"] < 1.0
