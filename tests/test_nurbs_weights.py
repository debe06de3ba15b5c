"""The focal/falloff method on control points: known answers on NURBS surfaces and spline curves."""

from __future__ import annotations

import numpy as np
import pytest
import rhino3dm
from falloff.engine import Deformer, NurbsSurface, RegionError, Rig, SplineCurve, Warp, distance_field, rhino
from falloff.engine.controls import CurveControl, LatticeControl, MatrixControl, SurfaceControl
from geomdl import BSpline

from .nurbs_geometry import circle_arc_curve, flat_plane, half_cylinder

METRICS = ("space", "edges", "surface")


@pytest.fixture(scope="module")
def plane():
    return flat_plane()


@pytest.mark.parametrize("metric", ["space", "edges"])
def test_flat_plane_reproduces_fig5c_row_by_row(plane, metric):
    srf, row = plane
    d = Deformer("fig5c", focal=row >= 60, falloff=(row > 0) & (row < 60), metric=metric, warp=Warp.linear())
    w = d.weights(srf)
    assert w.shape == (srf.n_points,) == (4 * 61,)
    # FIG. 5C: a third of the way from the falloff boundary 0.33, half way 0.50, 3/4 of the way 0.75
    assert np.allclose(w[row == 20], 1 / 3) and np.allclose(w[row == 30], 0.5) and np.allclose(w[row == 45], 0.75)
    assert np.allclose(w, row / 60, atol=1e-12)  # every row


def test_flat_plane_surface_metric_measures_between_greville_points(plane):
    """Across the surface, a CV row sits at its Greville point: row / 60 away from the clamped ends."""
    srf, row = plane
    w = Deformer("fig5c", focal=row >= 60, falloff=(row > 0) & (row < 60), warp=Warp.linear()).weights(srf)
    # The Greville points by a peer evaluator (geomdl) at knot averages computed here: knots
    # 0,0,0,0,1,...,57,58,58,58,58 (58 spans), g_j = mean of knots j+1..j+3.
    knots = np.r_[0, 0, 0, np.arange(59), 58, 58, 58].astype(float)
    g = np.array([knots[j + 1 : j + 4].mean() for j in range(61)])
    peer = BSpline.Curve()
    peer.degree = 3
    peer.ctrlpts = [[0.0, j / 60, 0.0] for j in range(61)]
    peer.knotvector = list(knots / 58)
    y = np.array(peer.evaluate_list(list(g / 58)))[:, 1]
    # W = D_falloff / (D_focal + D_falloff) = (y_j - y_0) / (y_60 - y_0), y_0 = 0 and y_60 = 1 (clamped)
    assert np.allclose(w, y[row], atol=1e-9)
    inner = (row >= 3) & (row <= 57)  # uniform cubic: Greville point = control point there
    assert np.allclose(w[inner], row[inner] / 60, atol=1e-9)
    assert np.allclose(w[row == 20], 1 / 3, atol=1e-9) and np.allclose(w[row == 45], 0.75, atol=1e-9)
    assert abs(w[row == 1][0] - 1 / 60) > 1e-3  # near a clamped end the Greville point is not the CV


def test_half_cylinder_surface_gives_arc_fractions_space_gives_chords():
    R = 1.0
    srf, k, theta = half_cylinder(radius=R, arcs=4)
    n = len(theta) - 1
    focal, falloff = k == n, (k > 0) & (k < n)
    lin = Warp.linear()
    ev = Deformer("s", focal=focal, falloff=falloff, metric="surface", warp=lin).evaluate(srf)
    th = theta[k]
    # the circle is exact: arc fractions, and the distances are arc lengths R * theta
    assert np.allclose(ev.weights, th / np.pi, atol=1e-9)
    assert np.allclose(ev.d_falloff[falloff], R * th[falloff], rtol=1e-4)
    assert np.allclose(ev.d_focal[falloff], R * (np.pi - th[falloff]), rtol=1e-4)
    # through space: straight lines between the control points (the net sits outside the circle)
    w_space = Deformer("p", focal=focal, falloff=falloff, metric="space", warp=lin).weights(srf)
    xy = srf.points[:, :2]
    c0, cn = np.array([R, 0.0]), np.array([-R, 0.0])
    chord0, chordn = np.linalg.norm(xy - c0, axis=1), np.linalg.norm(xy - cn, axis=1)
    assert np.allclose(w_space, chord0 / (chord0 + chordn), atol=1e-12)
    assert np.abs(w_space - ev.weights).max() > 0.04  # the difference is real
    # along the net: each step from an arc end to its middle CV is R tan(a / 2) (tangent lines),
    # longer than the arc R a / 2: the net cuts outside the surface, the surface metric does not
    ev_e = Deformer("e", focal=focal, falloff=falloff, metric="edges", warp=lin).evaluate(srf)
    a = np.pi / 4
    assert np.allclose(ev_e.d_falloff[falloff], k[falloff] * R * np.tan(a / 2), atol=1e-12)
    assert (ev_e.d_falloff[falloff] > ev.d_falloff[falloff] * 1.01).all()


