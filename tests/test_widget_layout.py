"""widget/layout.py: the editor's widgets, built once: each button does its action, the radius
slider is sized in mesh units, and every part of the editor is on the page exactly once."""

from __future__ import annotations

import ipywidgets as W
import numpy as np
import pytest
from falloff.widget.layout import OpeningBar


def neighbours(faces: np.ndarray, i: int) -> set[int]:
    """The vertices sharing an edge with vertex ``i`` (every other corner of its faces)."""
    return set(faces[(faces == i).any(axis=1)].ravel().tolist()) - {i}


def test_region_and_history_buttons_do_their_actions(editor):
    ed = editor
    n = ed.mesh.n_vertices
    centre = 10 * 21 + 10  # (0, 0): the middle of the square
    ring = neighbours(ed.mesh.faces, centre)
    assert 6 <= len(ring) <= 8  # a triangulated grid: 6 or 8 edges meet at an inner vertex
    ed.rig.set_regions("d", focal=[centre])
    ed.grow_button.click()
    assert set(ed.rig["d"].focal.tolist()) == {centre} | ring
    ed.shrink_button.click()  # only the centre has every neighbour inside the disk
    assert ed.rig["d"].focal.tolist() == [centre]
    ed.invert_button.click()
    assert set(ed.rig["d"].focal.tolist()) == set(range(n)) - {centre}
    ed.clear_button.click()
    assert len(ed.rig["d"].focal) == 0
    ed.undo_button.click()
    assert len(ed.rig["d"].focal) == n - 1
    ed.redo_button.click()
    assert len(ed.rig["d"].focal) == 0
    assert len(ed.rig.history) == 5  # set_regions, grow, shrink, invert, clear: one step each


def test_falloff_target_buttons_act_on_the_falloff_region(editor):
    ed = editor
    centre = 10 * 21 + 10
    ed.rig.set_regions("d", focal=[centre], falloff=[centre + 1])
    ed.target_buttons.value = "falloff"
    ed.grow_button.click()
    assert set(ed.rig["d"].falloff.tolist()) == ({centre + 1} | neighbours(ed.mesh.faces, centre + 1)) - {centre}
    assert ed.rig["d"].focal.tolist() == [centre]  # growing the falloff never eats the focal region


def test_radius_slider_is_sized_in_mesh_units(editor):
    diagonal = np.sqrt(2.0**2 + 2.0**2)  # the 2 x 2 square's bounding-box diagonal
    r = editor.radius
    assert r.value == pytest.approx(0.05 * diagonal, rel=1e-3)
    assert r.min == pytest.approx(0.005 * diagonal, rel=1e-3)
    assert r.max == pytest.approx(0.3 * diagonal, rel=1e-3)


def test_every_part_of_the_editor_is_on_the_page_once(editor):
    ed = editor
    seen: list[int] = []

    def walk(w: W.Widget) -> None:
        seen.append(id(w))
        for c in getattr(w, "children", ()):
            walk(c)

    for child in ed.children:
        walk(child)
    parts = (
        ed.viewport.renderer,
        ed.panel.widget,
        ed.curve.widget,
        ed.pose.widget,
        ed.status,
        ed.readout,
        ed.help,
        ed.weight_row,
        ed.undo_button,
        ed.symmetry_button,
        ed.grip,
    )
    for part in parts:
        assert seen.count(id(part)) == 1, part
    assert "Weight Editor" in ed.title.value


def test_opening_bar_outside_a_notebook_is_silent():
    bar = OpeningBar("Reading")
    assert bar.bar is None  # no kernel: nothing to show
    bar.step(0.5)
    bar.close()
