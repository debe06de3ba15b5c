"""Region transfer from a light proxy to a dense mesh of the same shape.

Expected regions come from the geometry: on a flat grid the interpolated 0/1 mask is piecewise
linear in x, so its 0.5 level sits half-way between the proxy's last inside and first outside
columns; on a sphere every dense vertex farther than one proxy edge from the painted level is
decided by the level alone. Expected weights on the dense strip are the patent's distance
fraction (FIG. 5C) between the transferred boundaries.
"""

from __future__ import annotations

import falloff.engine.transfer as transfer_module
import numpy as np
import pytest
import trimesh
from falloff.engine import Deformer, Mesh, MeshError, Rig, Warp, export
from falloff.engine.bake import bake
from falloff.engine.transfer import closest_points, transfer_regions, transfer_rig

from .geometry import grid

PROXY_N, DENSE_N = 11, 31  # proxy columns at x = k/10, dense at x = k/30


@pytest.fixture(scope="module")
def proxy() -> tuple[Mesh, np.ndarray]:
    v, f, col, _ = grid(PROXY_N, PROXY_N)
    return Mesh(v, f, name="proxy"), col


@pytest.fixture(scope="module")
def dense() -> tuple[Mesh, np.ndarray]:
    v, f, col, _ = grid(DENSE_N, DENSE_N)
    return Mesh(v, f, name="dense"), col


def _strip_deformer(col: np.ndarray, **kw) -> Deformer:
    # focal x <= 0.2 (columns 0..2), falloff 0.3 <= x <= 0.6 (columns 3..6)
    return Deformer("strip", focal=col <= 2, falloff=(col >= 3) & (col <= 6), metric="space", warp=Warp.linear(), **kw)


def test_flat_grid_regions_follow_the_half_way_level(proxy, dense):
    (pm, pcol), (dm, dcol) = proxy, dense
    t = transfer_regions(pm, dm, _strip_deformer(pcol))
    # focal mask = 1 up to x = 0.2, linear to 0 at x = 0.3: >= 0.5 up to x = 0.25 -> dense columns k <= 7
    np.testing.assert_array_equal(t.focal, np.flatnonzero(dcol <= 7))
    # falloff mask >= 0.5 on 0.25 <= x <= 0.65 -> dense columns 8..19
    np.testing.assert_array_equal(t.falloff, np.flatnonzero((dcol >= 8) & (dcol <= 19)))
    assert t.name == "strip" and t.metric == "space" and t.warp == Warp.linear()


def test_dense_weights_are_the_distance_fraction_between_the_new_boundaries(proxy, dense):
    (pm, pcol), (dm, dcol) = proxy, dense
    w = transfer_regions(pm, dm, _strip_deformer(pcol)).weights(dm)
    x = dm.vertices[:, 0]
    a, b = 7 / 30, 20 / 30  # focal boundary column 7, falloff boundary column 20 (first unaffected)
    band = (dcol >= 8) & (dcol <= 19)
    np.testing.assert_allclose(w[band], (b - x[band]) / (b - a), atol=1e-12)
    assert np.all(w[dcol <= 7] == 1.0) and np.all(w[dcol >= 20] == 0.0)


def test_corrections_travel(proxy, dense):
    (pm, pcol), (dm, dcol) = proxy, dense
    px = pm.vertices[:, 0]
    d = _strip_deformer(pcol)
    d.set_overrides(np.arange(pm.n_vertices), 0.25 + 0.5 * px)  # linear in x: interpolation is exact
    d.set_offsets(np.flatnonzero(pcol <= 2), 0.1)
    t = transfer_regions(pm, dm, d)
    idx, val = t.overrides
    np.testing.assert_array_equal(idx, np.arange(dm.n_vertices))
    np.testing.assert_allclose(val, 0.25 + 0.5 * dm.vertices[:, 0], atol=1e-6)
    idx, val = t.offsets
    x = dm.vertices[idx, 0]
    assert np.all(x < 0.3 + 1e-9) and set(np.flatnonzero(dcol <= 8)) <= set(idx)
    np.testing.assert_allclose(val, 0.1 * np.clip((0.3 - x) / 0.1, 0, 1), atol=1e-6)
    assert len(d.overrides[0]) == pm.n_vertices  # the source deformer is unchanged


