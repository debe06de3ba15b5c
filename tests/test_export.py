"""Exports: glTF 2.0 skins (read back with pygltflib and trimesh, checked by the Khronos validator),
.npz, JSON and Maya deformerWeights XML.

The validator is the npm package gltf-validator run under Node.js (``tests/gltf_check.py``); these
tests never skip: without node or the package they fail and say how to install them.
"""

from __future__ import annotations

import base64
import json
import os
import stat
import xml.etree.ElementTree as ET

import numpy as np
import pygltflib
import pytest
import trimesh
from falloff.engine import Deformer, ExportError, FalloffError, Mesh, ProjectFileError, Rig
from falloff.engine import export as X
from falloff.engine.controls import MatrixControl

from .geometry import grid
from .gltf_check import read_accessor, validate


@pytest.fixture(scope="module")
def rig() -> Rig:
    v, f, col, _ = grid(11, 6, width=2.0, height=1.0)
    mesh = Mesh(v, f, name="sheet")
    left = Deformer(
        "left",
        focal=np.flatnonzero(col <= 1),
        falloff=np.flatnonzero((col > 1) & (col < 7)),
        metric="edges",
        control=MatrixControl(pivot=(0.2, 0.5, 0.0)),
    )
    right = Deformer(
        "right",
        focal=np.flatnonzero(col >= 9),
        falloff=np.flatnonzero((col > 4) & (col < 9)),
        metric="edges",
        control=MatrixControl(pivot=(1.8, 0.5, 0.0)),
    )
    mid = Deformer(
        "mid",
        focal=np.flatnonzero(col == 5),
        falloff=np.flatnonzero((col >= 3) & (col <= 7)),
        metric="edges",
        position=(1.0, 0.5, 0.0),
    )
    r = Rig(mesh, [left, right, mid], blend="anchor")
    return r


def _dense(joints: np.ndarray, weights: np.ndarray, n_joints: int) -> np.ndarray:
    out = np.zeros((len(joints), n_joints))
    for slot in range(joints.shape[1]):
        np.add.at(out, (np.arange(len(joints)), joints[:, slot]), weights[:, slot])
    return out


# ----------------------------------------------------------------------------------- glTF


def test_gltf_skin_reads_back_with_pygltflib(rig, tmp_path):
    path = tmp_path / "sheet.glb"
    rig.export_gltf(path)
    g = pygltflib.GLTF2().load(path)
    blob = g.binary_blob()
    skin = g.skins[0]
    names = [g.nodes[j].name for j in skin.joints]
    assert names == ["falloff_root", "left", "right", "mid"]
    prim = g.meshes[0].primitives[0]
    pos = read_accessor(g, prim.attributes.POSITION, blob)
    np.testing.assert_array_equal(pos, rig.mesh.vertices.astype(np.float32))
    np.testing.assert_array_equal(read_accessor(g, prim.indices, blob).reshape(-1, 3), rig.mesh.faces)
    joints = read_accessor(g, prim.attributes.JOINTS_0, blob).astype(int)
    weights = read_accessor(g, prim.attributes.WEIGHTS_0, blob).astype(np.float64)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-6)
    # Anchor mode, at most 4 influences here (root + 3): the file holds [rest, w_left, w_right, w_mid].
    w = rig.weights()
    expect = np.c_[np.clip(1 - w.sum(axis=1), 0, 1), w]
    np.testing.assert_allclose(_dense(joints, weights, 4), expect, atol=1e-6)
    # Joints sit at their control positions; inverse bind matrices undo that.
    ibm = read_accessor(g, skin.inverseBindMatrices, blob).reshape(-1, 4, 4).transpose(0, 2, 1)  # column-major
    pivots = np.array([[0, 0, 0], [0.2, 0.5, 0], [1.8, 0.5, 0], [1.0, 0.5, 0]])
    for j, node_index in enumerate(skin.joints):
        t = np.array(g.nodes[node_index].translation or [0, 0, 0])
        np.testing.assert_allclose(t, pivots[j], atol=1e-7)
        np.testing.assert_allclose(ibm[j] @ np.r_[pivots[j], 1.0], [0, 0, 0, 1], atol=1e-6)
    # falloff's own reader agrees.
    j2, w2, n2 = X.read_gltf_weights(path)
    assert n2 == names and np.array_equal(j2, joints) and np.array_equal(w2, weights)


def test_gltf_reads_back_with_trimesh(rig, tmp_path):
    path = tmp_path / "sheet.glb"
    rig.export_gltf(path)
    scene = trimesh.load(path, force="scene", process=False)
    (geom,) = scene.geometry.values()
    np.testing.assert_allclose(geom.vertices, rig.mesh.vertices, atol=1e-6)
    np.testing.assert_array_equal(geom.faces, rig.mesh.faces)
    assert {"falloff_root", "left", "right", "mid"} <= set(scene.graph.nodes)
    t, _ = scene.graph.get("right")
    np.testing.assert_allclose(t[:3, 3], [1.8, 0.5, 0.0], atol=1e-7)


