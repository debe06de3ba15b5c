"""``controls/lattice.py``: Bernstein free-form lattices, by hand polynomials."""

from __future__ import annotations

import math

import numpy as np
import pytest
from falloff.engine import ControlError
from falloff.engine.controls import LatticeControl, rotation_matrix

from .geometry import cloud

POINTS = cloud()

@pytest.mark.parametrize("shape", [(2, 2, 2), (3, 4, 5), (4, 2, 3)])
def test_lattice_undeformed_is_identity(shape):
    c = LatticeControl((-2.5, -2.5, -2.5), (2.5, 2.5, 2.5), shape)
    assert c.is_identity()
    np.testing.assert_allclose(c.deform(POINTS), POINTS, rtol=0, atol=1e-12)


def test_lattice_translated_is_translation():
    t = np.array([0.1, -0.7, 0.3])
    c = LatticeControl((-2.5, -2.5, -2.5), (2.5, 2.5, 2.5), (3, 3, 4)).translate(t)
    np.testing.assert_allclose(c.deform(POINTS), POINTS + t, rtol=0, atol=1e-12)


def test_lattice_affine_control_points_give_the_affine_map():
    # Bernstein polynomials reproduce linear functions: transforming every control point by an
    # affine map transforms every embedded point by the same map.
    c = LatticeControl((-2.5, -2.5, -2.5), (2.5, 2.5, 2.5), (3, 3, 3))
    r = rotation_matrix(40.0, (1, 1, 0)) * 1.3
    c.points = c.rest_points() @ r.T + [1.0, 2.0, 3.0]
    np.testing.assert_allclose(c.deform(POINTS), POINTS @ r.T + [1.0, 2.0, 3.0], atol=1e-12)


def test_lattice_corner_moves_trilinearly():
    # Degree 1 in each direction: the weight of corner (1, 1, 1) is s * t * u.
    c = LatticeControl((0, 0, 0), (1, 2, 4), (2, 2, 2))
    d = np.array([0.0, 0.0, 1.0])
    c.move_point((1, 1, 1), d)
    p = np.array([[0.5, 1.0, 2.0], [0.25, 0.5, 1.0], [1.0, 2.0, 4.0], [0.0, 0.0, 0.0]])
    stu = p / [1, 2, 4]
    expect = p + np.prod(stu, axis=1)[:, None] * d
    np.testing.assert_allclose(c.deform(p), expect, atol=1e-12)


def test_lattice_quadratic_centre_point():
    # 3x3x3: the centre control point has weight B_1^2(s) B_1^2(t) B_1^2(u), B_1^2(x) = 2x(1-x).
    c = LatticeControl((0, 0, 0), (1, 1, 1), (3, 3, 3))
    c.move_point((1, 1, 1), (1.0, 0.0, 0.0))
    p = np.array([[0.5, 0.5, 0.5], [0.2, 0.5, 0.9]])
    b = lambda x: 2 * x * (1 - x)  # noqa: E731
    expect = p.copy()
    expect[:, 0] += b(p[:, 0]) * b(p[:, 1]) * b(p[:, 2])
    np.testing.assert_allclose(c.deform(p), expect, atol=1e-12)
    assert math.isclose(c.deform(p)[0, 0], 0.5 + 0.125)


def test_lattice_outside_points():
    c = LatticeControl((0, 0, 0), (1, 1, 1), (2, 2, 2)).translate((0, 0, 1))
    outside = np.array([[2.0, 0.5, 0.5], [-1.0, -1.0, -1.0]])
    assert np.array_equal(c.deform(outside), outside)  # "rest": untouched
    c.outside = "clamp"
    np.testing.assert_allclose(c.deform(outside), outside + [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(c.position, [0.5, 0.5, 0.5])


def test_lattice_around_encloses_points():
    c = LatticeControl.around(POINTS, (3, 3, 3))
    assert np.all(c.local_coordinates(POINTS) > 0) and np.all(c.local_coordinates(POINTS) < 1)
    np.testing.assert_allclose(c.deform(POINTS), POINTS, atol=1e-12)


def test_lattice_rejects_bad_input():
    with pytest.raises(ControlError, match="empty"):
        LatticeControl((0, 0, 0), (1, 0, 1))
    with pytest.raises(ControlError):
        LatticeControl((0, 0, 0), (1, 1, 1), (1, 2, 2))
    c = LatticeControl((0, 0, 0), (1, 1, 1))
    with pytest.raises(ControlError, match="shape"):
        c.points = np.zeros((3, 3, 3, 3))
    with pytest.raises(ControlError, match="out of range"):
        c.move_point((2, 0, 0), (0, 0, 1))


def test_lattice_rest_points_span_the_box_evenly_and_reset_returns_to_them():
    c = LatticeControl((0, -1, 2), (2, 1, 3), (3, 2, 2))
    rest = c.rest_points()
    assert rest.shape == (3, 2, 2, 3)
    np.testing.assert_array_equal(rest[:, 0, 0, 0], [0, 1, 2])
    np.testing.assert_array_equal(rest[0, :, 0, 1], [-1, 1])
    np.testing.assert_array_equal(rest[0, 0, :, 2], [2, 3])
    c.move_point((2, 1, 1), (0, 0, 1))
    assert not c.is_identity()
    got = c.points
    got[...] = 0.0  # a copy
    assert c.points[2, 1, 1, 2] == 4.0
    assert c.reset() is c and c.is_identity()


def test_lattice_local_coordinates_are_0_at_lower_and_1_at_upper():
    c = LatticeControl((0, -1, 2), (2, 1, 3))
    stu = c.local_coordinates([[0, -1, 2], [2, 1, 3], [1, 0, 2.25], [4, -3, 2]])
    np.testing.assert_allclose(stu, [[0, 0, 0], [1, 1, 1], [0.5, 0.5, 0.25], [2, -1, 0]])