def test_sphere_regions_within_one_proxy_edge():
    coarse = trimesh.creation.icosphere(subdivisions=2)
    fine = trimesh.creation.icosphere(subdivisions=4)
    pm, dm = Mesh.from_trimesh(coarse, name="coarse"), Mesh.from_trimesh(fine, name="fine")
    h = pm.edge_lengths.max() + 0.02  # one proxy edge, plus the chord-to-sphere gap
    pz, dz = pm.vertices[:, 2], dm.vertices[:, 2]
    d = Deformer("cap", focal=pz > 0.5, falloff=(pz <= 0.5) & (pz > -0.2))
    t = transfer_regions(pm, dm, d)
    focal = np.zeros(dm.n_vertices, bool)
    focal[t.focal] = True
    assert focal[dz > 0.5 + h].all() and not focal[dz < 0.5 - h].any()
    falloff = np.zeros(dm.n_vertices, bool)
    falloff[t.falloff] = True
    assert falloff[(dz < 0.5 - h) & (dz > -0.2 + h)].all() and not falloff[dz < -0.2 - h].any()
    assert not (focal & falloff).any() or set(t.focal) & set(t.falloff)  # focal wins at evaluation
    w = t.weights(dm)
    assert w[dz > 0.5 + h].min() == 1.0 and w[dz < -0.2 - h].max() == 0.0


def test_same_mesh_gives_the_same_regions():
    m = Mesh.example("spot")
    z = m.vertices[:, 2]
    d = Deformer("nose", focal=z > z.max() - 0.1, falloff=(z <= z.max() - 0.1) & (z > z.max() - 0.4))
    t = transfer_regions(m, m, d)
    np.testing.assert_array_equal(t.focal, d.focal)
    np.testing.assert_array_equal(t.falloff, d.falloff)
    corr = closest_points(m, m.vertices)
    assert corr.distance.max() < 1e-5 * m.scale


def test_inferred_regions_stay_inferred(proxy, dense):
    (pm, pcol), (dm, _) = proxy, dense
    t = transfer_regions(pm, dm, Deformer("f", falloff=pcol <= 4))
    assert len(t.focal) == 0 and len(t.falloff) > 0


def test_a_mesh_of_another_shape_is_refused(proxy, dense):
    (pm, pcol), (dm, _) = proxy, dense
    far = Mesh(dm.vertices + [0, 0, 0.5], dm.faces)
    with pytest.raises(MeshError, match="not the same shape"):
        transfer_regions(pm, far, _strip_deformer(pcol))
    assert len(transfer_regions(pm, far, _strip_deformer(pcol), tolerance=None).focal) > 0


def test_transfer_rig_keeps_everything_else(proxy, dense):
    (pm, pcol), (dm, dcol) = proxy, dense
    rig = Rig(pm, [_strip_deformer(pcol), Deformer("other", focal=pcol == 10, falloff=pcol >= 7)], blend="anchor")
    rig.set_color("other", "#123456")
    rig.set_locked("strip")
    rig.set_hidden("other")
    before = rig.weights()
    out = transfer_rig(rig, dm)
    assert out.mesh is dm and out.names == rig.names and out.blend == "anchor"
    assert out.colors == rig.colors and out.locked == rig.locked and out.hidden == rig.hidden
    np.testing.assert_array_equal(out["strip"].focal, np.flatnonzero(dcol <= 7))
    np.testing.assert_array_equal(rig.weights(), before)
    assert out.weights().shape == (dm.n_vertices, 2)


def test_bake_onto_a_target_mesh(proxy, dense, tmp_path):
    (pm, pcol), (dm, _) = proxy, dense
    rig = Rig(pm, [_strip_deformer(pcol)], blend="none")
    rig.save(tmp_path / "sheet.falloff")
    (tmp_path / "dense").mkdir()
    target = tmp_path / "dense" / "sheet.ply"
    trimesh.Trimesh(dm.vertices, dm.faces, process=False).export(target)
    pats = [str(tmp_path / "*.falloff")]
    tm = str(tmp_path / "dense" / "{stem}.ply")
    (r,) = bake(pats, tmp_path / "out", "npz", target_mesh=tm, runner="serial")
    assert r.status == "baked" and r.n_vertices == dm.n_vertices, r.error
    w, _ = export.read_npz(tmp_path / "out" / "sheet.npz", n_vertices=dm.n_vertices)
    x = Mesh.load(target).vertices[:, 0]
    a, b = 7 / 30, 20 / 30
    np.testing.assert_allclose(w[:, 0], np.clip((b - x) / (b - a), 0, 1), atol=1e-6)  # PLY holds float32
    # A rerun decides from the hashes alone: no transfer (made to fail here), no weights.

    def no_transfer(*args, **kwargs):
        raise AssertionError("a current item was transferred again")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(transfer_module, "transfer_rig", no_transfer)
        (r,) = bake(pats, tmp_path / "out", "npz", target_mesh=tm, runner="serial")
    assert r.status == "skipped" and r.n_vertices == dm.n_vertices
    # Another target mesh (the same grid, moved a little) is another bake.
    trimesh.Trimesh(dm.vertices + [0, 0, 0.01], dm.faces, process=False).export(target)
    assert bake(pats, tmp_path / "out", "npz", target_mesh=tm, runner="serial")[0].status == "baked"
    # A missing target mesh fails that item with a clear error.
    (r,) = bake(pats, tmp_path / "out2", "npz", target_mesh=tmp_path / "nope.obj", runner="serial")
    assert r.status == "failed" and "nope.obj" in r.error
