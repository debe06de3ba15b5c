"""WeightEditor's Python side without a browser: construction, mouse gestures fed through the
pickers as the browser would send them, display modes, readout, coalesced recomputes, errors."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from falloff.engine import Mesh, Warp
from falloff.engine import selection as S
from falloff.widget import EditorStateError, WeightEditor
from falloff.widget import colors as C
from falloff.widget.scheduler import Coalescer

from .geometry import MESHES
from .mouse import gesture, ndc_of_vertex, uv_of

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


def test_primitive_and_region_buttons(editor):
    ed = editor
    ed.set_mode("paint")
    ed.set_tool("sphere")
    ed.radius.value = 0.25
    gesture(ed, [ndc_of_vertex(ed, 220)])
    expect = np.linalg.norm(ed.mesh.vertices - ed.mesh.vertices[220], axis=1) <= 0.25
    assert set(ed.rig["d"].focal.tolist()) == set(np.flatnonzero(expect).tolist())
    assert ed.viewport.marker.visible
    n = len(ed.rig["d"].focal)
    ed.grow()
    assert len(ed.rig["d"].focal) > n
    ed.shrink()
    ed.invert()
    assert len(ed.rig["d"].focal) > ed.mesh.n_vertices / 2
    ed.clear()
    assert len(ed.rig["d"].focal) == 0
    assert len(ed.rig.history) == 5


def test_display_modes_and_readout(editor):
    ed = editor
    ed.rig.set_regions(
        "d", focal=[220], falloff=np.flatnonzero(np.linalg.norm(ed.mesh.vertices - ed.mesh.vertices[220], axis=1) < 0.6)
    )
    for mode in ("regions", "weights", "blend", "deformed"):
        ed.set_display(mode)
        ed.wait()
        assert ed.last_error is None and ed.display == mode
    w = ed.rig.deformer_weights("d")
    ed.set_display("weights")
    ed.wait()
    np.testing.assert_allclose(ed.viewport.last_colors, C.weights_colors(w), atol=1e-6)
    ev = ed.rig["d"].evaluate(ed.mesh)
    i = int(np.flatnonzero((w > 0.2) & (w < 0.8))[0])
    r = ed.readout_values(i)
    assert r["d_focal"] == ev.d_focal[i] and r["d_falloff"] == ev.d_falloff[i]
    assert r["raw"] == pytest.approx(ev.d_falloff[i] / (ev.d_focal[i] + ev.d_falloff[i]))
    assert r["warped"] == pytest.approx(Warp.cubic()(r["raw"]))
    ed.viewport.screen_move.uv = uv_of(ndc_of_vertex(ed, i))  # the mouse over vertex i
    ed.wait()
    assert f"vertex {i}" in ed.readout.value and "D_focal" in ed.readout.value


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


def test_warp_curve_drag_recomputes_live_and_is_one_step(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=np.arange(ed.mesh.n_vertices))
    ed.rig.clear_history()
    ed.curve.preset.value = "custom"
    for y in (0.4, 0.3, 0.2):
        ed.curve.drag_point(2, 0.5, y, final=False)
        assert ed.rig["d"].warp.points[2, 1] == y  # the rig follows while dragging
    ed.curve.drag_point(2, 0.5, 0.2, final=True)  # the mouse released where it was
    assert ed.rig.history == ["warp d", "warp curve"]
    ed.wait()
    rgb = ed.viewport.last_colors
    assert ed.last_error is None
    np.testing.assert_allclose(rgb[220], C.FOCAL_RGB, atol=1e-6)
    # nothing is unaffected: the engine infers the edge from the falloff vertices farthest from
    # the focal one, and the regions view shows that stand-in
    d = np.linalg.norm(ed.mesh.vertices - ed.mesh.vertices[220], axis=1)
    far = int(np.argmax(d))
    np.testing.assert_allclose(rgb[far], C.UNAFFECTED_INFERRED_RGB, atol=1e-6)
    assert np.sum(np.all(np.isclose(rgb, C.FALLOFF_RGB, atol=1e-6), axis=1)) > 0.8 * ed.mesh.n_vertices
    ed.undo()
    assert ed.rig["d"].warp.kind == "custom" and ed.curve.warp() == ed.rig["d"].warp


def test_deformer_panel_actions(editor):
    ed = editor
    name = ed.add_deformer()
    assert ed.rig.names == ["d", name] and ed.active == name
    assert len(ed.panel.rows.children) == 2
    ed.rename_deformer("jaw")
    assert ed.rig.names == ["d", "jaw"] and ed.active == "jaw"
    ed.set_color("jaw", "#00ff00")
    ed.set_hidden("jaw", True)
    ed.set_locked("jaw", True)
    assert ed.rig.color("jaw").lower() == "#00ff00" and ed.rig.is_hidden("jaw") and ed.rig.is_locked("jaw")
    ed.set_metric("space")  # locked: refused, shown in the status line, the editor goes on
    assert "locked" in ed.status.value and ed.rig["jaw"].metric == "surface"
    ed.set_locked("jaw", False)
    ed.set_metric("space")
    ed.set_limits(0.8, 0.1)
    assert ed.rig["jaw"].metric == "space" and ed.rig["jaw"].max_weight == 0.8
    ed.set_blend("anchor")
    assert ed.rig.blend == "anchor" and ed.panel.blend.value == "anchor"
    ed.remove_deformer()
    assert ed.rig.names == ["d"] and ed.active == "d"
    ed.undo()
    assert ed.rig.names == ["d", "jaw"]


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


def test_coalescer_runs_only_the_latest():
    c = Coalescer()
    ran = []
    gate = threading.Event()

    def job(i):
        def run():
            gate.wait(2)
            ran.append(i)

        return run

    for i in range(50):
        c.request(job(i))
        time.sleep(0.001)
    gate.set()
    assert c.wait(10)
    assert ran[-1] == 49 and len(ran) <= 3 and c.dropped >= 47
    # a hover job in its own slot never replaces a recompute
    ran.clear()
    gate.clear()
    c.request(job("recompute"))
    c.request(job("hover"), slot="hover")
    gate.set()
    c.wait(10)
    assert sorted(map(str, ran)) == ["hover", "recompute"]
    c.close()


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
