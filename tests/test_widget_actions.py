"""widget/actions.py: what the editor's buttons do (deformer, painting and pose actions), each an
undoable Rig or paint call."""

from __future__ import annotations

import numpy as np
from falloff.engine import Deformer, Mesh, Rig
from falloff.engine import paint as P
from falloff.engine import selection as S
from falloff.widget import WeightEditor
from falloff.widget import colors as C

from .geometry import MESHES
from .mouse import gesture, ndc_of, ndc_of_vertex

HOMER = MESHES / "homer.obj"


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


def _near(ed, centre: np.ndarray, radius: float) -> set[int]:
    """Vertices of the flat square within ``radius`` of ``centre`` (on a plane the surface distance is
    the straight one)."""
    return set(np.flatnonzero(np.linalg.norm(ed.mesh.vertices - centre, axis=1) <= radius).tolist())


def test_paint_at_from_code_paints_the_brush_disk(editor):
    ed = editor
    c = ed.mesh.vertices[220]
    ed.radius.value = 0.25  # between the rings at 0.224 and 0.283: no vertex on the rim
    ed.paint_at(c)
    assert set(ed.rig["d"].focal.tolist()) == _near(ed, c, 0.25)
    ed.target = "falloff"
    ed.paint_at(c + [0.5, 0.0, 0.0])
    ring = _near(ed, c + [0.5, 0.0, 0.0], 0.25)
    assert set(ed.rig["d"].falloff.tolist()) == ring - _near(ed, c, 0.25)  # the focal region is kept
    ed.target = "erase"
    ed.paint_at(c)
    assert len(ed.rig["d"].focal) == 0
    assert len(ed.rig.history) == 3  # a dab from code is one undo step


def test_box_and_lasso_from_code(editor):
    ed = editor
    c = ed.mesh.vertices[220]
    ed.select_primitive("box", c, 0.15)  # half size 0.15: the 3 x 3 vertices round the centre
    block = {220 + dr * 21 + dc for dr in (-1, 0, 1) for dc in (-1, 0, 1)}
    assert set(ed.rig["d"].focal.tolist()) == block and ed.rig.history[-1] == "box selection"
    ed.clear()
    # a lasso round the world square |x|, |y| <= 0.25 about vertex 220's neighbour: a projection
    # keeps straight lines, so exactly the vertices inside the square are inside its image
    c2 = ed.mesh.vertices[222]
    square = c2 + np.array([[-0.25, -0.25, 0.0], [0.25, -0.25, 0.0], [0.25, 0.25, 0.0], [-0.25, 0.25, 0.0]])
    ed.op = "add"
    ed.select_lasso(ndc_of(ed, square))
    inside = np.all(np.abs(ed.mesh.vertices - c2)[:, :2] <= 0.25, axis=1)
    assert set(ed.rig["d"].focal.tolist()) == set(np.flatnonzero(inside).tolist()) and inside.sum() == 25
    assert ed.rig.history[-1] == "lasso selection"


def test_deformer_actions_refuse_bad_names_and_keep_the_editor_usable(editor):
    ed = editor
    assert ed.add_deformer("jaw") == "jaw" and ed.active == "jaw"
    ed.select_deformer("nose")  # no such deformer: shown, the active one stays
    assert ed.active == "jaw" and "nose" in ed.status.value
    ed.select_deformer("d")
    assert ed.active == "d" and ed.panel.name.value == "d"
    ed.remove_deformer("jaw")
    assert ed.rig.names == ["d"] and ed.active == "d"


def test_a_refused_rename_keeps_the_active_deformer(editor):
    ed = editor
    ed.add_deformer("jaw")
    ed.rename_deformer("d")  # another deformer's name: the Rig refuses it
    assert ed.rig.names == ["d", "jaw"] and "already has a deformer named 'd'" in ed.status.value
    assert ed.active == "jaw" and ed.panel.name.value == "jaw"
    ed.rename_deformer("chin")  # a free name: the active deformer follows its new name
    assert ed.rig.names == ["d", "chin"] and ed.active == "chin"


def test_mirror_deformer_copies_the_regions_across_x(editor):
    ed = editor
    v = ed.mesh.vertices
    left = np.flatnonzero((v[:, 0] < -0.45) & (np.abs(v[:, 1]) < 0.25))
    ed.rig.set_regions("d", focal=left)
    name = ed.mirror_deformer("x")
    assert ed.active == name and name in ed.rig.names
    # the mirror image of each vertex, found by its coordinates (x -> -x on the centred square)
    image = {int(np.argmin(np.linalg.norm(v - [-p[0], p[1], p[2]], axis=1))) for p in v[left]}
    assert set(ed.rig[name].focal.tolist()) == image
    assert np.all(v[list(image), 0] > 0.45)


def test_control_kinds_and_the_pivot_tool(editor):
    ed = editor
    ed.set_control_kind("matrix")
    assert ed.rig["d"].control.kind == "matrix"
    corners = ndc_of(ed, ed.mesh.vertices[[0, 20, 420, 440]])
    assert ed.place_pivot(corners.max(axis=0) + 0.05) is None  # off the mesh: nothing moves
    pivot = ed.place_pivot(ndc_of_vertex(ed, 220))
    # a flat square has no back: the front and back hits are one point, the vertex
    np.testing.assert_allclose(pivot, ed.mesh.vertices[220], atol=1e-6)
    np.testing.assert_allclose(ed.rig["d"].control.pivot, pivot)
    ed.set_control_kind("lattice")
    assert ed.rig["d"].control.kind == "lattice"
    ed.place_pivot(ndc_of_vertex(ed, 220))  # a lattice has no pivot: said, not crashed
    assert "Joint (matrix)" in ed.status.value and ed.rig["d"].control.kind == "lattice"
