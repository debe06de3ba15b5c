"""Parametric rigs in files: the project file, per-CV weight exports, the glTF skin, the bake."""

from __future__ import annotations

import base64
import json
import sqlite3

import numpy as np
import pygltflib
import pytest
from falloff.engine import Deformer, Mesh, NurbsSurface, ProjectFileError, Rig, RigError, SplineCurve, Warp
from falloff.engine.bake import bake
from falloff.engine.cli import main
from falloff.engine.controls import MatrixControl
from falloff.engine.export import read_json, read_maya, read_npz
from falloff.engine.store import project_info
from pxr import Usd, UsdGeom

from .gltf_check import read_accessor, validate
from .nurbs_geometry import circle_arc_curve, half_cylinder


def _surface_rig() -> Rig:
    srf, k, _ = half_cylinder(arcs=4, rows=4)
    n = k.max()
    lift = Deformer("lift", focal=k >= n - 1, falloff=(k > 1) & (k < n - 1), warp=Warp.linear(),
                    control=MatrixControl().translate((0.0, 0.0, 0.4)))
    side = Deformer("side", focal=k == 0, falloff=(k > 0) & (k < 4), metric="edges")
    rig = Rig(srf, [lift, side], blend="anchor")
    rig.set_weights("side", [0], 0.5)
    return rig


def _curve_rig() -> Rig:
    crv, _ = circle_arc_curve()
    return Rig(crv, [Deformer("tip", focal=[6], falloff=[3, 4, 5], control=MatrixControl().translate((0, 0, 1)))],
               blend="anchor")


@pytest.mark.parametrize("make", [_surface_rig, _curve_rig])
def test_project_file_round_trips_a_parametric_rig(make, tmp_path):
    rig = make()
    path = tmp_path / "part.falloff"
    rig.save(path)
    assert project_info(path)["schema_version"] == 2
    back = Rig.open(path)
    assert type(back.model) is type(rig.model) and back.model == rig.model
    assert back.model.name == rig.model.name and back.names == rig.names
    np.testing.assert_array_equal(back.weights(), rig.weights())
    assert back.stats["computed"] == 0  # the saved weights were installed, not recomputed
    np.testing.assert_array_equal(back.deform(), rig.deform())
    assert type(back.deformed_model()) is type(rig.model)


def test_mesh_projects_stay_schema_1_and_open(tmp_path):
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    rig = Rig(Mesh(V, [[0, 1, 2], [1, 3, 2]]), [Deformer("a", focal=[0], falloff=[1, 2])])
    rig.save(tmp_path / "mesh.falloff")
    assert project_info(tmp_path / "mesh.falloff")["schema_version"] == 1
    back = Rig.open(tmp_path / "mesh.falloff")
    assert not back.is_parametric and isinstance(back.model, Mesh)
    np.testing.assert_array_equal(back.weights(), rig.weights())


def test_a_tampered_model_is_refused(tmp_path):
    path = tmp_path / "part.falloff"
    _surface_rig().save(path)
    con = sqlite3.connect(path)
    spec = json.loads(con.execute("SELECT spec FROM model").fetchone()[0])
    spec["control_points"][0][0][0] += 1.0  # no longer the CVs in the mesh row
    con.execute("UPDATE model SET spec = ?", (json.dumps(spec),))
    con.commit()
    con.close()
    with pytest.raises(ProjectFileError, match="do not match the stored model"):
        Rig.open(path)
    con = sqlite3.connect(path)
    spec["control_points"][0][0][0] -= 1.0
    spec["weights"][0][0] = -1.0
    con.execute("UPDATE model SET spec = ?", (json.dumps(spec),))
    con.commit()
    con.close()
    with pytest.raises(ProjectFileError, match="positive"):
        Rig.open(path)


def test_weight_files_hold_one_row_per_cv(tmp_path):
    rig = _surface_rig()
    W = rig.weights()
    n = rig.model.n_points
    rig.export_weights(tmp_path / "w.npz", "npz")
    rig.export_weights(tmp_path / "w.json", "json")
    rig.export_weights(tmp_path / "w.xml")
    for reader, name in ((read_npz, "w.npz"), (read_json, "w.json"), (read_maya, "w.xml")):
        w, names = reader(tmp_path / name, n_vertices=n)
        assert names == rig.names and w.shape == (n, 2)
        np.testing.assert_allclose(w, W, atol=1e-6 if name == "w.xml" else 0)
    xml = (tmp_path / "w.xml").read_text()
    assert 'shape="halfcylShape"' in xml and f'size="{n}"' in xml


def _skin(path):
    g = pygltflib.GLTF2().load(path)
    blob = g.binary_blob() if str(path).endswith(".glb") else base64.b64decode(g.buffers[0].uri.split(",", 1)[1])
    prim = g.meshes[0].primitives[0]
    pos = read_accessor(g, prim.attributes.POSITION, blob).astype(np.float64)
    joints = read_accessor(g, prim.attributes.JOINTS_0, blob).astype(int)
    weights = read_accessor(g, prim.attributes.WEIGHTS_0, blob).astype(np.float64)
    names = [g.nodes[j].name for j in g.skins[0].joints]
    dense = np.zeros((len(pos), len(names)))
    for s in range(4):
        np.add.at(dense, (np.arange(len(pos)), joints[:, s]), weights[:, s])
    return pos, dense, names


