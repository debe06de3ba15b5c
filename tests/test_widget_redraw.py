"""widget/redraw.py: redraws on the worker, the deformed positions and the control marker, errors."""

from __future__ import annotations

import numpy as np
import pytest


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
