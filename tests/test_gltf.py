"""``io/gltf.py``: glTF 2.0 skins, read back with pygltflib and trimesh and checked by the Khronos
validator.

The validator is the npm package gltf-validator run under Node.js (``tests/gltf_check.py``); these
tests never skip: without node or the package they fail and say how to install them.
"""

from __future__ import annotations

import base64

import numpy as np
import pygltflib
import pytest
import trimesh
from falloff.engine import Deformer, ExportError, Mesh, Rig
from falloff.engine.controls import MatrixControl
from falloff.engine.io import gltf as G

from .geometry import grid
from .gltf_check import read_accessor, validate


def _dense(joints: np.ndarray, weights: np.ndarray, n_joints: int) -> np.ndarray:
    out = np.zeros((len(joints), n_joints))
    for slot in range(joints.shape[1]):
        np.add.at(out, (np.arange(len(joints)), joints[:, slot]), weights[:, slot])
    return out


def test_gltf_skin_reads_back_with_pygltflib(sheet_rig, tmp_path):
    path = tmp_path / "sheet.glb"
    sheet_rig.export_gltf(path)
    g = pygltflib.GLTF2().load(path)
    blob = g.binary_blob()
    skin = g.skins[0]
    names = [g.nodes[j].name for j in skin.joints]
    assert names == ["falloff_root", "left", "right", "mid"]
    prim = g.meshes[0].primitives[0]
    pos = read_accessor(g, prim.attributes.POSITION, blob)
    np.testing.assert_array_equal(pos, sheet_rig.mesh.vertices.astype(np.float32))
    np.testing.assert_array_equal(read_accessor(g, prim.indices, blob).reshape(-1, 3), sheet_rig.mesh.faces)
    joints = read_accessor(g, prim.attributes.JOINTS_0, blob).astype(int)
    weights = read_accessor(g, prim.attributes.WEIGHTS_0, blob).astype(np.float64)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-6)
    # Anchor mode, at most 4 influences here (root + 3): the file holds [rest, w_left, w_right, w_mid].
    w = sheet_rig.weights()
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
    j2, w2, n2 = G.read_gltf_weights(path)
    assert n2 == names and np.array_equal(j2, joints) and np.array_equal(w2, weights)


def test_gltf_reads_back_with_trimesh(sheet_rig, tmp_path):
    path = tmp_path / "sheet.glb"
    sheet_rig.export_gltf(path)
    scene = trimesh.load(path, force="scene", process=False)
    (geom,) = scene.geometry.values()
    np.testing.assert_allclose(geom.vertices, sheet_rig.mesh.vertices, atol=1e-6)
    np.testing.assert_array_equal(geom.faces, sheet_rig.mesh.faces)
    assert {"falloff_root", "left", "right", "mid"} <= set(scene.graph.nodes)
    t, _ = scene.graph.get("right")
    np.testing.assert_allclose(t[:3, 3], [1.8, 0.5, 0.0], atol=1e-7)


def test_posed_gltf_skins_to_the_rig_deformation(sheet_rig, tmp_path):
    """Skin the file's rest mesh with its joints (world transforms from trimesh's scene graph,
    inverse bind matrices and weights from pygltflib): the result is sheet_rig.deform()."""
    rig2 = Rig(sheet_rig.mesh, [d.copy() for d in sheet_rig.deformers], blend="normalize")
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
    G.write_gltf(path, mesh, w, names)
    joints, weights, _ = G.read_gltf_weights(path)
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


