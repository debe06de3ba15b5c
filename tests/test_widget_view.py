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