def test_posed_gltf_skins_to_the_rig_deformation(rig, tmp_path):
    """Skin the file's rest mesh with its joints (world transforms from trimesh's scene graph,
    inverse bind matrices and weights from pygltflib): the result is rig.deform()."""
    rig2 = Rig(rig.mesh, [d.copy() for d in rig.deformers], blend="normalize")
    with rig2.edit_control("left") as j:
        j.rotate(30.0, (0, 0, 1)).translate((0.0, 0.1, 0.2))
    with rig2.edit_control("right") as j:
        j.scale(1.5).rotate(-20.0, (1, 0, 0))
    path = tmp_path / "posed.gltf"
    rig2.export_gltf(path, posed=True)
    g = pygltflib.GLTF2().load(path)

    blob = base64.b64decode(g.buffers[0].uri.split(",", 1)[1])
    prim = g.meshes[0].primitives[0]
    joints = read_accessor(g, prim.attributes.JOINTS_0, blob).astype(int)
    weights = read_accessor(g, prim.attributes.WEIGHTS_0, blob).astype(np.float64)
    ibm = read_accessor(g, g.skins[0].inverseBindMatrices, blob).reshape(-1, 4, 4).transpose(0, 2, 1)
    scene = trimesh.load(path, force="scene", process=False)
    names = [g.nodes[j].name for j in g.skins[0].joints]
    world = np.array([scene.graph.get(n)[0] for n in names])
    skinning = world @ ibm
    rest = np.c_[read_accessor(g, prim.attributes.POSITION, blob).astype(np.float64), np.ones(len(joints))]
    out = np.zeros((len(rest), 4))
    for slot in range(4):
        out += weights[:, slot, None] * np.einsum("nij,nj->ni", skinning[joints[:, slot]], rest)
    np.testing.assert_allclose(out[:, :3], rig2.deform(), atol=2e-6)


def test_top_four_influences_renormalized(tmp_path):
    v, f, _, _ = grid(4, 4)
    mesh = Mesh(v, f)
    rng = np.random.default_rng(5)
    w = rng.uniform(0.01, 1.0, size=(16, 6))
    w /= w.sum(axis=1, keepdims=True) * rng.uniform(1.0, 1.6, size=(16, 1))  # rows sum to 0.6..1
    w[0] = 0.0  # an untouched vertex: all on the rest joint
    names = [f"j{i}" for i in range(6)]
    path = tmp_path / "six.glb"
    X.write_gltf(path, mesh, w, names)
    joints, weights, _ = X.read_gltf_weights(path)
    got = _dense(joints, weights, 7)
    full = np.c_[np.clip(1 - w.sum(axis=1), 0, 1), w]
    for i in range(16):
        keep = np.argsort(-full[i])[:4]
        expect = np.zeros(7)
        expect[keep] = full[i, keep] / full[i, keep].sum()
        np.testing.assert_allclose(got[i], expect, atol=1e-6)
    assert got[0, 0] == 1.0
    zero_slots = weights == 0
    assert np.all(joints[zero_slots] == 0)  # unused slots point at joint 0 with weight 0


def test_gltf_files_pass_the_khronos_validator(rig, tmp_path, real_mesh):
    files = {
        "rest.glb": lambda p: rig.export_gltf(p),
        "rest.gltf": lambda p: rig.export_gltf(p),
        "posed.glb": lambda p: rig.export_gltf(p, posed=True),
    }
    posed = Rig(rig.mesh, [d.copy() for d in rig.deformers])
    with posed.edit_control("left") as j:
        j.rotate(45, (0, 1, 1)).translate((1, 2, 3))
    files["posed2.glb"] = lambda p: posed.export_gltf(p, posed=True)
    woody = real_mesh("woody")
    v = woody.vertices
    many = Rig(
        woody,
        [
            Deformer(
                f"d{i}",
                focal=np.flatnonzero(np.abs(v[:, 1] - q) < 0.02),
                metric="space",
                falloff=np.flatnonzero(np.abs(v[:, 1] - q) < 0.3),
            )
            for i, q in enumerate(np.quantile(v[:, 1], [0.1, 0.3, 0.5, 0.7, 0.9]))
        ],
    )
    files["woody.glb"] = lambda p: many.export_gltf(p)
    files["no-deformers.glb"] = lambda p: Rig(woody).export_gltf(p)
    rng = np.random.default_rng(0)
    w300 = rng.uniform(size=(woody.n_vertices, 300)) ** 8  # more than 255 joints: 16-bit JOINTS_0
    w300 /= w300.sum(axis=1, keepdims=True)
    files["300-joints.glb"] = lambda p: X.write_gltf(
        p, woody, w300, [f"j{i}" for i in range(300)], rng.normal(size=(300, 3))
    )
    paths = []
    for name, write in files.items():
        p = tmp_path / name
        write(p)
        paths.append(p)
    # A deliberately broken file: the validator must catch it (proves it really checks).
    broken = tmp_path / "broken.glb"
    g = pygltflib.GLTF2().load(paths[0])
    blob = bytearray(g.binary_blob())
    view = g.bufferViews[g.accessors[g.meshes[0].primitives[0].attributes.WEIGHTS_0].bufferView]
    blob[view.byteOffset : view.byteOffset + 4] = np.float32(7.0).tobytes()
    g.set_binary_blob(bytes(blob))
    g.save_binary(str(broken))
    report = validate(*paths, broken)
    for p in paths:
        assert report[p]["errors"] == 0, (p.name, report[p]["messages"])
        assert report[p]["warnings"] == 0, (p.name, report[p]["messages"])
    assert report[broken]["errors"] > 0
    assert any("WEIGHTS" in m for m in report[broken]["messages"])