def test_half_cylinder_surface_distance_to_one_control_point():
    """A single CV's field across the surface: the geodesic on a cylinder, sqrt(arc^2 + dz^2)."""
    R = 1.5
    srf, k, theta = half_cylinder(radius=R, arcs=4, length=1.0, rows=3)
    z = srf.greville_points()[:, 2]
    src = int(np.flatnonzero((k == 0) & (z == 0))[0])
    d = distance_field(srf, [src], "surface")
    want = np.hypot(R * theta[k], z)
    assert np.allclose(d, want, rtol=1e-4, atol=1e-9)


def test_exact_metric_on_control_points_measures_across_the_evaluated_surface():
    """metric="exact" on a NURBS surface: the exact geodesic on its tessellation between Greville
    points; on a curve: the arc length, as "surface" (already exact)."""
    R = 1.5
    srf, k, theta = half_cylinder(radius=R, arcs=4, length=1.0, rows=3)
    z = srf.greville_points()[:, 2]
    src = int(np.flatnonzero((k == 0) & (z == 0))[0])
    d = distance_field(srf, [src], "exact")
    want = np.hypot(R * theta[k], z)  # the geodesic on a cylinder
    assert np.allclose(d, want, rtol=1e-4, atol=1e-9)
    # a straight row of boundary CVs on a flat plane is a straight seed line: FIG. 5C's fractions
    plane, row = flat_plane()
    lin = Warp.linear()
    w = Deformer("x", focal=row >= 60, falloff=(row > 0) & (row < 60), metric="exact", warp=lin).weights(plane)
    inner = (row >= 3) & (row <= 57)  # uniform cubic: Greville point = control point there
    assert np.allclose(w[inner], row[inner] / 60, atol=1e-9)
    assert np.allclose(w[row == 20], 1 / 3, atol=1e-9)
    crv, th = circle_arc_curve(radius=2.0, arcs=3, angle=np.pi)
    n = len(th) - 1
    kk = np.arange(n + 1)
    ev = Deformer("c", focal=kk == n, falloff=(kk > 0) & (kk < n), metric="exact", warp=lin).evaluate(crv)
    fo = (kk > 0) & (kk < n)
    assert np.allclose(ev.d_falloff[fo], 2.0 * th[fo], rtol=1e-12)


def test_curve_surface_metric_is_arc_length():
    R = 2.0
    crv, theta = circle_arc_curve(radius=R, arcs=3, angle=np.pi)
    n = len(theta) - 1
    k = np.arange(n + 1)
    ev = Deformer("c", focal=k == n, falloff=(k > 0) & (k < n), warp=Warp.linear()).evaluate(crv)
    fo = (k > 0) & (k < n)
    assert np.allclose(ev.d_falloff[fo], R * theta[fo], rtol=1e-12)
    assert np.allclose(ev.weights, theta / np.pi, atol=1e-12)
    # the control polygon: tangent segments of R tan(a / 2), a = pi / 3
    ev_e = Deformer("e", focal=k == n, falloff=fo, metric="edges").evaluate(crv)
    assert np.allclose(ev_e.d_falloff[fo], k[fo] * R * np.tan(np.pi / 6), atol=1e-12)
    ev_s = Deformer("p", focal=k == n, falloff=fo, metric="space").evaluate(crv)
    assert np.allclose(ev_s.d_falloff[fo], np.linalg.norm(crv.points[fo] - crv.points[0], axis=1), atol=1e-12)


def _bump_plane(n: int = 10):
    X, Y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    P = np.stack([X, Y, 0.3 * np.sin(X) * np.cos(Y)], axis=-1)
    srf = NurbsSurface(P, degree=(3, 3), weights=1 + 0.5 * np.cos(X + Y) ** 2)  # rational, curved
    i, j = np.divmod(np.arange(n * n), n)
    return srf, i, j


