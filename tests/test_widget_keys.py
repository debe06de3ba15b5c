"""widget/keys.py: keyboard shortcuts over the viewport (Keyboard.on_key, as ipyevents calls it)."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.widget.keys import RADIUS_STEP


def test_keys(editor):
    ed = editor
    key = ed.keyboard.on_key
    key({"key": "Tab"})
    assert ed.mode == "paint" and ed.mode_buttons.value == "paint"
    key({"key": "m"})
    assert ed.tool == "marquee"
    key({"key": "l"})
    key({"key": "b"})
    assert ed.tool == "brush" and ed.tool_buttons.value == "brush"
    r = ed.radius.value
    key({"key": "]"})
    assert ed.radius.value == pytest.approx(min(ed.radius.max, r * 1.25), rel=1e-3)
    key({"key": "["})
    assert ed.radius.value == pytest.approx(r, rel=1e-3)
    for k, d in zip("1234", ("regions", "weights", "blend", "deformed"), strict=True):
        key({"key": k})
        assert ed.display == d and ed.display_buttons.value == d
    key({"key": "x"})
    assert ed.symmetry == "x"
    key({"key": "x"})
    assert ed.symmetry is None
    ed.rig.set_regions("d", focal=[5])
    key({"key": "z", "ctrlKey": True})
    assert len(ed.rig["d"].focal) == 0
    key({"key": "Z", "ctrlKey": True, "shiftKey": True})
    assert ed.rig["d"].focal.tolist() == [5]
    cam = list(ed.viewport.camera.position)
    ed.rig.set_regions("d", focal=np.arange(0, 40))
    key({"key": "f"})
    assert np.linalg.norm(np.subtract(ed.viewport.camera.position, cam)) > 0.1
    assert "Tab" in ed.help.children[0].value and "Ctrl+Shift+Z" in ed.help.children[0].value


def test_ctrl_y_redoes_and_other_ctrl_keys_are_left_alone(editor):
    ed = editor
    key = ed.keyboard.on_key
    ed.rig.set_regions("d", focal=[5])
    key({"key": "z", "metaKey": True})  # Cmd+Z on a Mac
    assert len(ed.rig["d"].focal) == 0
    key({"key": "y", "ctrlKey": True})
    assert ed.rig["d"].focal.tolist() == [5]
    key({"key": "m", "ctrlKey": True})  # not a shortcut: the tool stays
    key({"key": "1", "ctrlKey": True})
    assert ed.tool == "brush" and ed.display == "regions"
    assert ed.keyboard.pressed[-4:] == ["Ctrl+z", "Ctrl+y", "Ctrl+m", "Ctrl+1"]
    key({"key": "M"})  # Caps Lock: the same tool
    assert ed.tool == "marquee"


def test_radius_keys_stop_at_the_sliders_ends(editor):
    ed = editor
    key = ed.keyboard.on_key
    r = ed.radius
    for _ in range(40):
        key({"key": "]"})
    assert r.value == pytest.approx(r.max)
    for _ in range(40):
        key({"key": "["})
    assert r.value == pytest.approx(r.min)
    key({"key": "]"})
    assert r.value == pytest.approx(r.min * RADIUS_STEP, rel=1e-3)
