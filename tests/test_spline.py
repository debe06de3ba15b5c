"""engine/spline.py: rational B-spline curves, against geomdl and circles by hand."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import NurbsError, SplineCurve
from geomdl import NURBS

C45 = 0.5 * np.sqrt(2)


def _quarter_circle(radius: float = 2.0) -> SplineCurve:
    """A rational quadratic quarter circle in the xy plane, centred on the origin."""
    r = radius
    return SplineCurve([[r, 0, 0], [r, r, 0], [0, r, 0]], degree=2, weights=[1, C45, 1])


def test_curve_points_and_arc_length():
    # a rational quadratic quarter circle of radius 2: exact circle, length pi
    c = 0.5 * np.sqrt(2)
    crv = _quarter_circle()
    t = np.linspace(0, 1, 50)
    pts = crv.evaluate(t)
    assert np.allclose(np.linalg.norm(pts, axis=1), 2.0, atol=1e-14)
    assert crv.arc_length(0, 1) == pytest.approx(np.pi, rel=1e-12)
    peer = NURBS.Curve()
    peer.degree = 2
    peer.ctrlptsw = [[2, 0, 0, 1], [2 * c, 2 * c, 0, c], [0, 2, 0, 1]]
    peer.knotvector = [0, 0, 0, 1, 1, 1]
    assert np.allclose(pts, peer.evaluate_list(list(t)), atol=1e-13)


def test_the_derivative_of_a_circle_is_tangent_to_it():
    crv = _quarter_circle()
    t = np.linspace(0, 1, 9)
    p, dp = crv.evaluate(t), crv.derivative(t)
    np.testing.assert_allclose(np.einsum("ij,ij->i", p, dp), 0.0, atol=1e-12)  # radius _|_ tangent
    # finite differences agree away from the ends
    h = 1e-6
    fd = (crv.evaluate(t[1:-1] + h) - crv.evaluate(t[1:-1] - h)) / (2 * h)
    np.testing.assert_allclose(dp[1:-1], fd, atol=1e-6)


def test_the_tube_rings_lie_at_the_radius_and_carry_the_curve_basis():
    crv = _quarter_circle()
    tube = crv.tube(radius=0.1, sides=6, resolution=4)
    centres = np.repeat(crv.tessellation(4).mesh.vertices, 6, axis=0)
    np.testing.assert_allclose(np.linalg.norm(tube.mesh.vertices - centres, axis=1), 0.1, atol=1e-12)
    ones = np.ones((crv.n_points, 1))
    np.testing.assert_allclose(tube.interpolate(ones), 1.0, atol=1e-12)  # partition of unity
    with pytest.raises(NurbsError, match="at least 3 sides"):
        crv.tube(sides=2)


def test_with_points_keeps_degree_knots_and_weights():
    crv = _quarter_circle()
    moved = crv.with_points(crv.points + [0, 0, 1])
    assert moved.degree == 2 and np.array_equal(moved.knots, crv.knots) and np.array_equal(moved.weights, crv.weights)
    np.testing.assert_allclose(moved.evaluate(0.5), crv.evaluate(0.5) + [0, 0, 1], atol=1e-14)
    with pytest.raises(NurbsError, match=r"\(3, 3\)"):
        crv.with_points(np.zeros((4, 3)))
