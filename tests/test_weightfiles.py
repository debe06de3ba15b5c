"""``io/weightfiles.py``: .npz, JSON and Maya deformerWeights XML, written and read back."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from falloff.engine import Deformer, ExportError, FalloffError, Rig, WeightsFileError
from falloff.engine.io import weightfiles as W


@pytest.mark.parametrize("ext", ["npz", "json", "xml"])
def test_weight_files_round_trip_exactly(sheet_rig, tmp_path, ext):
    path = tmp_path / f"w.{ext}"
    sheet_rig.export_weights(path)
    w, names = W.read_weights(path, n_vertices=sheet_rig.mesh.n_vertices)
    assert names == sheet_rig.names
    assert w.tobytes() == sheet_rig.weights().tobytes()


def test_npz_and_json_layout(sheet_rig, tmp_path):
    sheet_rig.export_weights(tmp_path / "w.npz", "npz")
    with np.load(tmp_path / "w.npz", allow_pickle=False) as z:
        assert z["weights"].dtype == np.float64 and list(z["names"]) == sheet_rig.names
    sheet_rig.export_weights(tmp_path / "w.json", "json")
    doc = json.loads((tmp_path / "w.json").read_text())
    assert doc["format"] == "falloff-weights" and doc["deformers"] == sheet_rig.names
    assert doc["weights"]["left"] == sheet_rig.weights()[:, 0].tolist()


def test_maya_xml_layout(sheet_rig, tmp_path):
    path = tmp_path / "w.xml"
    sheet_rig.export_weights(path, deformer="skinCluster7")
    root = ET.parse(path).getroot()
    assert root.tag == "deformerWeight" and root.find("headerInfo") is not None
    shape = root.find("shape")
    assert shape.get("name") == "sheetShape" and int(shape.get("size")) == sheet_rig.mesh.n_vertices
    p0 = [float(x) for x in shape.find("point").get("value").split()]
    np.testing.assert_array_equal(p0, sheet_rig.mesh.vertices[0])
    els = root.findall("weights")
    assert [e.get("source") for e in els] == sheet_rig.names
    assert all(e.get("deformer") == "skinCluster7" and e.get("shape") == "sheetShape" for e in els)
    w = sheet_rig.weights()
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
    w, names = W.read_maya(path)
    assert names == ["joint1", "joint2"]
    np.testing.assert_array_equal(w, [[1.0, 0.0], [0.25, 0.75], [0.0, 1.0], [0.0, 1.0]])


def test_import_weights_into_a_rig(sheet_rig, tmp_path):
    path = tmp_path / "w.xml"
    sheet_rig.export_weights(path)
    fresh = Rig(sheet_rig.mesh, [Deformer(n, position=(0, 0, 0)) for n in sheet_rig.names], blend="none")
    assert fresh.import_weights(path) == sheet_rig.names
    assert fresh.weights().tobytes() == sheet_rig.weights().tobytes()
    fresh.undo()
    assert fresh.history == []
    empty = Rig(sheet_rig.mesh)
    with pytest.raises(FalloffError, match="create=True"):
        empty.import_weights(path)
    empty.import_weights(path, create=True)
    assert empty.names == sheet_rig.names


def test_bad_weight_files(sheet_rig, tmp_path):
    n = sheet_rig.mesh.n_vertices
    sheet_rig.export_weights(tmp_path / "w.npz", "npz")
    with pytest.raises(ExportError, match="another mesh"):
        W.read_npz(tmp_path / "w.npz", n_vertices=n + 1)
    np.savez(tmp_path / "obj.npz", weights=np.array([[object()]], dtype=object), names=np.array(["a"]))
    with pytest.raises(ExportError, match="pickle"):
        W.read_npz(tmp_path / "obj.npz")
    (tmp_path / "cut.npz").write_bytes((tmp_path / "w.npz").read_bytes()[:40])
    with pytest.raises(WeightsFileError):
        W.read_npz(tmp_path / "cut.npz")
    (tmp_path / "other.json").write_text('{"hello": 1}')
    with pytest.raises(ExportError, match="not a falloff weights file"):
        W.read_json(tmp_path / "other.json")
    (tmp_path / "bomb.xml").write_text('<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaa">]><deformerWeight/>')
    with pytest.raises(ExportError, match="DOCTYPE"):
        W.read_maya(tmp_path / "bomb.xml")
    (tmp_path / "bad.xml").write_text(MAYA_SAMPLE.replace('value="0.250"', 'value="lots"'))
    with pytest.raises(ExportError, match="non-numeric"):
        W.read_maya(tmp_path / "bad.xml")
    with pytest.raises(ExportError, match="extension"):
        sheet_rig.export_weights(tmp_path / "w.csv")
    with pytest.raises(WeightsFileError, match=r"no such weights file \(JSON\)"):
        W.read_weights(tmp_path / "missing.json")


def test_write_weights_picks_the_format_from_the_extension_or_the_argument(tmp_path):
    w = np.array([[0.25, 0.75], [1.0, 0.0]])
    W.write_weights(tmp_path / "a.npz", w, ["p", "q"], blend="anchor")
    got, names = W.read_weights(tmp_path / "a.npz")
    np.testing.assert_array_equal(got, w)
    assert names == ["p", "q"]
    W.write_weights(tmp_path / "a.txt", w, ["p", "q"], "json")
    assert json.loads((tmp_path / "a.txt").read_text())["weights"]["q"] == [0.75, 0.0]
    W.write_weights(tmp_path / "a.xml", w, ["p", "q"], shape="bodyShape")
    assert ET.parse(tmp_path / "a.xml").getroot().find("weights").get("shape") == "bodyShape"
    with pytest.raises(ExportError, match="options of the Maya format"):
        W.write_weights(tmp_path / "b.npz", w, ["p", "q"], shape="bodyShape")


W4 = np.array([[0.25, 0.75, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.1, 0.2, 0.3]]) / 3.0


@pytest.mark.parametrize(
    ("write", "read", "ext"), [("write_npz", "read_npz", "npz"), ("write_json", "read_json", "json")]
)
def test_npz_and_json_writers_and_readers_round_trip_bits(tmp_path, write, read, ext):
    path = tmp_path / f"w.{ext}"
    getattr(W, write)(path, W4, ["a", "b", "c"], blend="anchor")
    w, names = getattr(W, read)(path, n_vertices=4)
    assert names == ["a", "b", "c"] and w.tobytes() == W4.tobytes()
    if ext == "json":
        doc = json.loads(path.read_text())
        assert (doc["n_vertices"], doc["blend"], doc["version"]) == (4, "anchor", 1)
    else:
        with np.load(path, allow_pickle=False) as z:
            assert str(z["blend"]) == "anchor" and str(z["format"]) == "falloff-weights"


def test_maya_writer_and_reader_round_trip_bits(tmp_path, raises):
    path = tmp_path / "w.xml"
    W.write_maya(path, W4, ["a", "b", "c"], shape="bodyShape", deformer="skinCluster3")
    w, names = W.read_maya(path, n_vertices=4)
    assert names == ["a", "b", "c"] and w.tobytes() == W4.tobytes()
    assert W.read_maya(path, n_vertices=4, deformer="skinCluster3")[0].tobytes() == W4.tobytes()
    with raises(ExportError, "no <weights> elements for deformer 'skinCluster9'"):
        W.read_maya(path, deformer="skinCluster9")
    # vertices whose weight is the default are left out, and read back as it
    W.write_maya(path, W4 + 0.5, ["a", "b", "c"], default_value=0.5)
    els = ET.parse(path).getroot().findall("weights")
    assert [int(e.get("size")) for e in els] == [3, 2, 1]  # the non-zeros of W4's columns
    assert float(els[0].get("defaultValue")) == 0.5


def test_weights_format_from_the_argument_or_the_extension(raises):
    assert [W.weights_format(p) for p in ("a.npz", "b.JSON", "c.xml", "d.tar.xml")] == ["npz", "json", "maya", "maya"]
    assert W.weights_format("a.txt", "XML") == "maya" and W.weights_format("a.npz", "json") == "json"
    with raises(ExportError, "unknown weights format 'csv'"):
        W.weights_format("a.npz", "csv")
    with raises(ExportError, "a.csv", ".npz, .json or .xml", "format="):
        W.weights_format("a.csv")


def test_check_matrix_names_what_does_not_fit(raises):
    w, names = W.check_matrix([[1, 0], [0, 1]], [7, "b"])
    assert w.dtype == np.float64 and names == ["7", "b"]
    with raises(ExportError, "(n_vertices, n_deformers) matrix", "(3,)"):
        W.check_matrix([1, 2, 3], ["a"])
    with raises(ExportError, "2 weight columns but 1 names"):
        W.check_matrix(np.zeros((3, 2)), ["a"])
    with raises(ExportError, "unique"):
        W.check_matrix(np.zeros((3, 2)), ["a", "a"])
    with raises(ExportError, "nan", "recompute"):
        W.check_matrix([[np.nan]], ["a"])
    with raises(ExportError, "array of numbers"):
        W.check_matrix([["x"]], ["a"])