def test_translating_the_focal_cvs_moves_the_surface_deep_inside_by_the_full_translation():
    srf, i, j = _bump_plane()
    focal = (i >= 2) & (i <= 7) & (j >= 2) & (j <= 7)
    falloff = ~focal & (i >= 1) & (i <= 8) & (j >= 1) & (j <= 8)
    offset = np.array([0.1, -0.2, 0.7])
    rig = Rig(srf, [Deformer("lift", focal=focal, falloff=falloff, control=MatrixControl().translate(offset))],
              blend="anchor")
    W = rig.weights()
    assert W.shape == (100, 1)
    moved = rig.deform()
    assert np.allclose(moved, srf.points + W[:, :1] * offset)  # CVs move by w * translation
    posed = rig.deformed_model()
    assert isinstance(posed, NurbsSurface) and np.array_equal(posed.weights, srf.weights)
    # A point of span (s, t) depends on CVs s..s+3, t..t+3 (cubic, clamped uniform knots, 7 spans):
    # all focal for u, v in [2, 5], so the (rational) basis sums to 1 there: the full translation.
    u, v = np.meshgrid(np.linspace(2, 5, 13), np.linspace(2, 5, 13), indexing="ij")
    assert np.allclose(posed.evaluate(u, v) - srf.evaluate(u, v), offset, atol=1e-12)
    # CVs of weight 0 (the unaffected ring) stay where they are
    assert np.allclose(moved[W[:, 0] == 0], srf.points[W[:, 0] == 0])


def test_warps_limits_inference_corrections_and_blends_work_on_cvs():
    srf, i, j = _bump_plane()
    col = i  # distance along u
    lin = Deformer("a", focal=col >= 8, falloff=(col >= 2) & (col < 8), metric="edges", warp=Warp.linear())
    cub = Deformer("b", focal=col >= 8, falloff=(col >= 2) & (col < 8), metric="edges", warp=Warp.cubic(),
                   max_weight=0.8, min_weight=0.1)
    w_lin, w_cub = lin.weights(srf), cub.weights(srf)
    x = w_lin[(col > 1) & (col < 8)]
    assert np.allclose(w_cub[(col > 1) & (col < 8)], 0.1 + 0.7 * (3 * x**2 - 2 * x**3), atol=1e-12)
    assert np.allclose(w_cub[col >= 8], 0.8) and np.allclose(w_cub[col < 1], 0.0)
    # no unaffected region painted: the CVs farthest from the focal region stand in (claim 13)
    flat, row = flat_plane()
    inf = Deformer("inf", focal=row == 60, falloff=row < 60, warp=Warp.linear(), min_weight=0.2).evaluate(flat)
    assert inf.regions.inferred_kinds == {"unaffected"}
    assert np.array_equal(np.flatnonzero(inf.regions.falloff_boundary), np.flatnonzero(row == 0))
    assert np.allclose(inf.weights[row == 0], 0.2) and np.allclose(inf.weights[row == 30], 0.2 + 0.8 * 0.5)
    # no focal region: the CVs farthest from the falloff boundary stand in (claim 11)
    nofocal = Deformer("nf", falloff=(row > 0) & (row < 60), warp=Warp.linear()).evaluate(flat)
    assert nofocal.regions.inferred_kinds == {"focal"} and nofocal.regions.focal_boundary[row == 30].all()
    assert np.allclose(nofocal.weights[row == 30], 1.0) and np.allclose(nofocal.weights[row == 15], 0.5, atol=1e-9)
    # corrections and the rig's explicit edits
    rig = Rig(srf, [lin, Deformer("c", focal=col <= 1, falloff=(col > 1) & (col <= 7), metric="edges")])
    rig.set_weights("a", [0, 1], 0.25)
    assert np.allclose(rig.raw_weights()[[0, 1], 0], 0.25)
    rig.undo()
    W = rig.weights()  # normalize: rows sum to 1 wherever any deformer weighs
    assert np.allclose(W.sum(axis=1)[W.max(axis=1) > 0], 1.0)
    rig.smooth_weights("a", np.flatnonzero(col == 5), strength=1.0)  # neighbours along the net
    assert np.all(np.isfinite(rig.weights()))
    with pytest.raises(RegionError, match="out of range"):
        Deformer("big", focal=[100]).weights(srf)


