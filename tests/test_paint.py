"""engine.paint: weight brushes on a flat grid (distances known by hand), symmetric edits, pose
read-back, picking through a displayed (deformed) copy, and the limb centre under a view ray."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from falloff.engine import Deformer, Mesh, Rig
from falloff.engine import controls as C
from falloff.engine import paint as P
from falloff.engine import selection as S

from .geometry import grid


@pytest.fixture
def flat():
    v, f, col, row = grid(21, 21, 2.0, 2.0)  # spacing 0.1, x and y in [0, 2]
    rig = Rig(
        Mesh(v, f), [Deformer("d", focal=np.flatnonzero(row >= 15), falloff=np.flatnonzero((row >= 5) & (row < 15)))]
    )
    rig.clear_history()
    rig.col, rig.row = col, row
    return rig


def test_brush_profile_is_hard_inside_and_eases_out(flat):
    mesh = flat.mesh
    c = np.flatnonzero((flat.col == 10) & (flat.row == 10))[0]
    idx, f = P.brush_profile(mesh, mesh.vertices[c], 0.4, softness=0.5)
    # on a plane the surface distance of grid vertices along the axes is exact; r_in = 0.2
    d = np.linalg.norm(mesh.vertices[idx] - mesh.vertices[c], axis=1)
    on_axis = (np.abs(mesh.vertices[idx] - mesh.vertices[c]) < 1e-9).any(axis=1)
    t = np.clip((d - 0.2) / 0.2, 0, 1)
    np.testing.assert_allclose(f[on_axis], 1 - t[on_axis] ** 2 * (3 - 2 * t[on_axis]), atol=1e-9)
    assert np.all(f[d <= 0.2 + 1e-9] == 1.0)
    three = np.isclose(d, 0.3) & on_axis  # half way through the soft band: smoothstep(0.5) = 0.5
    assert three.sum() == 4 and np.allclose(f[three], 0.5)
    hard_idx, hard = P.brush_profile(mesh, mesh.vertices[c], 0.4, softness=0.0)
    assert np.all(hard == 1.0) and set(hard_idx) >= set(idx)


def test_value_add_smooth_and_flood(flat):
    rig = flat
    w0 = rig.deformer_weights("d")
    idx = np.array([5 * 21 + 3, 8 * 21 + 4, 12 * 21 + 6])
    f = np.array([1.0, 0.5, 0.25])
    P.weight_dab(rig, "d", "value", idx, f, value=0.8, strength=0.5)
    expect = w0[idx] + (0.8 - w0[idx]) * 0.5 * f
    np.testing.assert_allclose(rig.deformer_weights("d")[idx], expect, atol=1e-12)
    assert rig.history == ["set weights d"]
    oi, ov = rig["d"].overrides
    np.testing.assert_array_equal(oi, np.sort(idx))
    # add: an offset of value * strength * factor (subtract: the negative)
    j = np.array([7 * 21 + 10])
    before = rig.deformer_weights("d")[j]
    P.weight_dab(rig, "d", "add", j, [1.0], value=0.2, strength=0.5, sign=-1)
    np.testing.assert_allclose(rig.deformer_weights("d")[j], np.clip(before - 0.1, 0, 1), atol=1e-12)
    np.testing.assert_allclose(rig["d"].offsets[1], [-0.1])
    # smooth: towards the mean of the grid neighbours (read off the mesh's adjacency by hand)
    k = 9 * 21 + 9
    w = rig.deformer_weights("d")
    nb = rig.mesh.adjacency.indices[rig.mesh.adjacency.indptr[k] : rig.mesh.adjacency.indptr[k + 1]]
    P.weight_dab(rig, "d", "smooth", [k], [1.0], strength=1.0)
    assert rig.deformer_weights("d")[k] == pytest.approx(w[nb].mean())
    # flood the falloff region with a value
    P.flood(rig, "d", "value", "falloff", value=0.3, strength=1.0)
    fall = rig["d"].falloff
    np.testing.assert_allclose(rig.deformer_weights("d")[fall], 0.3)
    assert P.corrected_mask(rig["d"], rig.mesh.n_vertices)[fall].all()
    rig.clear_edits("d")
    np.testing.assert_allclose(rig.deformer_weights("d"), w0)
    with pytest.raises(ValueError, match="strength"):
        P.weight_dab(rig, "d", "value", [0], [1.0], strength=2.0)


def test_symmetric_edits_on_a_grid(flat):
    rig = flat
    m = rig.mirror("x")
    col, row = rig.col, rig.row
    a = np.flatnonzero((col == 2) & (row == 3))[0]
    b = np.flatnonzero((col == 18) & (row == 3))[0]  # its mirror across x = 1
    sel = np.zeros(rig.mesh.n_vertices, bool)
    sel[a] = True
    P.apply_selection(rig, "d", sel, "focal", mirror=m)
    assert {a, b} <= set(rig["d"].focal)
    P.weight_dab(rig, "d", "value", [a], [1.0], value=0.0, strength=1.0, mirror=m)
    w = rig.deformer_weights("d")
    assert w[a] == 0.0 and w[b] == 0.0
    # grow with symmetry: a one-sided region grows on both sides
    rig.set_regions("d", focal=[a], falloff=None)
    P.grow(rig, "d", "focal", mirror=m)
    f = set(rig["d"].focal.tolist())
    ring = set(np.flatnonzero(S.grow(rig.mesh, sel)).tolist())  # a and its neighbours
    assert f == ring | {int(m.index[i]) for i in ring} and b in f
    # shrink with symmetry: what it takes off one side goes on the other too (the grid's diagonals
    # are not mirror images, so the result is the plain shrink less the mirror of what it removed)
    band = np.flatnonzero((row >= 2) & (row <= 6) & (col <= 8))
    rig.set_regions("d", focal=band)
    plain = S.shrink(rig.mesh, P.region_mask(rig, "d", "focal"))
    P.shrink(rig, "d", "focal", mirror=m)
    got = P.region_mask(rig, "d", "focal")
    expect = plain & ~m.image_of_mask(np.isin(np.arange(len(col)), band) & ~plain)
    np.testing.assert_array_equal(got, expect)
    # rows 3-5 survive, columns 0-7 (column 0 lies on the mesh border, column 8 touches column 9)
    assert got.sum() == 3 * 8


def test_pose_read_back_matches_the_sliders_order():
    rng = np.random.default_rng(0)
    for _ in range(20):
        t = rng.uniform(-1, 1, 3)
        r = rng.uniform([-170, -80, -170], [170, 80, 170])
        j = C.MatrixControl(pivot=[0.2, 0.3, 0.1])
        # what the sliders did: rotate X, then Y, then Z, then translate
        manual = P.pose_control(j, t, r)
        got_t, got_r = P.control_pose(manual)
        np.testing.assert_allclose(got_t, t, atol=1e-12)
        np.testing.assert_allclose(got_r, r, atol=1e-9)
        np.testing.assert_allclose(P.posed(j, t, r).matrix, manual.matrix, atol=1e-12)
    lat = C.LatticeControl([0, 0, 0], [1, 1, 1]).translate([0.1, -0.2, 0.3])
    np.testing.assert_allclose(P.control_pose(lat)[0], [0.1, -0.2, 0.3])
    assert P.rest_of(lat).is_identity()


def test_pick_on_the_deformed_copy_maps_back_to_rest(real_mesh):
    homer = real_mesh("homer")
    shown = homer.vertices @ C.rotation_matrix(40, (0, 1, 0)).T + [0.3, 0.1, 0.0]
    face = 1234
    bary = np.array([0.2, 0.5, 0.3])
    on_shown = bary @ shown[homer.faces[face]]
    np.testing.assert_allclose(
        P.to_rest(homer, shown, face, on_shown), bary @ homer.vertices[homer.faces[face]], atol=1e-12
    )


def test_limb_center_is_the_middle_of_the_limb():
    # a capsule-like limb: a cylinder of radius 0.2 along y, seen from +z; the ray through the
    # axis enters at z = 0.2 and leaves at z = -0.2, so the pivot goes on the axis (z = 0)
    cyl = trimesh.creation.cylinder(radius=0.2, height=2.0, sections=64)
    cyl.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    mesh = Mesh.from_trimesh(cyl)
    vp = S.perspective(35, 1.0, 0.05, 50) @ S.look_at([0.05, 0.3, 5.0], [0.05, 0.3, 0.0])
    c = P.limb_center(mesh, vp, [0.0, 0.0])
    assert c is not None
    assert abs(c[2]) < 1e-3 and abs(c[0] - 0.05) < 1e-3 and abs(c[1] - 0.3) < 1e-3
    assert P.limb_center(mesh, vp, [0.9, 0.9]) is None  # off the mesh
    hits = P.ray_hits(mesh, [0.05, 0.3, 5.0], [0, 0, -1])
    # the ray at x = 0.05 cuts the circle of radius 0.2 at z = +-sqrt(0.2^2 - 0.05^2) (a 64-gon: within 1e-3)
    h = np.sqrt(0.2**2 - 0.05**2)
    np.testing.assert_allclose(hits[:2], [5.0 - h, 5.0 + h], atol=1e-3)
