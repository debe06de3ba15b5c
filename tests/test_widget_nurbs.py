"""WeightEditor on a NURBS surface and a spline curve (Python side): the tessellated surface with its
control net, CV selection by brush, marquee and lasso through the pickers, the CV readout, and the
Deformed display showing the evaluated deformed surface."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, NurbsSurface, Rig, Warp
from falloff.engine import selection as S
from falloff.engine.controls import MatrixControl
from falloff.widget import WeightEditor
from falloff.widget import colors as C

from .mouse import gesture, ndc_of, uv_of
from .nurbs_geometry import circle_arc_curve


def _plane() -> NurbsSurface:
    X, Y = np.meshgrid(np.linspace(-1, 1, 8), np.linspace(-1, 1, 8), indexing="ij")
    return NurbsSurface(np.stack([X, Y, 0.2 * X * Y], axis=-1), degree=(3, 3), name="patch")


@pytest.fixture
def editor():
    ed = WeightEditor(_plane(), width=400, height=400)
    ed.wait()
    yield ed
    ed.close()


def test_shows_the_surface_and_the_control_net(editor):
    ed = editor
    srf = ed.rig.model
    assert ed.mesh.n_vertices == 64 and ed.rig.is_parametric
    # the viewport draws the tessellation (5 spans x 8 quads + 1 = 41 per side), not the CVs
    assert ed.viewport.geometry.attributes["position"].array.shape == (41 * 41, 3)
    np.testing.assert_allclose(ed.display_mesh.vertices, srf.tessellate(8).vertices)
    assert ed.net_view.points in ed.viewport.content.children and ed.net_view.hull in ed.viewport.content.children
    np.testing.assert_allclose(ed.net_view.point_attr.array, srf.points, atol=1e-6)
    # hull lines: 2 * 8 * 7 net lines, two ends each
    assert ed.net_view.hull_attr.array.shape == (2 * 8 * 7 * 2, 3)
    assert "8 x 8 control points" in ed.title.value


def test_brush_marquee_and_lasso_select_cvs(editor):
    ed = editor
    srf = ed.rig.model
    ed.set_mode("paint")
    # a brush dab at the Greville point of CV (3, 4): that CV and those within the radius
    g = srf.greville_points()
    target = 3 * 8 + 4
    ed.radius.value = 0.05
    gesture(ed, [ndc_of(ed, g[[target]])[0]])
    assert ed.rig[ed.active].focal.tolist() == [target]
    # marquee around the CVs with x > 0.5 (drawn over the surface: all inside are taken)
    ed.set_tool("marquee")
    ed.target_buttons.value = "falloff"
    pts = srf.points
    inside = pts[:, 0] > 0.5
    ndc = ndc_of(ed, pts)
    lo, hi = ndc[inside].min(axis=0) - 0.02, ndc[inside].max(axis=0) + 0.02
    gesture(ed, [lo, (lo + hi) / 2, hi])
    assert set(ed.rig[ed.active].falloff.tolist()) == set(np.flatnonzero(inside).tolist())
    # lasso: a triangle around CV (0, 0)'s corner
    ed.set_tool("lasso")
    ed.target_buttons.value = "erase"
    c = ndc[0]
    tri = [c + [-0.05, -0.05], c + [0.08, -0.05], c + [0.08, 0.08], c + [-0.05, 0.08]]
    gesture(ed, tri)
    assert 0 not in ed.rig[ed.active].focal and 0 not in ed.rig[ed.active].falloff


def test_cv_colors_follow_regions_and_weights(editor):
    ed = editor
    col = np.arange(64) // 8
    ed.rig.set_regions(ed.active, focal=col >= 6, falloff=(col >= 2) & (col < 6))
    ed.wait()
    n = 64
    focal = col >= 6
    want = C.regions_colors(n, focal, (col >= 2) & (col < 6))
    np.testing.assert_allclose(ed.net_view.cv_colors, want, atol=1e-6)
    ed.set_display("weights")
    ed.wait()
    w = ed.rig.deformer_weights(ed.active)
    np.testing.assert_allclose(ed.net_view.cv_colors, C.weights_colors(w), atol=1e-6)
    # the surface shows the CV colours carried by the basis: at the clamped end u = 5 only CV column 7 acts
    surf = ed.viewport.last_colors
    u = ed.net_view.tess.u
    assert np.allclose(surf[u == 5.0], C.weights_colors(np.ones(1))[0], atol=2 / 255)


def test_hover_reads_out_the_cv(editor):
    ed = editor
    col = np.arange(64) // 8
    ed.rig.set_regions(ed.active, focal=col >= 6, falloff=(col >= 2) & (col < 6))
    ed.rig.set_warp(ed.active, Warp.linear())
    ed.wait()
    cv = 4 * 8 + 2
    g = ed.rig.model.greville_points()[cv]
    ed.viewport.screen_move.uv = uv_of(ndc_of(ed, g[None])[0])
    ed.wait()
    r = ed.readout_values(cv)
    ev = Deformer("x", focal=col >= 6, falloff=(col >= 2) & (col < 6), warp=Warp.linear()).evaluate(ed.rig.model)
    assert r["d_focal"] == pytest.approx(ev.d_focal[cv]) and r["weight"] == pytest.approx(ev.weights[cv])
    assert "CV (4, 2)" in ed.readout.value


def test_deformed_display_is_the_evaluated_deformed_surface(editor):
    ed = editor
    col = np.arange(64) // 8
    ed.rig.set_regions(ed.active, focal=col >= 6, falloff=(col >= 2) & (col < 6))
    ed.rig.set_control(ed.active, MatrixControl(pivot=(1.0, 0.0, 0.0)).rotate(30.0, (0, 1, 0)))
    ed.set_display("deformed")
    ed.wait()
    shown = ed.viewport.position_attr.array.astype(np.float64)
    tess = ed.net_view.tess
    want = ed.rig.deformed_model().evaluate(tess.u, tess.v)
    np.testing.assert_allclose(shown, want, atol=1e-5)
    assert not np.allclose(shown, ed.display_mesh.vertices, atol=1e-3)
    np.testing.assert_allclose(ed.net_view.point_attr.array, ed.rig.deform(), atol=1e-6)


def test_a_curve_shows_as_a_tube_with_its_control_polygon():
    crv, _ = circle_arc_curve()
    ed = WeightEditor(Rig(crv, [Deformer("tip", focal=[6], falloff=[3, 4, 5])]), width=300, height=300)
    try:
        ed.wait()
        assert ed.mesh.n_vertices == 7 and ed.net_view.hull_attr.array.shape == (2 * 6, 3)
        hit = S.pick(ed.display_mesh, ed.viewport.view_projection(), ndc_of(ed, crv.greville_points()[[3]])[0])
        assert hit is not None and ed.net_view.nearest(hit[1]) == 3
        assert "spline curve, 7 control points" in ed.title.value
    finally:
        ed.close()
