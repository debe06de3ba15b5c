"""``controls/base.py`` and the package: what every control is (``to_dict`` round trips,
:func:`control_from_dict`, ``assign``, copies), the moved-points base and the point checks.

Each kind's own geometry is tested in test_controls_matrix/lattice/curve/surface.py."""

from __future__ import annotations

import json

import numpy as np
import pytest
from falloff.engine import ControlError, Deformer, Mesh
from falloff.engine.controls import (
    CONTROL_KINDS,
    CurveControl,
    LatticeControl,
    MatrixControl,
    SurfaceControl,
    control_from_dict,
)
from falloff.engine.controls import base as B

from .geometry import LINE, QUAD_F, QUAD_V, cloud, grid
from .rigs import every_control

POINTS = cloud()


@pytest.mark.parametrize("control", every_control(), ids=lambda c: c.kind)
def test_to_dict_round_trip_through_json(control):
    d = json.loads(json.dumps(control.to_dict()))
    back = control_from_dict(d)
    assert back == control and back is not control
    assert back.kind == control.kind
    np.testing.assert_array_equal(back.deform(POINTS), control.deform(POINTS))
    assert isinstance(back.position, np.ndarray) and back.position.shape == (3,)
    assert back.position.dtype == np.float64
    copy = control.copy()
    assert copy == control and copy is not control


@pytest.mark.parametrize(
    "bad",
    [
        None,
        [],
        {"kind": "blob"},
        {"kind": "matrix", "matrix": "eye"},
        {"kind": "lattice", "lower": [0, 0, 0]},
        {"kind": "lattice", "lower": [0, 0, 0], "upper": [1, 1, 1], "shape": [2, 2, 2], "points": [[0, 0, 0]]},
        {"kind": "curve", "rest": [[0, 0]]},
        {"kind": "surface", "vertices": [[0, 0, 0]], "faces": [[0, 0, 5]]},
    ],
)
def test_control_from_dict_rejects_malformed(bad):
    with pytest.raises(ControlError):
        control_from_dict(bad)


def test_assign_keeps_identity():
    a = MatrixControl(pivot=(0, 0, 0))
    b = MatrixControl(pivot=(1, 1, 1)).translate((0, 0, 3))
    a.assign(b)
    assert a == b and a is not b
    with pytest.raises(ControlError):
        a.assign(CurveControl(LINE))


def test_deformer_saves_and_restores_its_control():
    ctl = every_control()[1]
    d = Deformer("lat", focal=[0], falloff=[1, 2], control=ctl)
    back = Deformer.from_dict(json.loads(json.dumps(d.to_dict())))
    assert isinstance(back.control, LatticeControl)
    assert back.control == ctl


def test_control_position_stands_in_when_no_focal_or_unaffected_region():
    # A flat grid, every vertex in the falloff region: the vertex closest to the joint's pivot
    # plays the focal boundary, so it gets the full weight.
    v, f, _, _ = grid(11, 11)
    mesh = Mesh(v, f)
    pivot = np.array([0.31, 0.69, 0.2])
    d = Deformer("joint", falloff=np.arange(121), control=MatrixControl(pivot=pivot))
    w = d.weights(mesh)
    nearest = int(np.argmin(np.linalg.norm(v - pivot, axis=1)))
    assert w[nearest] == pytest.approx(1.0)
    assert np.argmax(w) == nearest


def test_large_point_sets_are_processed_in_blocks_correctly():
    # More points than one processing block (2048; 16384 for lattices): results must not depend
    # on where blocks split, and translations stay exact translations.
    big = np.random.default_rng(1).uniform(-2.0, 2.0, size=(20000, 3))
    t = np.array([0.0, 0.25, -0.5])
    for ctl in every_control():
        whole = ctl.deform(big)
        pieces = np.concatenate([ctl.deform(big[i : i + 1500]) for i in range(0, len(big), 1500)])
        np.testing.assert_array_equal(whole, pieces)
    moved = [
        CurveControl(LINE).translate(t),
        SurfaceControl(QUAD_V, QUAD_F).translate(t),
        LatticeControl((-2.5, -2.5, -2.5), (2.5, 2.5, 2.5), (2, 3, 2)).translate(t),
    ]
    for ctl in moved:
        np.testing.assert_allclose(ctl.deform(big), big + t, rtol=0, atol=1e-12)


def test_every_kind_is_registered_and_rebuilt_by_its_own_class():
    assert [c.kind for c in every_control()] == list(CONTROL_KINDS)
    for c in every_control():
        assert type(control_from_dict(c.to_dict())) is type(c)
    ctl = every_control()[0]
    copy = control_from_dict(ctl)  # a control itself: a copy
    assert copy == ctl and copy is not ctl


def test_as_points_takes_one_point_or_rows_and_names_the_fix(raises):
    np.testing.assert_array_equal(B.as_points([1, 2, 3]), [[1.0, 2.0, 3.0]])
    got = B.as_points(np.arange(6, dtype=np.int32).reshape(2, 3))
    assert got.dtype == np.float64 and got.tolist() == [[0, 1, 2], [3, 4, 5]]
    with raises(ControlError, "pins", "shape (n, 3)", "(2, 2)", "one row per point"):
        B.as_points([[0, 0], [1, 1]], "pins")
    with raises(ControlError, "NaN", "drop those rows"):
        B.as_points([[0, np.inf, 0]])
    with raises(ControlError, "array of numbers"):
        B.as_points([["a", "b", "c"]])


def test_as_vec3_takes_three_finite_numbers(raises):
    v = B.as_vec3([[1], [2], [3]], "pivot")
    assert v.shape == (3,) and v.tolist() == [1.0, 2.0, 3.0]
    with raises(ControlError, "pivot", "3 numbers", "got 2"):
        B.as_vec3([1, 2], "pivot")
    with raises(ControlError, "pivot", "finite"):
        B.as_vec3([1, np.nan, 3], "pivot")
    with raises(ControlError, "pivot", "3 numbers"):
        B.as_vec3("xyz", "pivot")


@pytest.mark.parametrize("make", [lambda: CurveControl(LINE), lambda: SurfaceControl(QUAD_V, QUAD_F)])
def test_moved_points_are_set_translated_and_reset(make, raises):
    c = make()
    rest = c.deformed
    assert c.is_identity()
    c.deformed = rest + [0.0, 0.0, 1.0]
    assert not c.is_identity()
    np.testing.assert_array_equal(c.deformed, rest + [0, 0, 1])
    c.deformed[0] = 99.0  # a copy: the control does not change
    np.testing.assert_array_equal(c.deformed, rest + [0, 0, 1])
    assert c.translate((1.0, 0.0, -1.0)) is c
    np.testing.assert_array_equal(c.deformed, rest + [1, 0, 0])
    assert c.reset() is c and c.is_identity()
    with raises(ControlError, "deformed", f"{rest.shape}"):
        c.deformed = rest[:2]
