"""engine/skinning.py: points moved by weighted controls, joints, and the mesh a skinned export writes."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Mesh, NurbsSurface, RigError
from falloff.engine.controls import MatrixControl
from falloff.engine.skinning import deform, deformed_model, joint_matrices, joint_pivots, skin_mesh

from .geometry import grid


def _square() -> Mesh:
    v, f, _, _ = grid(3, 3)
    return Mesh(v, f, name="sq")


def test_each_point_moves_by_its_weight_times_the_translation():
    m = _square()
    rest = m.vertices
    w = np.zeros((m.n_vertices, 2))
    w[:, 0] = np.linspace(0, 1, m.n_vertices)
    w[:4, 1] = 0.5
    t1, t2 = np.array([0.0, 0.0, 2.0]), np.array([1.0, 0.0, 0.0])
    controls = [MatrixControl().translate(t1), MatrixControl().translate(t2)]
    np.testing.assert_allclose(deform(rest, w, controls), rest + w[:, :1] * t1 + w[:, 1:] * t2, atol=1e-12)


def test_no_control_or_zero_weight_moves_nothing_and_a_wrong_shape_is_refused():
    m = _square()
    w = np.ones((m.n_vertices, 2))
    got = deform(m.vertices, w, [None, MatrixControl()])  # no control; an identity
    np.testing.assert_array_equal(got, m.vertices)
    assert got is not m.vertices
    with pytest.raises(RigError, match="shape"):
        deform(m.vertices, w[:, :1], [None, None])


def test_a_rotation_with_full_weight_is_rigid():
    m = _square()
    ctl = MatrixControl(pivot=(0.5, 0.5, 0)).rotate(90, (0, 0, 1))
    v = m.vertices
    expect = np.c_[0.5 - (v[:, 1] - 0.5), 0.5 + (v[:, 0] - 0.5), v[:, 2]]  # a quarter turn about the pivot
    np.testing.assert_allclose(deform(v, np.ones((len(v), 1)), [ctl]), expect, atol=1e-12)


def test_joint_pivots_use_the_position_else_the_weighted_centroid():
    m = _square()
    raw = np.zeros((m.n_vertices, 3))
    raw[[0, 2], 1] = [1.0, 3.0]  # centroid 1/4 of vertex 0 and 3/4 of vertex 2
    got = joint_pivots([np.array([1.0, 2.0, 3.0]), None, None], raw, m)
    np.testing.assert_array_equal(got[0], [1, 2, 3])
    np.testing.assert_allclose(got[1], 0.25 * m.vertices[0] + 0.75 * m.vertices[2])
    np.testing.assert_allclose(got[2], m.centroid)  # weighs nothing
    with pytest.raises(RigError, match="own weights"):
        joint_pivots([None], None, m)


def test_joint_matrices_only_for_matrix_controls():
    ctl = MatrixControl().translate((1, 2, 3))
    got = joint_matrices([ctl, None, object()])
    np.testing.assert_array_equal(got[0], ctl.matrix)
    assert got[1] is None and got[2] is None


def test_a_mesh_skins_itself_and_a_surface_its_tessellation():
    m = _square()
    w = np.ones((m.n_vertices, 1))
    mesh, ww = skin_mesh(m, w)
    assert mesh is m and ww is w
    cps = np.zeros((4, 4, 3))
    cps[..., 0], cps[..., 1] = np.meshgrid(np.arange(4.0), np.arange(4.0), indexing="ij")
    s = NurbsSurface(cps)
    cv = np.zeros((16, 1))
    cv[:, 0] = 0.5  # a constant on the CVs is that constant on the surface (partition of unity)
    mesh, ww = skin_mesh(s, cv, resolution=2)
    assert mesh.n_vertices == 3 * 3  # one knot span each way (4 CVs, cubic), 2 quads per span
    assert ww.shape == (mesh.n_vertices, 1)
    np.testing.assert_allclose(ww, 0.5, atol=1e-12)


def test_deformed_model_keeps_faces_or_knots():
    m = _square()
    moved = m.vertices + [0, 0, 1]
    out = deformed_model(m, moved)
    np.testing.assert_array_equal(out.faces, m.faces)
    np.testing.assert_array_equal(out.vertices, moved)
