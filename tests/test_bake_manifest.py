"""``bake/manifest.py``: the content key and the manifest that say an item's outputs are current."""

from __future__ import annotations

import hashlib
import json

from falloff.engine import MeshFileError, Rig
from falloff.engine.bake import content_key, plan
from falloff.engine.bake import manifest as M

from .rigs import two_sided_grid_rig


def test_content_key_follows_what_changes_the_weights(tmp_path):
    project = tmp_path / "charlie.falloff"
    two_sided_grid_rig(21, "normalize", True).save(project)
    rig = Rig.open(project)
    k = content_key(rig, ("npz",))
    assert content_key(Rig.open(project), ("npz",)) == k
    assert content_key(rig, ("npz",), "abc") != k
    assert content_key(rig, ("npz", "gltf")) != k
    rig.set_locked("left", False)
    assert content_key(rig, ("npz",)) != k
    rig.set_locked("left", True)
    rig.set_metric("right", "space")
    k_space = content_key(rig, ("npz",))
    assert k_space != k
    rig.set_metric("right", "exact")  # the exact solver's weights are baked again, not reused
    assert content_key(rig, ("npz",)) not in (k, k_space)


def test_file_digest_is_the_sha256_of_the_bytes(tmp_path, raises):
    p = tmp_path / "dense.obj"
    data = bytes(range(256)) * 5000  # more than one 1 MiB chunk
    p.write_bytes(data)
    assert M.file_digest(str(p)) == hashlib.sha256(data).hexdigest()
    with raises(MeshFileError, "no such mesh file"):
        M.file_digest(str(tmp_path / "missing.obj"))


def _baked(tmp_path):
    """A planned item whose outputs exist and whose manifest was written for key "k1"."""
    rig = two_sided_grid_rig(5, "none", False)
    (item,) = plan([tmp_path / "p.falloff"], tmp_path / "out", "npz,json")
    (tmp_path / "out").mkdir()
    rig.export_weights(item.output("npz"))
    rig.export_weights(item.output("json"))
    M.write_manifest(item, "k1", rig, 1.23456)
    return item, rig


def test_a_written_manifest_records_each_output(tmp_path):
    item, rig = _baked(tmp_path)
    doc = json.loads(open(item.manifest).read())
    assert doc == M.read_manifest(item)
    assert doc["key"] == "k1" and doc["deformers"] == rig.names and doc["n_vertices"] == 25
    assert doc["seconds"] == 1.2346
    for fmt in ("npz", "json"):
        data = open(item.output(fmt), "rb").read()
        assert doc["outputs"][fmt] == {
            "file": f"p.{'npz' if fmt == 'npz' else 'json'}",
            "size": len(data),
            "sha256": hashlib.sha256(data).hexdigest(),
        }


def test_outputs_are_current_only_for_the_same_key_and_sizes(tmp_path):
    item, _ = _baked(tmp_path)
    assert M.current_outputs(item, "k1") == [item.output("npz"), item.output("json")]
    assert M.current_outputs(item, "k2") is None  # another content key: bake again
    with open(item.output("json"), "ab") as f:
        f.write(b" ")  # an output changed size behind the manifest's back
    assert M.current_outputs(item, "k1") is None


def test_a_damaged_or_missing_manifest_reads_as_none(tmp_path):
    item, _ = _baked(tmp_path)
    for text in ("{", "[]", "[" * 100000, "\xff"):
        open(item.manifest, "w").write(text)
        assert M.read_manifest(item) is None and M.current_outputs(item, "k1") is None
    (item_missing,) = plan([tmp_path / "q.falloff"], tmp_path / "out", "npz")
    assert M.read_manifest(item_missing) is None
