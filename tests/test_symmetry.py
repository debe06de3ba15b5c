"""Mirror symmetry: vertex matching (hand grid, homer), mirrored controls, Rig.mirror_deformer."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, Rig, Warp
from falloff.engine import controls as C
from falloff.engine.errors import SymmetryError
from falloff.engine.symmetry import mirror_control, mirror_map, mirrored_name

from .geometry import MESHES, grid

HOMER = MESHES / "homer.obj"


@pytest.fixture(scope="module")
def homer() -> Mesh:
    return Mesh.load(HOMER)


def test_grid_mirror_is_the_column_flip():
    v, f, col, row = grid(7, 5, 3.0, 2.0)  # x from 0 to 3: the plane is x = 1.5
    m = mirror_map(Mesh(v, f), "x")
    assert m.center == pytest.approx(1.5) and m.symmetric and m.share == 1.0
    # vertex (c, r) mirrors (6 - c, r), by construction of the grid
    expect = np.array([np.flatnonzero((col == 6 - c) & (row == r))[0] for c, r in zip(col, row, strict=True)])
    np.testing.assert_array_equal(m.index, expect)
    np.testing.assert_array_equal(m.index[m.index], np.arange(len(v)))  # an involution
    assert m.describe() == "symmetric in x"
    sel = np.zeros(len(v), bool)
    sel[(col == 0) & (row == 2)] = True
    both = m.mirror_mask(sel)
    assert set(np.flatnonzero(both)) == {
        np.flatnonzero((col == 0) & (row == 2))[0],
        np.flatnonzero((col == 6) & (row == 2))[0],
    }


def test_asymmetric_mesh_is_reported():
    v, f, col, row = grid(7, 5, 3.0, 2.0)
    v = v.copy()
    v[col >= 4, 2] += 1.0  # lift the right side out of the plane: no mirror for those vertices
    m = mirror_map(Mesh(v, f), "x", tolerance=0.25)
    # columns 0..2 lose their partners (their images land under the lifted side, the nearest vertex
    # half a column away at best), 4..6 too; only column 3, on the plane, mirrors itself
    assert np.flatnonzero(m.matched).tolist() == np.flatnonzero(col == 3).tolist()
    assert not m.symmetric and "not symmetric" in m.describe()
    with pytest.raises(SymmetryError, match="'x', 'y' or 'z'"):
        mirror_map(Mesh(v, f), "w")


def test_homer_mirrors_itself(homer):
    m = mirror_map(homer, "x")
    assert m.symmetric, m.describe()
    ok = m.matched
    # every partner lies within the tolerance of the exact mirror image
    img = m.reflect(homer.vertices[ok])
    assert np.all(np.linalg.norm(img - homer.vertices[m.index[ok]], axis=1) <= m.tolerance + 1e-12)
    # closest-point matching on a mesh triangulated differently on each side is almost an involution
    back = m.index[m.index[ok]]
    assert np.mean(back == np.flatnonzero(ok)) > 0.6
    left = homer.vertices[:, 0] < m.center - 0.05
    assert np.all(homer.vertices[m.index[left & ok], 0] > m.center)


def _reflect(p, axis=0, c=0.25):
    q = np.array(p, dtype=np.float64)
    q[..., axis] = 2 * c - q[..., axis]
    return q


@pytest.mark.parametrize("kind", ["matrix", "lattice", "curve", "surface"])
def test_mirrored_control_acts_as_the_mirror_image(kind):
    v, f, _, _ = grid(3, 3, 0.5, 0.5)  # x in [0, 0.5]: plane x = 0.25
    m = mirror_map(Mesh(v, f), "x")
    rng = np.random.default_rng(3)
    if kind == "matrix":
        ctl = C.MatrixControl(pivot=[0.1, 0.2, 0.0]).rotate(30, (0.2, 1.0, 0.3)).translate([0.05, -0.02, 0.01])
    elif kind == "lattice":
        ctl = C.LatticeControl([0.0, 0.0, -0.1], [0.2, 0.5, 0.1], shape=(2, 3, 2))
        ctl.move_point((1, 2, 1), [0.03, 0.05, -0.02])
    elif kind == "curve":
        ctl = C.CurveControl(np.array([[0.1, 0.0, 0.0], [0.12, 0.25, 0.0], [0.1, 0.5, 0.0]]))
        ctl.deformed = ctl.rest + [[0.0, 0.0, 0.0], [0.05, 0.0, 0.02], [0.1, 0.0, 0.0]]
    else:
        ctl = C.SurfaceControl(np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.1, 0.3, 0.0]]), np.array([[0, 1, 2]]))
        ctl.deformed = ctl.vertices + [[0.0, 0.0, 0.05], [0.02, 0.0, 0.05], [0.0, 0.01, 0.08]]
    new = mirror_control(ctl, m)
    assert new.kind == kind
    p = rng.uniform([0.0, 0.0, -0.05], [0.2, 0.5, 0.05], size=(40, 3))
    # R(control(p)) == new(R(p)), with R the reflection in x = 0.25 written out by hand
    np.testing.assert_allclose(new.deform(_reflect(p)), _reflect(ctl.deform(p)), atol=1e-9)
    np.testing.assert_allclose(new.position, _reflect(ctl.position), atol=1e-12)


def test_mirrored_names():
    assert mirrored_name("hand_L") == "hand_R"
    assert mirrored_name("l_arm") == "r_arm"
    assert mirrored_name("rightBrow") == "leftBrow"
    assert mirrored_name("jaw", taken=["jaw_mirror"]) == "jaw_mirror2"


def test_rig_mirror_deformer_on_homer(homer):
    rig = Rig(homer, blend="none")
    m = rig.mirror("x")
    v = homer.vertices
    # a hand on one side: the vertices far out in -x
    far = v[:, 0] < m.center - 0.17
    ring = (v[:, 0] < m.center - 0.12) & ~far
    ctl = C.MatrixControl(pivot=v[far].mean(axis=0)).rotate(25, (0, 0, 1))
    rig.add(
        Deformer("hand_L", focal=far, falloff=ring, metric="surface", warp=Warp.linear(), max_weight=0.9, control=ctl)
    )
    some = np.flatnonzero(ring)[:5]
    rig.set_weights("hand_L", some, 0.25)
    rig.add_weights("hand_L", np.flatnonzero(far)[:3], -0.2)
    rig.clear_history()
    name = rig.mirror_deformer("hand_L")
    assert name == "hand_R" and rig.history == ["mirror hand_L"]
    d = rig["hand_R"]
    assert d.metric == "surface" and d.warp == Warp.linear() and d.max_weight == 0.9
    # every region vertex lies on the other side, at the mirror image within the tolerance
    for mine, theirs in ((d.focal, np.flatnonzero(far)), (d.falloff, np.flatnonzero(ring))):
        assert np.all(v[mine, 0] > m.center)
        img = m.reflect(v[theirs])
        dist, _ = Mesh(v[mine], np.zeros((0, 3), int)).kdtree.query(img)
        assert np.mean(dist <= m.tolerance) > 0.95
    oi, ov = d.overrides
    np.testing.assert_allclose(ov, 0.25)
    np.testing.assert_array_equal(np.sort(oi), np.unique(m.index[some]))
    np.testing.assert_allclose(d.offsets[1], -0.2)
    np.testing.assert_allclose(d.control.position, m.reflect(ctl.position))
    # the weights match side for side (closest-point partners, so up to the tessellation)
    w = rig.raw_weights()
    src = np.flatnonzero((far | ring) & m.matched)
    err = np.abs(w[src, 0] - w[m.index[src], 1])
    assert np.median(err) < 0.05 and np.mean(err) < 0.1
    # the posed mirror moves the other hand the mirrored way (the deformation of the two sides mirrors)
    moved = rig.deform()
    a = np.flatnonzero(far & m.matched)
    np.testing.assert_allclose(m.reflect(moved[a]), moved[m.index[a]], atol=0.03)
    rig.undo()
    assert rig.names == ["hand_L"]


def test_mirror_deformer_refuses_an_asymmetric_mesh(real_mesh):
    bunny = real_mesh("stanford-bunny")
    rig = Rig(bunny)
    rig.add(Deformer("ear", focal=np.flatnonzero(bunny.vertices[:, 1] > np.percentile(bunny.vertices[:, 1], 90))))
    with pytest.raises(SymmetryError, match="not symmetric"):
        rig.mirror_deformer("ear")
    assert rig.names == ["ear"]