def test_gltf_files_pass_the_khronos_validator(sheet_rig, tmp_path, real_mesh):
    files = {
        "rest.glb": lambda p: sheet_rig.export_gltf(p),
        "rest.gltf": lambda p: sheet_rig.export_gltf(p),
        "posed.glb": lambda p: sheet_rig.export_gltf(p, posed=True),
    }
    posed = Rig(sheet_rig.mesh, [d.copy() for d in sheet_rig.deformers])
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
    files["300-joints.glb"] = lambda p: G.write_gltf(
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


def test_gltf_errors(sheet_rig, tmp_path):
    with pytest.raises(ExportError, match=".glb or .gltf"):
        sheet_rig.export_gltf(tmp_path / "x.fbx")
    with pytest.raises(ExportError, match="rest joint"):
        G.write_gltf(tmp_path / "x.glb", sheet_rig.mesh, np.zeros((sheet_rig.mesh.n_vertices, 1)), ["falloff_root"])
    with pytest.raises(ExportError, match="names"):
        G.write_gltf(tmp_path / "x.glb", sheet_rig.mesh, np.zeros((sheet_rig.mesh.n_vertices, 2)), ["a"])
    sheared = Rig(
        sheet_rig.mesh,
        [Deformer("s", focal=[0], control=MatrixControl([[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]))],
    )
    with pytest.raises(ExportError, match="shear"):
        sheared.export_gltf(tmp_path / "s.glb", posed=True)
    sheared.export_gltf(tmp_path / "s.glb")  # the rest pose is always exportable


def test_skin_influences_by_hand():
    w = np.array(
        [
            [0.5, 0.2, 0.0, 0.0, 0.0],  # rest 0.3: [rest, 0.5, 0.2] -> joints 1, 0, 2
            [0.8, 0.6, 0.0, 0.0, 0.0],  # sums to 1.4: no rest, renormalized
            [0.0, 0.0, 0.0, 0.0, 0.0],  # untouched: all on the root
            [0.1, 0.2, 0.3, 0.15, 0.05],  # six influences (rest 0.2), the top four kept: 0.3, 0.2, 0.2, 0.15
        ]
    )
    joints, weights = G.skin_influences(w)
    assert joints.dtype == np.int64 and joints.shape == weights.shape == (4, 4)
    np.testing.assert_array_equal(joints[0], [1, 0, 2, 0])
    np.testing.assert_allclose(weights[0], [0.5, 0.3, 0.2, 0.0])
    np.testing.assert_array_equal(joints[1], [1, 2, 0, 0])
    np.testing.assert_allclose(weights[1], [0.8 / 1.4, 0.6 / 1.4, 0, 0])
    np.testing.assert_array_equal(joints[2], [0, 0, 0, 0])
    np.testing.assert_array_equal(weights[2], [1, 0, 0, 0])
    assert joints[3, 0] == 3 and set(joints[3, 1:3]) == {0, 2} and joints[3, 3] == 4  # ties: in index order
    np.testing.assert_allclose(weights[3], np.array([0.3, 0.2, 0.2, 0.15]) / 0.85)
    one, w1 = G.skin_influences(np.array([[0.25]]), max_influences=4)  # fewer influences than slots: padded
    np.testing.assert_array_equal(one, [[0, 1, 0, 0]])
    np.testing.assert_allclose(w1, [[0.75, 0.25, 0, 0]])


def test_skin_influences_refuses_negative_or_non_finite_weights(raises):
    for bad in ([[-0.1]], [[np.nan]], [0.5, 0.5]):
        with raises(ExportError, "finite, non-negative (n, k)"):
            G.skin_influences(bad)


def test_check_skin_names_what_does_not_fit(sheet_rig, raises):
    mesh = sheet_rig.mesh
    n = mesh.n_vertices
    w, names, piv = G.check_skin(mesh, np.zeros((n, 2)), ["a", "b"])
    assert w.shape == (n, 2) and names == ["a", "b"] and piv.tolist() == [[0, 0, 0], [0, 0, 0]]
    with raises(ExportError, f"{n - 1} weight rows", f"{n} vertices"):
        G.check_skin(mesh, np.zeros((n - 1, 2)), ["a", "b"])
    with raises(ExportError, "shape (2, 3)"):
        G.check_skin(mesh, np.zeros((n, 2)), ["a", "b"], pivots=[[0, 0, 0]])
    with raises(ExportError, "finite"):
        G.check_skin(mesh, np.zeros((n, 2)), ["a", "b"], pivots=[[0, 0, 0], [np.inf, 0, 0]])
    points = Mesh(mesh.vertices[:3], np.zeros((0, 3), dtype=np.int64))
    with raises(ExportError, "no faces"):
        G.check_skin(points, np.zeros((3, 1)), ["a"])