def test_gltf_errors(rig, tmp_path):
    with pytest.raises(ExportError, match=".glb or .gltf"):
        rig.export_gltf(tmp_path / "x.fbx")
    with pytest.raises(ExportError, match="rest joint"):
        X.write_gltf(tmp_path / "x.glb", rig.mesh, np.zeros((rig.mesh.n_vertices, 1)), ["falloff_root"])
    with pytest.raises(ExportError, match="names"):
        X.write_gltf(tmp_path / "x.glb", rig.mesh, np.zeros((rig.mesh.n_vertices, 2)), ["a"])
    sheared = Rig(
        rig.mesh,
        [Deformer("s", focal=[0], control=MatrixControl([[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]))],
    )
    with pytest.raises(ExportError, match="shear"):
        sheared.export_gltf(tmp_path / "s.glb", posed=True)
    sheared.export_gltf(tmp_path / "s.glb")  # the rest pose is always exportable


# -------------------------------------------------------------------------- weight files


@pytest.mark.parametrize("ext", ["npz", "json", "xml"])
def test_weight_files_round_trip_exactly(rig, tmp_path, ext):
    path = tmp_path / f"w.{ext}"
    rig.export_weights(path)
    w, names = X.read_weights(path, n_vertices=rig.mesh.n_vertices)
    assert names == rig.names
    assert w.tobytes() == rig.weights().tobytes()


def test_npz_and_json_layout(rig, tmp_path):
    rig.export_npz(tmp_path / "w.npz")
    with np.load(tmp_path / "w.npz", allow_pickle=False) as z:
        assert z["weights"].dtype == np.float64 and list(z["names"]) == rig.names
    rig.export_json(tmp_path / "w.json")
    doc = json.loads((tmp_path / "w.json").read_text())
    assert doc["format"] == "falloff-weights" and doc["deformers"] == rig.names
    assert doc["weights"]["left"] == rig.weights()[:, 0].tolist()


def test_maya_xml_layout(rig, tmp_path):
    path = tmp_path / "w.xml"
    rig.export_maya(path, deformer="skinCluster7")
    root = ET.parse(path).getroot()
    assert root.tag == "deformerWeight" and root.find("headerInfo") is not None
    shape = root.find("shape")
    assert shape.get("name") == "sheetShape" and int(shape.get("size")) == rig.mesh.n_vertices
    p0 = [float(x) for x in shape.find("point").get("value").split()]
    np.testing.assert_array_equal(p0, rig.mesh.vertices[0])
    els = root.findall("weights")
    assert [e.get("source") for e in els] == rig.names
    assert all(e.get("deformer") == "skinCluster7" and e.get("shape") == "sheetShape" for e in els)
    w = rig.weights()
    for j, e in enumerate(els):
        idx = [int(p.get("index")) for p in e.findall("point")]
        assert idx == np.flatnonzero(w[:, j] != 0).tolist() and int(e.get("size")) == len(idx)


MAYA_SAMPLE = """<?xml version="1.0"?>
<deformerWeight>
  <headerInfo fileName="C:/Users/me/weights.xml" worldMatrix="{identity}"/>
  <shape name="pCubeShape1" group="9" stride="3" size="4" max="4">
    <point index="0" value=" -0.500 -0.500 0.500"/>
    <point index="1" value=" 0.500 -0.500 0.500"/>
    <point index="2" value=" -0.500 0.500 0.500"/>
    <point index="3" value=" 0.500 0.500 0.500"/>
  </shape>
  <weights deformer="skinCluster1" source="joint1" shape="pCubeShape1" layer="0" defaultValue="0.000" size="2" max="1">
    <point index="0" value="1.000"/>
    <point index="1" value="0.250"/>
  </weights>
  <weights deformer="skinCluster1" source="joint2" shape="pCubeShape1" layer="1" defaultValue="0.000" size="3" max="3">
    <point index="1" value="0.750"/>
    <point index="2" value="1.000"/>
    <point index="3" value="1.000"/>
  </weights>
</deformerWeight>
""".replace("{identity}", " ".join(f"{v:.6f}" for v in np.eye(4).ravel()) + " ")


def test_reads_a_maya_written_file(tmp_path):
    path = tmp_path / "maya.xml"
    path.write_text(MAYA_SAMPLE)
    w, names = X.read_maya(path)
    assert names == ["joint1", "joint2"]
    np.testing.assert_array_equal(w, [[1.0, 0.0], [0.25, 0.75], [0.0, 1.0], [0.0, 1.0]])


def test_import_weights_into_a_rig(rig, tmp_path):
    path = tmp_path / "w.xml"
    rig.export_maya(path)
    fresh = Rig(rig.mesh, [Deformer(n, position=(0, 0, 0)) for n in rig.names], blend="none")
    assert fresh.import_weights(path) == rig.names
    assert fresh.weights().tobytes() == rig.weights().tobytes()
    fresh.undo()
    assert fresh.history == []
    empty = Rig(rig.mesh)
    with pytest.raises(FalloffError, match="create=True"):
        empty.import_weights(path)
    empty.import_weights(path, create=True)
    assert empty.names == rig.names


def test_bad_weight_files(rig, tmp_path):
    n = rig.mesh.n_vertices
    rig.export_npz(tmp_path / "w.npz")
    with pytest.raises(ExportError, match="another mesh"):
        X.read_npz(tmp_path / "w.npz", n_vertices=n + 1)
    np.savez(tmp_path / "obj.npz", weights=np.array([[object()]], dtype=object), names=np.array(["a"]))
    with pytest.raises(ExportError, match="pickle"):
        X.read_npz(tmp_path / "obj.npz")
    (tmp_path / "cut.npz").write_bytes((tmp_path / "w.npz").read_bytes()[:40])
    with pytest.raises(ProjectFileError):
        X.read_npz(tmp_path / "cut.npz")
    (tmp_path / "other.json").write_text('{"hello": 1}')
    with pytest.raises(ExportError, match="not a falloff weights file"):
        X.read_json(tmp_path / "other.json")
    (tmp_path / "bomb.xml").write_text('<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaa">]><deformerWeight/>')
    with pytest.raises(ExportError, match="DOCTYPE"):
        X.read_maya(tmp_path / "bomb.xml")
    (tmp_path / "bad.xml").write_text(MAYA_SAMPLE.replace('value="0.250"', 'value="lots"'))
    with pytest.raises(ExportError, match="non-numeric"):
        X.read_maya(tmp_path / "bad.xml")
    with pytest.raises(ExportError, match="extension"):
        rig.export_weights(tmp_path / "w.csv")
    with pytest.raises(ProjectFileError, match="no such file"):
        X.read_weights(tmp_path / "missing.json")


def test_written_files_get_ordinary_permissions(rig, tmp_path):
    mask = os.umask(0o022)
    os.umask(mask)
    expect = 0o666 & ~mask
    for name in ("a.glb", "a.npz", "a.json", "a.xml", "a.falloff"):
        p = tmp_path / name
        if name.endswith(".glb"):
            rig.export_gltf(p)
        elif name.endswith(".falloff"):
            rig.save(p)
        else:
            rig.export_weights(p)
        assert stat.S_IMODE(p.stat().st_mode) == expect, name
    os.chmod(tmp_path / "a.json", 0o640)  # replacing a file keeps its permissions
    rig.export_json(tmp_path / "a.json")
    assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o640


def test_write_weights_picks_the_format_from_the_extension_or_the_argument(tmp_path):
    w = np.array([[0.25, 0.75], [1.0, 0.0]])
    X.write_weights(tmp_path / "a.npz", w, ["p", "q"], blend="anchor")
    got, names = X.read_weights(tmp_path / "a.npz")
    np.testing.assert_array_equal(got, w)
    assert names == ["p", "q"]
    X.write_weights(tmp_path / "a.txt", w, ["p", "q"], "json")
    assert json.loads((tmp_path / "a.txt").read_text())["weights"]["q"] == [0.75, 0.0]
    X.write_weights(tmp_path / "a.xml", w, ["p", "q"], shape="bodyShape")
    assert ET.parse(tmp_path / "a.xml").getroot().find("weights").get("shape") == "bodyShape"
    with pytest.raises(ExportError, match="options of the Maya format"):
        X.write_weights(tmp_path / "b.npz", w, ["p", "q"], shape="bodyShape")

