"""``controls/matrix.py``: affine joints about a pivot, by hand geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from falloff.engine import ControlError
from falloff.engine.controls import MatrixControl, rotation_matrix
from hypothesis import given, settings
from hypothesis import strategies as st

from .geometry import cloud

POINTS = cloud()

def test_matrix_identity_is_rest_pose():
    c = MatrixControl(pivot=(0.3, -1.0, 2.0))
    assert c.is_identity()
    assert np.array_equal(c.deform(POINTS), POINTS)


def test_matrix_translation_moves_every_point_by_t():
    t = np.array([0.5, -0.25, 2.0])
    c = MatrixControl(pivot=(1.0, 2.0, 3.0)).translate(t)
    np.testing.assert_allclose(c.deform(POINTS), POINTS + t, rtol=0, atol=1e-12)
    assert np.array_equal(c.position, [1.0, 2.0, 3.0])  # the pivot, not the moved joint


def test_matrix_rotation_about_pivot_quarter_turn():
    pivot = np.array([1.0, 1.0, 0.0])
    c = MatrixControl(pivot=pivot).rotate(90.0, (0, 0, 1))
    # A quarter turn about +z takes pivot + x to pivot + y and pivot + y to pivot - x.
    out = c.deform([pivot + [1, 0, 0], pivot + [0, 1, 0], pivot, pivot + [0, 0, 5]])
    np.testing.assert_allclose(out, [pivot + [0, 1, 0], pivot + [-1, 0, 0], pivot, pivot + [0, 0, 5]], atol=1e-12)


def test_matrix_scale_about_pivot():
    pivot = np.array([0.0, 2.0, 0.0])
    c = MatrixControl(pivot=pivot).scale(2.0)
    np.testing.assert_allclose(c.deform(POINTS), pivot + 2.0 * (POINTS - pivot), atol=1e-12)
    c2 = MatrixControl().scale((1.0, 3.0, 0.5))
    np.testing.assert_allclose(c2.deform(POINTS), POINTS * [1.0, 3.0, 0.5], atol=1e-12)


def test_matrix_world_matrix_is_the_same_map():
    c = MatrixControl(pivot=(0.2, 0.4, -0.1)).rotate(33.0, (1, 2, 3)).translate((1, 0, 0)).scale(1.5)
    homo = np.c_[POINTS, np.ones(len(POINTS))] @ c.world_matrix().T
    np.testing.assert_allclose(c.deform(POINTS), homo[:, :3], atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    angle=st.floats(-720, 720),
    axis=st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda a: np.linalg.norm(a) > 1e-3),
)
def test_rotation_matrix_is_a_rotation(angle, axis):
    r = rotation_matrix(angle, axis)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert math.isclose(np.linalg.det(r), 1.0, abs_tol=1e-12)
    a = np.asarray(axis) / np.linalg.norm(axis)
    np.testing.assert_allclose(r @ a, a, atol=1e-12)  # the axis is fixed


def test_matrix_rejects_bad_input():
    with pytest.raises(ControlError):
        MatrixControl(np.eye(3))
    with pytest.raises(ControlError):
        MatrixControl(np.full((4, 4), np.nan))
    bad = np.eye(4)
    bad[3, 0] = 1.0
    with pytest.raises(ControlError, match="affine"):
        MatrixControl(bad)
    with pytest.raises(ControlError):
        MatrixControl().rotate(10, (0, 0, 0))
    with pytest.raises(ControlError):
        MatrixControl().deform([[np.nan, 0, 0]])


def test_matrix_setters_copy_and_reset_returns_to_rest():
    m = np.eye(4)
    m[:3, 3] = [1.0, 2.0, 3.0]
    c = MatrixControl(m, pivot=(5, 5, 5))
    m[0, 3] = 100.0  # the control keeps its own copy
    got = c.matrix
    got[1, 3] = 100.0
    np.testing.assert_array_equal(c.matrix[:3, 3], [1, 2, 3])
    c.pivot = (0, 0, 1)
    np.testing.assert_array_equal(c.position, [0, 0, 1])
    assert not c.is_identity() and c.reset() is c and c.is_identity()
    np.testing.assert_array_equal(c.pivot, [0, 0, 1])  # reset keeps the pivot


def test_rotation_matrix_in_radians_is_the_same_turn():
    np.testing.assert_allclose(rotation_matrix(np.pi / 2, (0, 0, 2), degrees=False), rotation_matrix(90, (0, 0, 1)))
    np.testing.assert_allclose(rotation_matrix(90, (0, 0, 1)), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
