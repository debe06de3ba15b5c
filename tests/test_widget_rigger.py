"""The editor as a rigger uses it, from Python (gestures fed through the pickers as the browser
sends them): painting the deformed surface, locked deformers, pose sliders that follow the
control, the pivot tool, symmetry and the weight brushes on homer, keys, radius units, resizing."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, Rig
from falloff.engine import controls as CT
from falloff.engine import paint as P
from falloff.engine import selection as S
from falloff.widget import WeightEditor
from falloff.widget import colors as C

from .geometry import MESHES, grid
from .mouse import gesture, ndc_of, ndc_of_vertex, uv_of

HOMER = MESHES / "homer.obj"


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


def test_pose_sliders_follow_the_control_after_undo_redo_and_code(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=np.arange(100, 300))
    ed.set_display("deformed")
    ed.set_control_kind("matrix")
    rz = ed.pose_sliders[5]
    rz.value = 30.0
    ed.span.commit()
    assert ed.rig.history[-1] == "move d"
    ed.undo()
    assert rz.value == 0.0 and ed.rig[0].control.is_identity()
    ed.redo()
    assert rz.value == pytest.approx(30.0) and ed.pose.fields[5].value == pytest.approx(30.0)
    with ed.rig.edit_control("d") as j:  # from code
        j.rotate(15, (1, 0, 0))
    t, r = P.control_pose(ed.rig[0].control)
    np.testing.assert_allclose([s.value for s in ed.pose_sliders[3:]], r, atol=1e-9)
    ed.reset_pose()
    assert ed.rig[0].control.is_identity() and all(s.value == 0 for s in ed.pose_sliders)
    # a number typed into the field poses the joint
    ed.pose.fields[4].value = 12.5
    ed.span.commit()
    np.testing.assert_allclose(P.control_pose(ed.rig[0].control)[1], [0, 12.5, 0], atol=1e-9)
    assert ed.pose_sliders[4].value == pytest.approx(12.5)
    # fine mode: the slider spans +-10 degrees round its value
    ed.pose.set_fine(True)
    assert ed.pose_sliders[4].min == pytest.approx(2.5) and ed.pose_sliders[4].max == pytest.approx(22.5)
    ed.pose.set_fine(False)
    assert ed.pose_sliders[4].max == 180


def test_pivot_tool_puts_the_joint_inside_the_limb():
    homer = Mesh.load(HOMER)
    ed = WeightEditor(Rig(homer), width=400, height=500)
    try:
        ed.wait()
        ed.set_mode("paint")
        ed.set_tool("pivot")
        vpm = ed.viewport.view_projection()
        ndc, _ = S.project(homer, vpm)
        vis = S.visible(homer, vpm)
        top = np.flatnonzero(vis)[np.argmax(homer.vertices[vis, 1])]  # the top of the head
        head = homer.vertices[:, 1] > homer.vertices[top, 1] - 0.12
        aim = ndc[top, :2] - [0.0, 0.08]
        gesture(ed, [aim])
        pivot = ed.rig[0].control.pivot
        hits = P.limb_hits(homer, vpm, aim)
        assert len(hits) == 2
        np.testing.assert_allclose(pivot, 0.5 * (hits[0][1] + hits[1][1]), atol=1e-12)
        # inside the head: within its bounding box, behind the front surface
        lo, hi = homer.vertices[head].min(axis=0), homer.vertices[head].max(axis=0)
        assert np.all(pivot > lo) and np.all(pivot < hi)
        assert ed.rig.history == ["control deformer1"]
    finally:
        ed.close()


def test_symmetry_and_weight_brushes_on_homer():
    homer = Mesh.load(HOMER)
    ed = WeightEditor(Rig(homer, [Deformer("arms")]), width=400, height=500, symmetry="x")
    try:
        ed.wait()
        m = ed.rig.mirror("x")
        assert ed.symmetry == "x" and ed.symmetry_button.value and "symmetry X" in ed.status.value
        ed.set_mode("paint")
        ed.radius.value = 0.04
        vpm = ed.viewport.view_projection()
        vis = S.visible(homer, vpm)
        left = np.flatnonzero(vis & (homer.vertices[:, 0] < m.center - 0.1) & m.matched)
        i = int(left[len(left) // 2])
        gesture(ed, [ndc_of(ed, homer.vertices[[i]])[0]])
        focal = ed.rig["arms"].focal
        assert i in focal and m.index[i] in focal, "the dab's mirror image was not painted"
        near = focal[homer.vertices[focal, 0] < m.center]
        far = focal[homer.vertices[focal, 0] > m.center]
        assert abs(len(near) - len(far)) <= 0.3 * len(near)
        assert ed.rig.history == ["brush stroke"]
        # falloff around it, then a Value brush stroke on the weights: one undo step, both sides
        ed.rig.set_regions("arms", falloff=m.mirror_mask(S.grow(homer, P.region_mask(ed.rig, "arms", "focal"), 4)))
        w0 = ed.rig.deformer_weights("arms")
        ed.set_brush("value")
        ed.brush_value, ed.brush_strength = 0.0, 1.0
        ed.brush_softness = 0.0
        gesture(ed, [ndc_of(ed, homer.vertices[[i]])[0]])
        w = ed.rig.deformer_weights("arms")
        assert ed.rig.history[-1] == "brush stroke"
        assert w[i] == 0.0 and w[m.index[i]] == 0.0 and w0[i] == 1.0
        corrected = P.corrected_mask(ed.rig["arms"], homer.n_vertices)
        assert corrected[i] and corrected[m.index[i]]
        ed.set_display("weights")
        ed.wait()
        rgb = ed.viewport.last_colors
        np.testing.assert_allclose(rgb[i], 0.5 * np.asarray(C.LIGHT) + 0.5 * np.asarray(C.CORRECTED), atol=1e-6)
        # smooth, add, flood, clear corrections
        ed.set_brush("smooth")
        ed.brush_strength = 0.5
        ed.radius.value = 0.08
        old = ed.rig.deformer_weights("arms")
        gesture(ed, [ndc_of(ed, homer.vertices[[i]])[0]])
        new = ed.rig.deformer_weights("arms")
        changed = np.flatnonzero(np.abs(new - old) > 1e-12)
        # hard brush (softness 0): each vertex moves half way to its neighbours' mean
        expect = old[changed] + 0.5 * (P.neighbour_mean(homer, old, changed) - old[changed])
        np.testing.assert_allclose(new[changed], expect, atol=1e-9)
        assert (homer.vertices[changed, 0] < m.center).any() and (homer.vertices[changed, 0] > m.center).any()
        ed.set_brush("add")
        ed.op = "subtract"
        ed.brush_value = 1.0
        ed.target = "focal"
        ed.flood()
        assert ed.rig.history[-1] == "flood add"
        assert np.all(ed.rig.deformer_weights("arms")[focal] <= 0.5 + 1e-9)
        ed.clear_corrections()
        np.testing.assert_allclose(ed.rig.deformer_weights("arms"), w0)
        ed.undo()  # the corrections are back
        assert P.corrected_mask(ed.rig["arms"], homer.n_vertices)[focal].all()
        name = ed.mirror_deformer()
        assert name == "arms_mirror" and ed.active == name
    finally:
        ed.close()


def test_asymmetric_mesh_is_reported_in_the_status_line():
    ed = WeightEditor(str(MESHES / "stanford-bunny.obj"), width=300, height=300, symmetry="x")
    try:
        assert "not symmetric" in ed.status.value
    finally:
        ed.close()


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


def test_radius_units_resize_and_sticky_notes(editor):
    ed = editor
    ed.radius.value = 0.2
    scale = ed.mesh.scale
    assert "0.2 units" in ed.radius_label.value and f"{100 * 0.2 / scale:.1f} % of size" in ed.radius_label.value
    ed.resize(520, 300)
    assert ed.viewport.renderer.width == 520 and ed.viewport.renderer.height == 300
    assert ed.viewport.camera.aspect == pytest.approx(520 / 300)
    ed.rig.set_regions("d", focal=[5])
    ed.undo()
    ed.wait()  # the redraw after the undo keeps the note
    assert "undid regions d" in ed.status.value


def test_warp_change_refreshes_the_readout(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=np.arange(ed.mesh.n_vertices))
    w = ed.rig.deformer_weights("d")
    inner = np.setdiff1d(np.arange(ed.mesh.n_vertices), ed.mesh.boundary_edges)  # a mouse on the rim may miss
    i = int(inner[(w[inner] > 0.2) & (w[inner] < 0.8)][0])
    ed.viewport.screen_move.uv = uv_of(ndc_of_vertex(ed, i))  # the mouse over vertex i
    ed.wait()
    before = ed.readout.value
    ed.curve.set_preset("linear")
    ed.wait()
    assert ed.readout.value != before and f"{ed.readout_values(i)['warped']:.4g}" in ed.readout.value


def test_undo_restores_weights_from_the_cache():
    v, f, _, _ = grid(41, 41, 2.0, 2.0)
    rig = Rig(Mesh(v, f), [Deformer("d", focal=[820], falloff=np.arange(300, 1300))])
    rig.deformer_weights("d")
    with rig.transaction("stroke"):
        for k in range(8):  # a long stroke: more states than the plain cache holds
            rig.set_regions("d", focal=np.arange(820, 822 + k))
            rig.deformer_weights("d")
    computed = rig.stats["computed"]
    rig.undo()
    rig.deformer_weights("d")
    rig.redo()
    rig.deformer_weights("d")
    assert rig.stats["computed"] == computed, "undo or redo recomputed weights it had"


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