def test_every_control_moves_the_cvs():
    srf, i, j = _bump_plane()
    focal = (i >= 3) & (i <= 6)
    falloff = ((i == 2) | (i == 7))
    lat = LatticeControl.around(srf.points, shape=(2, 2, 2))
    lat.move_point((1, 1, 1), (0.0, 0.0, 1.0))
    curve = CurveControl([[0, 0, 0], [9, 9, 0]])
    curve.translate((0.0, 0.0, 0.5))
    patch = NurbsSurface(srf.control_points[::3, ::3] - [0, 0, 0.5], degree=(3, 3)).tessellate(2)
    surface = SurfaceControl(patch.vertices, patch.faces, patch.vertices + [0.0, 0.3, 0.2])  # the patch moved
    for ctl in (MatrixControl(pivot=srf.points.mean(axis=0)).rotate(20.0), lat, curve, surface):
        rig = Rig(srf, [Deformer("d", focal=focal, falloff=falloff, control=ctl)], blend="anchor")
        moved = rig.deform()
        w = rig.weights()[:, 0]
        want = srf.points + w[:, None] * (ctl.deform(srf.points) - srf.points)
        assert np.allclose(moved, want)
        assert not np.allclose(moved[focal], srf.points[focal])
        assert np.allclose(moved[w == 0], srf.points[w == 0])


def test_rig_on_a_curve_and_from_a_3dm_path(tmp_path):
    crv, theta = circle_arc_curve()
    crv.save(tmp_path / "arc.3dm")
    rig = Rig(tmp_path / "arc.3dm", [Deformer("tip", focal=[6], falloff=[2, 3, 4, 5],
                                                control=MatrixControl().translate((0, 0, 1)))], blend="anchor")
    assert rig.is_parametric and isinstance(rig.model, SplineCurve) and rig.mesh.n_vertices == 7
    posed = rig.deformed_model()
    assert isinstance(posed, SplineCurve)
    assert posed.evaluate(posed.domain[1])[2] == pytest.approx(1.0)  # the clamped end follows its CV
    assert posed.evaluate(posed.domain[0])[2] == pytest.approx(0.0)


def test_a_closed_cylinder_from_rhino_is_crossed_at_its_seam():
    """Rhino's cylinder repeats its seam CVs (columns 0 and 8 coincide): fronts and the net cross it."""
    R = 2.0
    rh = rhino3dm.NurbsSurface.CreateFromCylinder(rhino3dm.Cylinder(rhino3dm.Circle(R), 3.0))
    cyl = NurbsSurface.from_dict(rhino.surface_dict(rh, "cylinder"))
    assert cyl.shape == (9, 2) and np.allclose(cyl.control_points[0], cyl.control_points[8])
    col = np.arange(18) // 2  # CV column k: its Greville point is at 45 k degrees
    start = np.flatnonzero(col == 1)
    d = distance_field(cyl, start, "surface")
    # from 45 degrees to 315 degrees the short way is across the seam: an arc of 90 degrees
    assert np.allclose(d[col == 7], R * np.pi / 2, rtol=1e-4)
    assert np.allclose(d[col == 3], R * np.pi / 2, rtol=1e-4)
    e = distance_field(cyl, start, "edges")
    # Rhino's circle: four rational quarter arcs, corner CVs on the tangent square: each net step
    # (arc end to corner) is R tan(45 deg) = R; the seam's twins are 0 apart
    step = R
    assert np.allclose(e[col == 7], 2 * step) and np.allclose(e[col == 0], step) and np.allclose(e[col == 8], step)
    # a dab on the seam takes both twins (their Greville points coincide), so the region closes
    picked = cyl.cvs_near(cyl.greville_points()[0], 1e-6)
    assert set(np.flatnonzero(picked)) == {0, 16}
    seam = Deformer("seam", focal=(col == 0) | (col == 8), falloff=(col >= 1) & (col <= 7), warp=Warp.linear())
    w = seam.weights(cyl)
    assert np.allclose(w[col == 7], w[col == 1]) and np.allclose(w[col == 2], w[col == 6])
    # inferred unaffected side: the farthest CVs across the surface, at 180 degrees
    assert np.allclose(w[col == 4], 0.0) and np.allclose(w[col == 2], 0.5, atol=1e-3)
