"""``bake/batch.py``: planning a batch: formats, project globs, unique output names, items."""

from __future__ import annotations

import json

import pytest
from falloff.engine.bake import EXTENSIONS, MANIFESTS, BakeItem, expand_projects, parse_formats, plan
from falloff.engine.bake.batch import overwrites_inputs
from falloff.engine.errors import FalloffError


def test_planning_and_formats(tmp_path):
    assert parse_formats("gltf, NPZ,maya,usd,glb") == ("gltf", "npz", "maya", "usd")
    with pytest.raises(FalloffError, match="unknown bake format 'fbx'"):
        parse_formats("gltf,fbx")
    with pytest.raises(FalloffError, match="no bake format"):
        parse_formats("")
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "face.falloff").write_bytes(b"")
    paths, unmatched = expand_projects([str(tmp_path / "**" / "*.falloff"), str(tmp_path / "none*.falloff")])
    assert len(paths) == 2 and unmatched == [str(tmp_path / "none*.falloff")]
    items = plan(paths, tmp_path / "out", "npz", target_mesh=tmp_path / "dense" / "{stem}.obj")
    assert len({it.name for it in items}) == 2 and all(it.name.startswith("face-") for it in items)
    assert all(it.target_mesh == str(tmp_path / "dense" / "face.obj") for it in items)


def test_a_bake_item_travels_as_plain_data_and_names_its_files(tmp_path):
    item = BakeItem(str(tmp_path / "p.falloff"), str(tmp_path / "out"), "p", ("gltf", "usd"), None, True)
    d = json.loads(json.dumps(item.to_dict()))
    assert d["formats"] == ["gltf", "usd"] and BakeItem.from_dict(d) == item
    assert item.output("gltf") == str(tmp_path / "out" / "p.glb")
    assert item.output("usd") == str(tmp_path / "out" / "p.usda")
    assert item.manifest == str(tmp_path / "out" / MANIFESTS / "p.bake.json")
    assert set(EXTENSIONS) == {"gltf", "npz", "maya", "json", "usd"}


def test_plan_keeps_order_and_gives_shared_stems_distinct_names(tmp_path):
    paths = [tmp_path / "a" / "shot.falloff", tmp_path / "b" / "Shot.falloff", tmp_path / "solo.falloff"]
    items = plan(paths, tmp_path / "out", "npz", force=True)
    assert [it.project for it in items] == [str(p) for p in paths]
    names = [it.name for it in items]
    assert names[2] == "solo" and names[0].startswith("shot-") and names[1].startswith("Shot-")
    assert len({n.casefold() for n in names}) == 3 and all(it.force for it in items)
    (one,) = plan([tmp_path / "x.falloff"], tmp_path / "out", "npz", target_mesh=tmp_path / "all.obj")
    assert one.target_mesh == str(tmp_path / "all.obj")


def test_overwrites_inputs_names_the_item_that_would_replace_an_input(tmp_path):
    (safe,) = plan([tmp_path / "in" / "a.falloff"], tmp_path, "npz")
    assert overwrites_inputs([safe]) == {}
    (mesh_clash,) = plan([tmp_path / "c.falloff"], tmp_path, "npz", target_mesh=tmp_path / "c.npz")
    found = overwrites_inputs([mesh_clash])
    assert list(found) == [0] and "c.npz" in found[0] and "another --out folder" in found[0]
    # the first item's JSON output is the second item's project
    writes = BakeItem(str(tmp_path / "src" / "w.falloff"), str(tmp_path / "o"), "w", ("json",))
    reads = BakeItem(str(tmp_path / "o" / "w.json"), str(tmp_path / "elsewhere"), "v", ("npz",))
    assert list(overwrites_inputs([writes, reads])) == [0]
