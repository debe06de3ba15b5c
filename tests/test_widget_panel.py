"""widget/panel.py: the deformer panel shows the Rig's state and forwards what the user does.

The panel is driven on its own here, with an editor that only records the calls it receives, so
a test sees exactly which call each click makes (and that a refresh makes none).
"""

from __future__ import annotations

import pytest
from falloff.engine import Deformer, Mesh, Rig
from falloff.engine import controls as CT
from falloff.widget.panel import BLENDS, CONTROLS, METRICS, DeformerPanel

from .geometry import grid


class Recorder:
    """Stands in for the editor: every method the panel may call is recorded as (name, args)."""

    def __init__(self, active: str | None = None) -> None:
        self.calls: list[tuple] = []
        self.active = active

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        return lambda *args: self.calls.append((name, *args))


@pytest.fixture
def rig() -> Rig:
    v, f, _, _ = grid(5, 5, 1.0, 1.0)
    r = Rig(Mesh(v, f), [Deformer("jaw"), Deformer("brow", metric="space", max_weight=0.8, min_weight=0.1)])
    r.set_control("brow", CT.MatrixControl(pivot=[0.5, 0.5, 0.0]))
    r.set_color("jaw", "#00ff00")
    r.set_hidden("jaw", True)
    r.set_locked("brow", True)
    return r


def rows(panel: DeformerPanel) -> list:
    """Each row's (pick button, colour swatch, eye toggle, lock toggle)."""
    return [row.children for row in panel.rows.children]


def test_refresh_shows_the_rigs_deformers_and_the_active_ones_settings(rig):
    ed = Recorder("brow")
    panel = DeformerPanel(ed)
    panel.refresh(rig, "brow")
    assert ed.calls == []  # showing the state never edits it
    shown = [(p.description, s.value.lower(), e.value, lk.value, p.button_style) for p, s, e, lk in rows(panel)]
    assert shown == [("jaw", "#00ff00", True, False, ""), ("brow", rig.color("brow").lower(), False, True, "info")]
    assert panel.name.value == "brow"
    assert (panel.metric.value, panel.max_weight.value, panel.min_weight.value) == ("space", 0.8, 0.1)
    assert panel.control.value == "matrix" and panel.blend.value == rig.blend
    # brow is locked: its weight settings cannot be changed, the rest of the panel can
    assert panel.metric.disabled and panel.max_weight.disabled and panel.min_weight.disabled
    assert not panel.remove_button.disabled and not panel.control.disabled
    panel.refresh(rig, "jaw")
    assert [p.button_style for p, *_ in rows(panel)] == ["info", ""]
    assert (panel.metric.value, panel.max_weight.value, panel.control.value) == ("surface", 1.0, "none")
    assert not panel.metric.disabled and ed.calls == []


def test_no_active_deformer_disables_what_needs_one(rig):
    panel = DeformerPanel(Recorder())
    panel.refresh(rig, None)
    assert panel.name.value == "" and len(panel.rows.children) == 2
    for w in (panel.remove_button, panel.rename_button, panel.name, panel.metric, panel.control):
        assert w.disabled
    assert not panel.add_button.disabled and not panel.blend.disabled


def test_each_control_forwards_its_edit_to_the_editor(rig):
    ed = Recorder("jaw")
    panel = DeformerPanel(ed)
    panel.refresh(rig, "jaw")
    (pick, swatch, eye, lock), _ = rows(panel)
    pick.click()
    swatch.value = "#123456"
    eye.value = False
    lock.value = True
    panel.add_button.click()
    panel.remove_button.click()
    panel.metric.value = "edges"
    panel.max_weight.value = 0.5
    panel.min_weight.value = 0.25
    panel.control.value = "lattice"
    panel.blend.value = "none"
    panel.name.value = "chin"  # Enter in the name box renames
    panel.rename_button.click()
    assert ed.calls == [
        ("select_deformer", "jaw"),
        ("set_color", "jaw", "#123456"),
        ("set_hidden", "jaw", False),
        ("set_locked", "jaw", True),
        ("add_deformer",),
        ("remove_deformer",),
        ("set_metric", "edges"),
        ("set_limits", 0.5, None),
        ("set_limits", None, 0.25),
        ("set_control_kind", "lattice"),
        ("set_blend", "none"),
        ("rename_deformer", "chin"),
        ("rename_deformer", "chin"),
    ]


def test_the_name_box_set_to_the_active_name_is_no_rename(rig):
    ed = Recorder("jaw")
    panel = DeformerPanel(ed)
    panel.refresh(rig, "brow")
    panel.name.value = "jaw"  # the name the editor already has active
    assert ed.calls == []


def test_the_dropdowns_offer_what_the_engine_accepts(rig):
    # every choice the panel offers is one the Rig and Deformer take without an error
    for _, metric in METRICS:
        Deformer("m", metric=metric)
    for _, blend in BLENDS:
        rig.blend = blend
        assert rig.blend == blend
    kinds = {v for _, v in CONTROLS} - {"none"}
    assert kinds == {"matrix", "lattice", "curve", "surface"}
    assert {c.kind for c in (CT.MatrixControl, CT.LatticeControl, CT.CurveControl, CT.SurfaceControl)} == kinds


def test_a_long_deformer_list_scrolls_inside_its_box():
    # ipywidgets 8 has no overflow_y (it is dropped with a warning): the box sets the overflow it has
    panel = DeformerPanel(Recorder())
    assert panel.rows.layout.max_height == "168px"
    assert panel.rows.layout.overflow in ("auto", "hidden auto")


def test_choosing_exact_in_the_chooser_sets_the_deformers_metric(editor):
    # the chooser offers the exact solver under a name a rigger reads, and says it is slower
    label = dict((v, k) for k, v in METRICS)["exact"]
    assert "exact" in label.lower() and "slow" in label.lower()
    assert "exact" in editor.panel.metric.tooltip and "slower" in editor.panel.metric.tooltip
    editor.panel.metric.value = "exact"
    assert editor.rig["d"].metric == "exact"
    editor.undo()  # the choice is one edit, undone as any other
    assert editor.rig["d"].metric == "surface" and editor.panel.metric.value == "surface"
    editor.rig.set_metric("d", "exact surface")  # what the chooser does, a script does too
    editor.wait()
    assert editor.rig["d"].metric == "exact" and editor.panel.metric.value == "exact"
