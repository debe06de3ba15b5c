"""Deformation controls: expected positions come from geometry worked out by hand."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh
from falloff.engine import ControlError, Deformer, Mesh
from falloff.engine.controls import (
    CurveControl,
    LatticeControl,
    MatrixControl,
    SurfaceControl,
    closest_points_on_polyline,
    closest_points_on_triangles,
    control_from_dict,
    rotation_matrix,
)
from hypothesis import given, settings
from hypothesis import strategies as st

RNG = np.random.default_rng(7)
POINTS = RNG.uniform(-2.0, 2.0, size=(200, 3))


# ------------------------------------------------------------------------------- matrix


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


# ------------------------------------------------------------------------------ lattice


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


# -------------------------------------------------------------------------------- curve


LINE = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])


def test_curve_identity_and_translation():
    c = CurveControl(LINE)
    assert np.array_equal(c.deform(POINTS), POINTS)
    c.translate((0.0, 0.0, 2.0))
    np.testing.assert_allclose(c.deform(POINTS), POINTS + [0, 0, 2], atol=1e-12)
    np.testing.assert_allclose(c.position, [1.0, 0.0, 0.0])  # arc-length midpoint


def test_curve_points_follow_their_closest_curve_point():
    deformed = LINE.copy()
    deformed[1] += [0.0, 0.0, 1.0]
    c = CurveControl(LINE, deformed)
    p = np.array(
        [
            [0.25, 1.0, 0.0],  # closest: segment 0 at t = 0.25 -> moves 0.25 * (0, 0, 1)
            [1.5, -2.0, 3.0],  # segment 1 at t = 0.5 -> 0.5 * (0, 0, 1)
            [1.0, 5.0, 0.0],  # the moved vertex itself -> (0, 0, 1)
            [3.0, 0.5, 0.0],  # past the end (2, 0, 0), which did not move
            [-1.0, 0.0, 0.0],  # before the start
        ]
    )
    expect = p + np.array([[0, 0, 0.25], [0, 0, 0.5], [0, 0, 1.0], [0, 0, 0], [0, 0, 0]])
    np.testing.assert_allclose(c.deform(p), expect, atol=1e-12)


def test_closest_points_on_polyline_matches_dense_sampling():
    poly = np.array([[0, 0, 0], [1, 1, 0], [2, 0, 1], [2, 2, 2]], dtype=float)
    seg, t = closest_points_on_polyline(POINTS, poly)
    found = poly[seg] + t[:, None] * (poly[seg + 1] - poly[seg])
    ts = np.linspace(0, 1, 4001)
    samples = np.concatenate([poly[i] + ts[:, None] * (poly[i + 1] - poly[i]) for i in range(3)])
    dense = np.min(np.linalg.norm(POINTS[:, None] - samples[None], axis=2), axis=1)
    mine = np.linalg.norm(POINTS - found, axis=1)
    assert np.all(mine <= dense + 1e-12)
    assert np.all(dense - mine < 2e-3)  # sampling step ~ sqrt(2)/4000


def test_curve_rejects_bad_input():
    with pytest.raises(ControlError, match="at least 2"):
        CurveControl([[0, 0, 0]])
    with pytest.raises(ControlError, match="shape"):
        CurveControl(LINE, LINE[:2])


# ------------------------------------------------------------------------------ surface


QUAD_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
QUAD_F = np.array([[0, 1, 2], [0, 2, 3]])


def test_surface_identity_and_translation():
    c = SurfaceControl(QUAD_V, QUAD_F)
    assert np.array_equal(c.deform(POINTS), POINTS)
    c.translate((0.5, 0.5, 0.5))
    np.testing.assert_allclose(c.deform(POINTS), POINTS + 0.5, atol=1e-12)
    np.testing.assert_allclose(c.position, [0.5, 0.5, 0.0])


def test_surface_points_follow_barycentric_displacement():
    deformed = QUAD_V.copy()
    deformed[2] += [0.0, 0.0, 1.0]  # lift corner (1, 1)
    c = SurfaceControl(QUAD_V, QUAD_F, deformed)
    # Above triangle (0, 1, 2) at (0.75, 0.25): barycentric weight of corner 2 is y = 0.25.
    # Above triangle (0, 2, 3) at (0.25, 0.75): weight of corner 2 is x = 0.25.
    # Beyond the patch at (2, 2, 3): closest point is corner 2 itself -> full displacement.
    # Beyond edge x = 1 at (3, 0.5, 0): closest point (1, 0.5) on edge 1-2 -> 0.5.
    p = np.array([[0.75, 0.25, 2.0], [0.25, 0.75, -1.0], [2.0, 2.0, 3.0], [3.0, 0.5, 0.0]])
    expect = p + np.array([[0, 0, 0.25], [0, 0, 0.25], [0, 0, 1.0], [0, 0, 0.5]])
    np.testing.assert_allclose(c.deform(p), expect, atol=1e-12)


def test_closest_points_on_triangles_matches_trimesh():
    tri = RNG.uniform(-1, 1, size=(12, 3, 3))
    face, bary = closest_points_on_triangles(POINTS, tri)
    assert np.all(bary >= 0) and np.allclose(bary.sum(axis=1), 1.0)
    mine = np.einsum("pk,pkc->pc", bary, tri[face])
    # trimesh's per-triangle closest point, then the nearest over all triangles.
    best = np.full(len(POINTS), np.inf)
    for f in range(len(tri)):
        cp = trimesh.triangles.closest_point(np.repeat(tri[f : f + 1], len(POINTS), axis=0), POINTS)
        best = np.minimum(best, np.linalg.norm(cp - POINTS, axis=1))
    np.testing.assert_allclose(np.linalg.norm(mine - POINTS, axis=1), best, atol=1e-9)


def test_surface_rejects_bad_input():
    with pytest.raises(ControlError, match="index"):
        SurfaceControl(QUAD_V, [[0, 1, 9]])
    with pytest.raises(ControlError):
        SurfaceControl(QUAD_V, [[0.5, 1, 2]])
    with pytest.raises(ControlError):
        SurfaceControl(QUAD_V, QUAD_F, QUAD_V[:3])


# -------------------------------------------------------------------------- dicts, deformers


def _all_controls():
    lat = LatticeControl((0, 0, 0), (1, 2, 3), (3, 2, 4)).move_point((1, 1, 2), (0.1, 0.2, 0.3))
    deformed = LINE.copy()
    deformed[2] += 1.0
    return [
        MatrixControl(pivot=(1, 2, 3)).rotate(12.5, (0, 1, 0)).translate((0.1, 0, 0)),
        lat,
        CurveControl(LINE, deformed),
        SurfaceControl(QUAD_V, QUAD_F, QUAD_V + [0, 0, 0.5]),
    ]


@pytest.mark.parametrize("control", _all_controls(), ids=lambda c: c.kind)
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
    ctl = _all_controls()[1]
    d = Deformer("lat", focal=[0], falloff=[1, 2], control=ctl)
    back = Deformer.from_dict(json.loads(json.dumps(d.to_dict())))
    assert isinstance(back.control, LatticeControl)
    assert back.control == ctl


def test_control_position_stands_in_when_no_focal_or_unaffected_region():
    # A flat grid, every vertex in the falloff region: the vertex closest to the joint's pivot
    # plays the focal boundary, so it gets the full weight.
    xs, ys = np.meshgrid(np.linspace(0, 1, 11), np.linspace(0, 1, 11), indexing="ij")
    v = np.c_[xs.ravel(), ys.ravel(), np.zeros(121)]
    f = []
    for i in range(10):
        for j in range(10):
            a, b = i * 11 + j, (i + 1) * 11 + j
            f += [(a, b, b + 1), (a, b + 1, a + 1)]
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
    for ctl in _all_controls():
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


def test_tree_narrowed_search_equals_brute_force():
    # 60,000 points x 40 triangles is past the 2,000,000 pairs where a KD-tree narrows the search;
    # 3,000 points at a time stay below it and are compared with every triangle.
    tri = RNG.uniform(-1, 1, size=(40, 3, 3))
    pts = np.random.default_rng(2).uniform(-3, 3, size=(60_000, 3))
    tree = closest_points_on_triangles(pts, tri)
    for start in range(0, len(pts), 3000):
        face, bary = closest_points_on_triangles(pts[start : start + 3000], tri)
        np.testing.assert_array_equal(tree[0][start : start + 3000], face)
        np.testing.assert_array_equal(tree[1][start : start + 3000], bary)