def test_gltf_skins_the_tessellated_surface_with_weights_from_the_cvs(tmp_path):
    rig = _surface_rig()
    srf = rig.model
    rig.export_gltf(tmp_path / "part.glb")
    pos, dense, names = _skin(tmp_path / "part.glb")
    tess = srf.tessellation(8)
    assert names == ["falloff_root", "lift", "side"] and len(pos) == tess.mesh.n_vertices
    np.testing.assert_allclose(pos, tess.mesh.vertices, atol=1e-6)  # float32 positions
    # "lift" is a pure translation t: skinning the rest tessellation by its weight moves it by
    # w * t. The posed surface evaluated from its moved CVs (the NURBS evaluator, not the skin)
    # moves each point by (sum_k R_k w_k) t, so the two agree when the skin weight is the CV
    # weights carried by the rational basis, as the docstring says.
    t = np.array([0.0, 0.0, 0.4])
    only_lift = rig.weights().copy()
    only_lift[:, 1] = 0.0
    posed = rig.deformed_model(only_lift).evaluate(tess.u, tess.v)
    np.testing.assert_allclose(pos + dense[:, [1]] * t, posed, atol=1e-6)
    assert validate(tmp_path / "part.glb")[tmp_path / "part.glb"]["errors"] == 0


def test_gltf_of_a_curve_is_a_tube_around_it(tmp_path):
    rig = _curve_rig()
    rig.export_gltf(tmp_path / "arc.glb")
    pos, dense, names = _skin(tmp_path / "arc.glb")
    crv = rig.model
    # every tube vertex lies 0.5 % of the control points' size from the curve
    dense_pts = crv.evaluate(np.linspace(*crv.domain, 4001))
    d = np.min(np.linalg.norm(pos[:, None, :] - dense_pts[None, :, :], axis=2), axis=1)
    np.testing.assert_allclose(d, 0.005 * rig.mesh.scale, rtol=2e-3)
    assert dense[:, 1].max() == pytest.approx(1.0, abs=1e-6) and dense[:, 1].min() == 0.0
    assert validate(tmp_path / "arc.glb")[tmp_path / "arc.glb"]["errors"] == 0


def test_bake_accepts_parametric_projects(tmp_path):
    rig = _surface_rig()
    rig.save(tmp_path / "hood.falloff")
    _curve_rig().save(tmp_path / "rail.falloff")
    out = tmp_path / "out"
    res = bake([str(tmp_path / "*.falloff")], out, "gltf,npz,maya,json,usd", runner="serial")
    assert [r.status for r in res] == ["baked", "baked"], [r.error for r in res]
    w, names = read_npz(out / "hood.npz", n_vertices=rig.model.n_points)
    np.testing.assert_allclose(w, rig.weights(), atol=1e-12)
    assert len(_skin(out / "hood.glb")[0]) == rig.model.tessellation(8).mesh.n_vertices
    stage = Usd.Stage.Open(str(out / "hood.usda"))
    meshes = [UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert len(meshes) == 1 and len(meshes[0].GetPointsAttr().Get()) == rig.model.tessellation(8).mesh.n_vertices
    assert [r.status for r in bake([str(tmp_path / "*.falloff")], out, "gltf,npz,maya,json,usd",
                                   runner="serial")] == ["skipped", "skipped"]
    # a change of the model itself (a rational weight) is a new bake
    srf = rig.model
    w2 = np.array(srf.weights)
    w2[0, 0] = 2.0
    moved = Rig(NurbsSurface(srf.control_points, srf.degree, srf.knots, w2, name=srf.name),
                [d.copy() for d in rig.deformers])
    moved.save(tmp_path / "hood.falloff", overwrite=True)
    assert [r.status for r in bake([str(tmp_path / "hood.falloff")], out, "npz", runner="serial")] == ["baked"]
    target = tmp_path / "dense.obj"
    target.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (r,) = bake([str(tmp_path / "rail.falloff")], out, "npz", runner="serial", target_mesh=str(target), force=True)
    assert r.status == "failed" and "target mesh applies to mesh projects" in r.error
    assert isinstance(Rig.open(tmp_path / "rail.falloff").model, SplineCurve)


def test_the_cli_bakes_a_parametric_project(tmp_path):
    rig = _surface_rig()
    rig.save(tmp_path / "hood.falloff")
    assert main(["bake", str(tmp_path / "hood.falloff"), "--out", str(tmp_path / "o"), "-q", "-f", "npz,gltf",
                 "-j", "1"]) == 0
    w, _ = read_npz(tmp_path / "o" / "hood.npz", n_vertices=rig.model.n_points)
    np.testing.assert_allclose(w, rig.weights(), atol=1e-12)


def test_the_html_page_says_it_needs_a_mesh(tmp_path):
    with pytest.raises(RigError, match="export_gltf writes its tessellated surface"):
        _surface_rig().export_html(tmp_path / "x.html")
