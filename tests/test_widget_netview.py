"""widget/netview.py: a parametric model's display, on its own (no editor): the control net, the
surface colours carried from the CVs, the posed surface, CV picking and labels.

Expected values come from properties of the B-spline basis, not from the code: it sums to one
(a constant CV colour gives that colour everywhere) and it is affine invariant (a colour that is an
affine function of the CV positions is the same function of the surface point; moving every CV by
``t`` moves the surface by ``t``).
"""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import NurbsSurface, Rig
from falloff.widget.netview import NetView

from .nurbs_geometry import circle_arc_curve, flat_plane


@pytest.fixture
def plane() -> NetView:
    surface, _row = flat_plane(rows=7, columns=4, width=0.3)
    return NetView(Rig(surface), resolution=4)


def test_the_net_draws_every_cv_and_one_segment_per_hull_edge(plane):
    cvs = plane.model.points
    assert plane.model.shape == (4, 7)
    np.testing.assert_allclose(plane.point_attr.array, cvs, atol=1e-6)
    # the hull joins neighbours in the 4 x 7 grid: 3 x 7 + 4 x 6 = 45 edges, two ends each
    seg = np.asarray(plane.hull_attr.array).reshape(-1, 2, 3)
    assert len(seg) == 45
    lengths = np.linalg.norm(seg[:, 0] - seg[:, 1], axis=1)
    expect = sorted([0.1] * 21 + [1 / 6] * 24)  # 0.3 / 3 across, 1 / 6 along
    np.testing.assert_allclose(sorted(lengths), expect, rtol=1e-6)


def test_surface_colours_are_the_cv_colours_carried_by_the_basis(plane):
    n = len(plane.model.points)
    rgb, posed = plane.show(np.tile([0.2, 0.4, 0.6], (n, 1)), None)
    assert posed is None
    np.testing.assert_allclose(rgb, np.tile([0.2, 0.4, 0.6], (plane.mesh.n_vertices, 1)), atol=1e-9)
    np.testing.assert_allclose(plane.point_color.array, np.tile([0.2, 0.4, 0.6], (n, 1)), atol=1e-6)
    # red = x / 0.3, green = y, blue = 0.5: the same affine map of the drawn surface's points
    cvs = plane.model.points
    cv_rgb = np.c_[cvs[:, 0] / 0.3, cvs[:, 1], np.full(n, 0.5)]
    rgb, _ = plane.show(cv_rgb, None)
    p = plane.mesh.vertices
    np.testing.assert_allclose(rgb, np.c_[p[:, 0] / 0.3, p[:, 1], np.full(len(p), 0.5)], atol=1e-9)


def test_posed_cvs_move_the_surface_and_the_net(plane):
    n = len(plane.model.points)
    t = np.array([0.5, -0.25, 2.0])
    moved_cvs = plane.model.points + t
    _rgb, moved = plane.show(np.full((n, 3), 0.5), moved_cvs)
    np.testing.assert_allclose(moved, plane.mesh.vertices + t, atol=1e-9)
    np.testing.assert_allclose(plane.shown_cvs().vertices, moved_cvs)
    np.testing.assert_allclose(plane.point_attr.array, moved_cvs, atol=1e-6)
    # a bend that is not a translation: the engine's own surface on the posed CVs
    bent = plane.model.points.copy()
    bent[:, 2] = bent[:, 1] ** 2
    _rgb, moved = plane.show(np.full((n, 3), 0.5), bent)
    reference = NurbsSurface(bent.reshape(4, 7, 3), degree=(3, 3)).tessellation(4).mesh.vertices
    np.testing.assert_allclose(moved, reference, atol=1e-9)
    # back at rest
    _rgb, moved = plane.show(np.full((n, 3), 0.5), None)
    assert moved is None
    np.testing.assert_allclose(plane.shown_cvs().vertices, plane.model.points)


def test_picking_and_labels(plane):
    cvs = plane.model.points
    # a clamped surface passes through its corner CVs
    for k in (0, 6, 21, 27):
        assert plane.nearest(cvs[k]) == k
    near = plane.brush(cvs[0], 0.12)  # the corner CV and its neighbour across (0.1 away)
    assert near.dtype == bool and set(np.flatnonzero(near).tolist()) == {0, 7}
    assert plane.label(0) == "CV (0, 0)" and plane.label(7 + 2) == "CV (1, 2)" and plane.label(27) == "CV (3, 6)"


def test_a_curve_shows_as_a_tube_with_plain_cv_labels():
    curve = circle_arc_curve()[0]
    view = NetView(Rig(curve))
    assert not view.is_surface and view.label(3) == "CV 3"
    # a thin tube round the arc (radius 2 about the z axis, in z = 0): every drawn vertex lies at
    # one distance from the circle, small beside it
    p = view.mesh.vertices
    off = np.hypot(np.hypot(p[:, 0], p[:, 1]) - 2.0, p[:, 2])
    assert 0.0 < off.min() and off.max() < 0.1
    np.testing.assert_allclose(off, off.mean(), rtol=1e-2)
