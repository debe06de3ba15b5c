"""engine/regions.py: focal, falloff and unaffected regions, and the inference of missing ones
(claims 11-13), on the FIG. 5C strip where every expected weight is a row fraction."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, RegionError, Warp, resolve_regions
from falloff.engine.regions import boundary_mask, needs_inference, paint, painted_boundaries

from .geometry import grid, strip


def test_boundaries_are_the_vertices_next_to_the_other_region():
    V, F, col, row = strip()
    mesh = Mesh(V, F)
    top, rest = row == 60, row < 60
    b = boundary_mask(mesh, top, rest)
    assert b.dtype == bool and b.shape == (mesh.n_vertices,)
    assert b[top].all() and not b[rest].any()  # every top-row vertex touches row 59, nothing else counts
    reg = resolve_regions(mesh, top, (row > 0) & (row < 60), metric="edges")
    assert (reg.focal_boundary == top).all()
    assert (reg.falloff_boundary == (row == 0)).all() and reg.inferred == {}


def test_missing_focal_is_inferred_farthest_from_the_falloff_boundary(fig5c_strip):
    mesh, row = fig5c_strip
    d = Deformer("nofocal", focal=None, falloff=row > 0, warp=Warp.linear())
    ev = d.evaluate(mesh)
    assert ev.regions.inferred_kinds == {"focal"}
    assert ev.regions.focal_boundary[row == 60].all() and ev.regions.focal_boundary.sum() == 3
    assert np.allclose(ev.weights, row / 60)  # the same weights as FIG. 5C


def test_missing_unaffected_is_inferred_farthest_from_the_focal_region(fig5c_strip):
    mesh, row = fig5c_strip
    d = Deformer("nounaffected", focal=row == 60, falloff=row < 60, warp=Warp.linear(), min_weight=0.2)
    ev = d.evaluate(mesh)
    assert ev.regions.inferred_kinds == {"unaffected"}
    assert ev.regions.falloff_boundary[row == 0].all()
    assert np.allclose(ev.weights[row == 0], 0.2)  # the inferred boundary takes min_weight
    assert np.allclose(ev.weights, 0.2 + 0.8 * row / 60)


def test_neither_region_uses_the_control_position(fig5c_strip):
    mesh, row = fig5c_strip
    V = mesh.vertices
    pos = (0.1, 1.1, 0.0)  # above the middle vertex of the top row
    d = Deformer("neither", falloff=np.ones(len(V), bool), metric="space", warp=Warp.linear(), position=pos)
    ev = d.evaluate(mesh)
    assert ev.regions.inferred_kinds == {"both"}
    top_mid = np.flatnonzero(np.isclose(V[:, 0], 0.1) & (row == 60))[0]
    assert ev.regions.focal_boundary.sum() == 1 and ev.regions.focal_boundary[top_mid]
    # farthest from (0.1, 1) through space: the two bottom corners
    far = np.flatnonzero(ev.regions.falloff_boundary)
    assert sorted(map(tuple, V[far][:, :2].round(9).tolist())) == [(0.0, 0.0), (0.2, 0.0)]
    d_fc = np.linalg.norm(V - V[top_mid], axis=1)
    d_fo = np.minimum(np.linalg.norm(V - [0, 0, 0], axis=1), np.linalg.norm(V - [0.2, 0, 0], axis=1))
    assert np.allclose(ev.weights, d_fo / (d_fc + d_fo))
    with pytest.raises(RegionError, match="control position"):
        Deformer("lost", falloff=np.ones(len(V), bool)).weights(mesh)


def test_focal_wins_where_regions_overlap(fig5c_strip):
    mesh, row = fig5c_strip
    d = Deformer("overlap", focal=row >= 50, falloff=row > 0, warp=Warp.linear())
    ev = d.evaluate(mesh)
    assert not (ev.regions.focal & ev.regions.falloff).any()
    assert np.allclose(ev.weights[row >= 50], 1.0)
    assert np.allclose(ev.weights, np.minimum(row / 50, 1.0))


def test_painting_moves_vertices_between_the_regions():
    focal, falloff = np.array([0, 1, 2]), np.array([3, 4, 5])
    f, o = paint(focal, falloff, np.array([2, 3, 9]), "focal")
    np.testing.assert_array_equal(f, [0, 1, 2, 3, 9])
    np.testing.assert_array_equal(o, [4, 5])
    f, o = paint(focal, falloff, np.array([0, 7]), "falloff")
    np.testing.assert_array_equal(f, [1, 2])
    np.testing.assert_array_equal(o, [0, 3, 4, 5, 7])
    f, o = paint(focal, falloff, np.array([1, 4]), "unaffected")  # out of both
    np.testing.assert_array_equal(f, [0, 2])
    np.testing.assert_array_equal(o, [3, 5])
    assert f.dtype == o.dtype == np.int64
    with pytest.raises(RegionError, match="'focal', 'falloff' or 'unaffected'"):
        paint(focal, falloff, np.array([1]), "erase")



def _two_grids() -> Mesh:
    """Two separate 9 x 7 grids: a mesh of two components."""
    V, F, _, _ = grid(9, 7)
    return Mesh(np.r_[V, V + [2.0, 0.0, 0.0]], np.r_[F, F + len(V)])


@pytest.mark.parametrize("seed", range(6))
def test_painted_boundaries_are_the_edge_by_edge_definition(seed):
    # Expected sets from the faces' edges, one by one: a focal vertex with a non-focal neighbour,
    # an unaffected vertex with a falloff neighbour (focal wins where both were painted).
    mesh = _two_grids()
    rng = np.random.default_rng(seed)
    n = mesh.n_vertices
    fc = np.unique(rng.choice(n, int(rng.integers(0, 30)), replace=False)).astype(np.int64)
    fo_painted = np.unique(rng.choice(n, int(rng.integers(1, 60)), replace=False)).astype(np.int64)
    focal = set(fc.tolist())
    falloff = set(fo_painted.tolist()) - focal
    edges = {tuple(sorted((int(f[a]), int(f[b])))) for f in mesh.faces for a, b in ((0, 1), (1, 2), (2, 0))}
    fc_b, fo_b = set(), set()
    for a, b in edges:
        for x, y in ((a, b), (b, a)):
            if x in focal and y not in focal:
                fc_b.add(x)
            if x in falloff and y not in focal and y not in falloff:
                fo_b.add(y)
    fo, got_fc_b, got_fo_b = painted_boundaries(mesh, fc, fo_painted)
    assert fo.tolist() == sorted(falloff)
    assert got_fc_b.tolist() == sorted(fc_b) and got_fo_b.tolist() == sorted(fo_b)
    # per component: inference is needed where falloff lies with no focal or no unaffected vertex
    comp = (np.arange(n) >= n // 2).astype(int)
    need = False
    for c in {int(comp[v]) for v in falloff}:
        members = set(np.flatnonzero(comp == c).tolist())
        need |= not (members & focal) or members <= (focal | falloff)
    assert needs_inference(mesh, fc, fo) == need
    if not need:
        reg = resolve_regions(mesh, fc, fo_painted)
        assert np.flatnonzero(reg.focal_boundary).tolist() == sorted(fc_b)
        assert np.flatnonzero(reg.falloff_boundary).tolist() == sorted(fo_b)
        assert np.flatnonzero(reg.unaffected).tolist() == sorted(set(range(n)) - focal - falloff)


def test_no_inference_where_each_painted_part_has_focal_and_unaffected_vertices():
    mesh = _two_grids()
    half = mesh.n_vertices // 2
    # a falloff vertex on the second grid, which has no focal vertex
    assert needs_inference(mesh, np.array([0]), np.array([1, half + 1]))
    assert not needs_inference(mesh, np.array([0, half]), np.array([1, half + 1]))
    # the whole first grid painted: no unaffected vertex left there
    assert needs_inference(mesh, np.array([0]), np.arange(1, half))
    assert not needs_inference(mesh, np.array([0]), np.zeros(0, dtype=np.int64))
