"""widget/state.py: the editor's state as traitlets linked to their buttons, bad values refused."""

from __future__ import annotations

import pytest
from falloff.engine import Mesh
from falloff.widget import EditorStateError, WeightEditor
from falloff.widget.state import CHOICES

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


def test_every_choice_is_taken_and_shown_on_its_buttons(editor):
    ed = editor
    buttons = {
        "mode": ed.mode_buttons,
        "tool": ed.tool_buttons,
        "target": ed.target_buttons,
        "op": ed.op_buttons,
        "display": ed.display_buttons,
        "brush": ed.brush_buttons,
    }
    assert set(buttons) == set(CHOICES)
    for trait, values in CHOICES.items():
        # the toolbar offers exactly the values the state takes: no button the state refuses
        assert tuple(v for _, v in buttons[trait].options) == values, trait
        for value in values:
            setattr(ed, trait, value)
            assert getattr(ed, trait) == buttons[trait].value == value
        for value in reversed(values):  # a click sets the trait
            buttons[trait].value = value
            assert getattr(ed, trait) == value


def test_brush_shares_take_zero_to_one_only(editor, raises):
    ed = editor
    for trait, slider in (
        ("brush_value", ed.value_slider),
        ("brush_strength", ed.strength_slider),
        ("brush_softness", ed.softness_slider),
    ):
        for share in (0.0, 1.0, 0.3):
            setattr(ed, trait, share)
            assert getattr(ed, trait) == slider.value == share, trait
        for bad in (-0.01, 1.01):
            with raises(EditorStateError, trait, "[0, 1]"):
                setattr(ed, trait, bad)
        assert getattr(ed, trait) == 0.3


def test_symmetry_takes_an_axis_in_any_case_or_nothing(editor, raises):
    ed = editor  # the square is symmetric across x and y
    ed.symmetry = "Y"
    assert ed.symmetry == "y"
    ed.symmetry = ""
    assert ed.symmetry is None and not ed.symmetry_button.value
    ed.symmetry = "x"
    ed.symmetry = None
    assert ed.symmetry is None
    with raises(EditorStateError, "symmetry", "'x', 'y' or 'z'"):
        ed.symmetry = "xy"
