"""widget/gestures.py: the pointer state machine, driven as the browser drives it (tests/mouse.py):
strokes, marquee and lasso, orbit, picks on the displayed surface, locked deformers, handler errors."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, Rig
from falloff.engine import controls as CT
from falloff.engine import selection as S
from falloff.widget import colors as C
from falloff.widget.gestures import SpanEdit

from .geometry import grid
from .mouse import gesture, ndc_of, ndc_of_vertex, uv_of


def test_deformed_display_paints_what_is_shown(editor):
    ed = editor
    # the plane's left half moves up by 0.5 (a joint, focal = every vertex left of x = 0)
    v = ed.mesh.vertices
    ed.rig.set_regions("d", focal=np.flatnonzero(v[:, 0] < -0.05), falloff=np.flatnonzero(np.abs(v[:, 0]) <= 0.05))
    ed.rig.set_control("d", CT.MatrixControl(pivot=[0, 0, 0]).translate([0.0, 0.5, 0.0]))
    ed.rig.add(Deformer("e"))
    ed.select_deformer("e")
    ed.set_display("deformed")
    ed.wait()
    shown = ed.rig.deform()
    target = int(np.flatnonzero((np.abs(v[:, 0] + 0.5) < 1e-9) & (np.abs(v[:, 1] + 0.3) < 1e-9))[0])
    assert shown[target, 1] == pytest.approx(0.2)
    ed.set_mode("paint")
    ed.radius.value = 0.04
    # the mouse over where the vertex is drawn (moved up), not where it rests
    gesture(ed, [ndc_of(ed, shown[[target]])[0]])
    assert set(ed.rig["e"].focal.tolist()) == {target}
    ed.undo()
    ed.wait()
    # hover highlights the displayed vertex
    ed.viewport.screen_move.uv = uv_of(ndc_of(ed, shown[[target]])[0])
    ed.wait()
    assert f"vertex {target}" in ed.readout.value and ed.viewport.hover_marker.visible
    np.testing.assert_allclose(ed.viewport.hover_marker.position, shown[target], atol=1e-9)
    # a marquee round the displayed vertex selects it
    ed.set_tool("marquee")
    c = ndc_of(ed, shown[[target]])[0]
    gesture(ed, [c - 0.02, c + 0.02])
    assert target in set(ed.rig["e"].focal.tolist())


def test_locked_deformer_stroke_shows_the_error_and_a_locked_cursor(editor):
    ed = editor
    ed.set_locked("d", True)
    ed.set_mode("paint")
    i = 220
    c = ndc_of(ed, ed.mesh.vertices[[i]])[0]
    gesture(ed, [c, c + 0.01])
    assert len(ed.rig["d"].focal) == 0 and not ed.rig.history == ["brush stroke"]
    ed.request_recompute()
    ed.wait()  # a redraw does not clear it
    assert "locked" in ed.status.value and "unlock" in ed.status.value
    assert ed.viewport.marker.visible and ed.viewport.marker_material.color == "#d00000"
    ed.set_locked("d", False)
    gesture(ed, [c])
    assert i in ed.rig["d"].focal and "⚠" not in ed.status.value
    assert ed.viewport.marker_material.color == "#202020"


def test_a_selection_with_a_weight_brush_floods_the_selection(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=np.arange(100, 340))
    ed.set_brush("value")
    ed.brush_value, ed.brush_strength = 0.25, 1.0
    ed.set_mode("paint")
    ed.set_tool("marquee")
    gesture(ed, [np.array([-0.3, -0.2]), np.array([0.2, 0.3])])
    ndc, _ = S.project(ed.mesh, ed.viewport.view_projection())
    inside = (ndc[:, 0] >= -0.3) & (ndc[:, 0] <= 0.2) & (ndc[:, 1] >= -0.2) & (ndc[:, 1] <= 0.3)
    assert inside.sum() > 5
    # the regions are untouched; every selected vertex now weighs the brush value exactly
    assert ed.rig["d"].focal.tolist() == [220] and ed.rig.history[-1] == "marquee selection"
    np.testing.assert_allclose(ed.rig.deformer_weights("d")[inside], 0.25)
    assert set(ed.rig["d"].overrides[0].tolist()) == set(np.flatnonzero(inside).tolist())


def test_brush_stroke_is_one_undo_step(editor):
    ed = editor
    ed.set_mode("paint")
    assert not ed.viewport.orbit.enabled
    ed.radius.value = 0.15
    a, b = 10 * 21 + 5, 10 * 21 + 15  # two vertices on the middle row, 1.0 apart
    gesture(ed, [ndc_of_vertex(ed, a), ndc_of_vertex(ed, b)])
    focal = set(ed.rig["d"].focal.tolist())
    # the fast drag jumped 1.0 in one move: the stroke is filled in between
    row = [10 * 21 + c for c in range(5, 16)]
    assert set(row) <= focal
    d = np.linalg.norm(ed.mesh.vertices[:, None, :] - ed.mesh.vertices[row][None], axis=2).min(axis=1)
    assert not focal & set(np.flatnonzero(d > 0.15 + 1e-9).tolist())
    assert ed.rig.history == ["brush stroke"]
    rgb = ed.viewport.last_colors
    np.testing.assert_allclose(rgb[list(focal)], np.tile(C.FOCAL_RGB, (len(focal), 1)), atol=1e-6)
    ed.undo()
    assert len(ed.rig["d"].focal) == 0
    ed.wait()
    assert np.allclose(ed.viewport.last_colors, C.UNAFFECTED_RGB)
    ed.redo()
    assert set(ed.rig["d"].focal.tolist()) == focal


def test_orbit_mode_never_paints(editor):
    editor.set_mode("orbit")
    gesture(editor, [ndc_of_vertex(editor, 100), ndc_of_vertex(editor, 300)])
    assert len(editor.rig["d"].focal) == 0 and not editor.rig.can_undo


def test_marquee_and_lasso_select_what_is_inside(editor):
    ed = editor
    ed.set_mode("paint")
    ed.set_tool("marquee")
    ed.target_buttons.value = "falloff"
    gesture(ed, [np.array([-0.3, -0.2]), np.array([0.0, 0.1]), np.array([0.2, 0.3])])
    ndc, _ = S.project(ed.mesh, ed.viewport.view_projection())
    inside = (ndc[:, 0] >= -0.3) & (ndc[:, 0] <= 0.2) & (ndc[:, 1] >= -0.2) & (ndc[:, 1] <= 0.3)
    assert inside.sum() > 5
    assert set(ed.rig["d"].falloff.tolist()) == set(np.flatnonzero(inside).tolist())
    assert ed.rig.history == ["marquee selection"]
    ed.set_tool("lasso")
    ed.op_buttons.value = "subtract"
    tri = [np.array([-0.3, -0.2]), np.array([0.2, -0.2]), np.array([0.2, 0.3])]
    gesture(ed, tri)
    lasso = S.lasso(ed.mesh, ed.viewport.view_projection(), np.array(tri))
    assert set(ed.rig["d"].falloff.tolist()) == set(np.flatnonzero(inside & ~lasso).tolist())
    assert not ed.viewport.outline.visible


def test_a_failing_mouse_handler_shows_in_the_status_line(editor, monkeypatch):
    ed = editor
    ed.set_mode("paint")

    def broken(ndc):
        raise RuntimeError("picking failed")

    monkeypatch.setattr(ed.gestures, "pick", broken)
    ed.viewport.screen_down.uv = uv_of([0.0, 0.0])  # must not raise into the widget machinery
    assert "picking failed" in ed.status.value
    monkeypatch.undo()
    ed.viewport.screen_up.uv = uv_of([0.0, 0.0])
    gesture(ed, [ndc_of_vertex(ed, 220)])
    assert 220 in ed.rig["d"].focal


def test_span_edit_makes_one_undo_step_of_many_edits():
    v, f, _, _ = grid(5, 5, 1.0, 1.0)
    rig = Rig(Mesh(v, f), [Deformer("d")])
    errors: list[Exception] = []
    span = SpanEdit(rig, threading.RLock(), errors.append)
    assert not span.active
    span.commit()  # nothing open: nothing happens
    span.open("drag")
    rig.set_regions("d", focal=[0])
    span.open("drag")  # the same label goes on in the open span
    rig.set_regions("d", focal=[0, 1])
    assert span.active and span.label == "drag" and rig.history == []
    span.open("stroke")  # another label commits the first span
    rig.set_regions("d", focal=[0, 1, 2])
    span.commit()
    assert not span.active and rig.history == ["drag", "stroke"] and errors == []
    rig.undo()
    assert rig["d"].focal.tolist() == [0, 1]
    span.open("slider")
    rig.set_regions("d", falloff=[7])
    span.commit_later(0.05)
    for _ in range(200):  # the timer commits on its own thread
        if not span.active:
            break
        time.sleep(0.01)
    assert not span.active and rig.history[-1] == "slider"


def test_pick_hits_the_surface_under_the_mouse_or_nothing(editor):
    ed = editor
    hit = ed.gestures.pick(ndc_of_vertex(ed, 220))
    assert hit is not None
    face, rest, shown = hit
    assert 220 in ed.mesh.faces[face]
    np.testing.assert_allclose(rest, ed.mesh.vertices[220], atol=1e-6)
    np.testing.assert_allclose(shown, rest)
    corners = ndc_of(ed, ed.mesh.vertices[[0, 20, 420, 440]])
    beyond = corners.max(axis=0) + 0.05  # up and right of the whole square
    assert np.all(beyond < 1.0) and ed.gestures.pick(beyond) is None


def test_picks_on_the_displayed_surface_map_back_to_rest(editor):
    ed = editor
    t = np.array([0.25, 0.0, 0.0])  # the square drawn shifted right in its plane
    ed.gestures.set_shown(ed.mesh.vertices + t)
    np.testing.assert_allclose(ed.gestures.shown_mesh().vertices, ed.mesh.vertices + t)
    _face, rest, shown = ed.gestures.pick(ndc_of(ed, (ed.mesh.vertices[220] + t)[None])[0])
    np.testing.assert_allclose(shown, ed.mesh.vertices[220] + t, atol=1e-6)
    np.testing.assert_allclose(rest, ed.mesh.vertices[220], atol=1e-6)
    ed.gestures.set_shown(None)
    assert ed.gestures.shown_mesh() is ed.display_mesh


def test_leaving_the_canvas_ends_the_stroke_as_one_step(editor):
    ed = editor
    ed.set_mode("paint")
    ed.radius.value = 0.15
    vp = ed.viewport
    vp.screen_down.uv = uv_of(ndc_of_vertex(ed, 10 * 21 + 5))
    vp.screen_move.uv = uv_of(ndc_of_vertex(ed, 10 * 21 + 8))
    assert ed.span.active and ed.gestures.button_down
    vp.screen_leave.uv = uv_of([1.0, 0.0])  # released outside: no up event comes
    ed.wait()
    assert not ed.span.active and not ed.gestures.button_down
    assert ed.rig.history == ["brush stroke"] and {10 * 21 + 5, 10 * 21 + 8} <= set(ed.rig["d"].focal.tolist())


def test_end_drops_the_marquee_being_drawn(editor):
    ed = editor
    ed.set_mode("paint")
    ed.set_tool("marquee")
    vp = ed.viewport
    vp.screen_down.uv = uv_of([-0.3, -0.3])
    vp.screen_move.uv = uv_of([0.3, 0.3])
    assert len(ed.gestures.shape) == 2
    ed.gestures.end()
    vp.screen_up.uv = uv_of([0.3, 0.3])
    ed.wait()
    assert ed.gestures.shape == [] and len(ed.rig["d"].focal) == 0 and ed.rig.history == []
