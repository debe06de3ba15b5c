"""widget/view.py: model -> view: the colours of each display, the hover readout and the status line."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Warp
from falloff.widget import WeightEditor
from falloff.widget import colors as C

from .geometry import MESHES
from .mouse import ndc_of_vertex, uv_of


def test_asymmetric_mesh_is_reported_in_the_status_line():
    ed = WeightEditor(str(MESHES / "stanford-bunny.obj"), width=300, height=300, symmetry="x")
    try:
        assert "not symmetric" in ed.status.value
    finally:
        ed.close()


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


def _disk(ed, centre: int, radius: float) -> np.ndarray:
    """The vertices of the flat square within ``radius`` of vertex ``centre`` (hand geometry)."""
    return np.flatnonzero(np.linalg.norm(ed.mesh.vertices - ed.mesh.vertices[centre], axis=1) < radius)


def test_regions_colours_paint_each_region_its_colour(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=_disk(ed, 220, 0.6))
    rgb, positions = ed.view.colors_for("regions")
    assert positions is None
    outside = np.setdiff1d(np.arange(ed.mesh.n_vertices), _disk(ed, 220, 0.6))
    np.testing.assert_allclose(rgb[220], C.FOCAL_RGB, atol=1e-9)
    np.testing.assert_allclose(rgb[outside], np.tile(C.UNAFFECTED_RGB, (len(outside), 1)), atol=1e-9)
    inner = np.setdiff1d(_disk(ed, 220, 0.45), [220])  # falloff vertices off its rim
    np.testing.assert_allclose(rgb[inner], np.tile(C.FALLOFF_RGB, (len(inner), 1)), atol=1e-9)


def test_deformed_colours_come_with_the_rigs_deformed_positions(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=_disk(ed, 220, 0.6))
    ed.set_control_kind("matrix")
    with ed.rig.edit_control("d") as j:
        j.translate([0.0, 0.0, 0.3])
    blend, none = ed.view.colors_for("blend")
    rgb, positions = ed.view.colors_for("deformed")
    assert none is None
    np.testing.assert_allclose(rgb, blend)
    np.testing.assert_allclose(positions[220], ed.mesh.vertices[220] + [0.0, 0.0, 0.3], atol=1e-9)
    far = int(np.argmax(np.linalg.norm(ed.mesh.vertices - ed.mesh.vertices[220], axis=1)))
    np.testing.assert_allclose(positions[far], ed.mesh.vertices[far], atol=1e-12)  # unaffected: at rest
    with pytest.raises(ValueError, match="regions, weights, blend or deformed"):
        ed.view.colors_for("x-ray")


def test_evaluation_is_the_engines_and_follows_the_deformer(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=_disk(ed, 220, 0.6))
    ev = ed.view.evaluation("d")
    ref = ed.rig["d"].evaluate(ed.mesh)
    np.testing.assert_array_equal(ev.weights, ref.weights)
    assert ed.view.evaluation("d") is ev  # the same state: the same evaluation, not a new one
    ed.rig.set_regions("d", focal=[0])
    ev2 = ed.view.evaluation("d")
    np.testing.assert_array_equal(ev2.weights, ed.rig["d"].evaluate(ed.mesh).weights)
    assert ev2.weights[0] == 1.0 and ev.weights[0] != 1.0


def test_readout_names_the_region_under_the_mouse(editor):
    ed = editor
    ed.rig.set_regions("d", focal=[220], falloff=_disk(ed, 220, 0.6))
    w = ed.rig.deformer_weights("d")
    mid = int(np.flatnonzero((w > 0.2) & (w < 0.8))[0])
    far = 0  # the square's corner, 1.41 from the centre
    assert "(focal)" in ed.view.readout_html(220)
    assert "(falloff)" in ed.view.readout_html(mid)
    assert "(unaffected)" in ed.view.readout_html(far)
    r = ed.view.readout_values(mid)
    assert f"{r['d_focal']:.4g}" in ed.view.readout_html(mid)
    assert r["blended"] == pytest.approx(ed.rig.weights()[mid, 0]) and r["weight"] == pytest.approx(w[mid])


def test_tip_leads_a_new_user_through_the_regions(editor):
    ed = editor
    assert "Focal" in ed.view.tip()
    ed.rig.set_regions("d", focal=[220])
    assert "Falloff" in ed.view.tip()
    ed.rig.set_regions("d", falloff=_disk(ed, 220, 0.6))
    assert ed.view.tip() == ""


def test_status_line_says_what_the_mouse_will_do(editor):
    ed = editor
    assert "<b>Orbit</b>" in ed.view.status_html() and "441 vertices" in ed.view.status_html()
    assert "editing <b>d</b>" in ed.view.status_html()
    ed.mode, ed.tool, ed.target, ed.op = "paint", "marquee", "falloff", "subtract"
    assert "Marquee → falloff (subtract)" in ed.view.status_html()
    ed.target = "erase"
    assert "Marquee → erase" in ed.view.status_html() and "(subtract)" not in ed.view.status_html()
    ed.tool = "pivot"
    assert "Pivot: click the limb" in ed.view.status_html()
    ed.tool, ed.brush, ed.brush_strength = "brush", "value", 0.25
    assert "Value weights (strength 0.25)" in ed.view.status_html()
    ed.set_locked("d", True)
    assert "(locked)" in ed.view.status_html()
    ed.view.set_note("saved rig.falloff")
    assert "<b>saved rig.falloff</b>" in ed.view.status_html()
