"""widget/state.py: the editor's state as traitlets linked to their buttons, bad values refused."""

from __future__ import annotations

import pytest
from falloff.engine import Mesh
from falloff.widget import EditorStateError, WeightEditor

from .geometry import MESHES


def test_state_traits_and_buttons_never_disagree():
    ed = WeightEditor(Mesh.load(MESHES / "homer.obj"))
    try:
        # code -> toolbar
        for trait, buttons, value in (
            ("mode", ed.mode_buttons, "paint"),
            ("tool", ed.tool_buttons, "lasso"),
            ("target", ed.target_buttons, "falloff"),
            ("op", ed.op_buttons, "subtract"),
            ("display", ed.display_buttons, "weights"),
            ("brush", ed.brush_buttons, "smooth"),
        ):
            setattr(ed, trait, value)
            assert buttons.value == value, trait
        assert ed.weight_row.layout.display == "flex"  # a weight brush shows its sliders
        ed.brush_strength = 0.25
        assert ed.strength_slider.value == 0.25
        # toolbar -> code (a click sets the button's value)
        ed.mode_buttons.value = "orbit"
        ed.display_buttons.value = "regions"
        assert (ed.mode, ed.display) == ("orbit", "regions")
        assert ed.viewport.orbit.enabled  # and the observers ran: orbit is on again
        # a value the editor does not have: refused, naming the choices, the buttons unchanged
        with pytest.raises(EditorStateError, match="'orbit', 'paint'"):
            ed.mode = "sculpt"
        with pytest.raises(EditorStateError, match=r"\[0, 1\]"):
            ed.brush_strength = 2.0
        assert ed.mode == ed.mode_buttons.value == "orbit"
        # symmetry from code presses the Symmetry button; homer is symmetric across x
        ed.symmetry = "X"
        assert ed.symmetry == "x" and ed.symmetry_button.value and ed.symmetry_button.description == "Symmetry X"
        ed.symmetry_button.value = False
        assert ed.symmetry is None
        with pytest.raises(EditorStateError, match="'x', 'y' or 'z'"):
            ed.symmetry = "w"
    finally:
        ed.close()


def test_set_symmetry_shows_a_bad_axis_and_leaves_the_button_off():
    ed = WeightEditor(Mesh.load(MESHES / "homer.obj"))
    try:
        ed.set_symmetry("w")
        assert ed.symmetry is None and not ed.symmetry_button.value
        assert "EditorStateError" in (ed.last_error or "") and "'x', 'y' or 'z'" in ed.status.value
        ed.set_symmetry("y")  # an axis homer is not symmetric across still works, and says how well it matches
        assert ed.symmetry == "y" and ed.symmetry_button.description == "Symmetry Y"
    finally:
        ed.close()
