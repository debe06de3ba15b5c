"""``bake/item.py``: one item where it runs: its outputs, resume, and the per-deformer split."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from falloff.engine import Rig
from falloff.engine.bake import BakeItem, BakeResult, bake_item, deformer_groups, finish_split, plan, weigh_deformers
from falloff.engine.bake.item import write_outputs
from falloff.engine.io.gltf import read_gltf_weights
from falloff.engine.io.weightfiles import read_weights

from .rigs import two_sided_grid_rig


def test_deformer_groups_cover_every_deformer_once():
    assert deformer_groups(3, 8) == [[0], [1], [2]]
    assert deformer_groups(5, 2) == [[0, 2, 4], [1, 3]]
    assert deformer_groups(1, 0) == [[0]]


@pytest.fixture
def project(tmp_path) -> Path:
    p = tmp_path / "grid.falloff"
    two_sided_grid_rig(9, "normalize", False).save(p)
    return p


def test_write_outputs_writes_each_format_from_the_rig(project, tmp_path):
    rig = Rig.open(project)
    (item,) = plan([project], tmp_path / "out", "npz,maya,gltf")
    stages: dict[str, float] = {}
    files = write_outputs(item, rig, stages)
    assert files == [item.output(f) for f in ("npz", "maya", "gltf")] and set(stages) == {"npz", "maya", "gltf"}
    for f in files[:2]:
        w, names = read_weights(f)
        assert names == rig.names and w.tobytes() == rig.weights().tobytes()
    joints, _, joint_names = read_gltf_weights(files[2])
    assert joint_names == ["falloff_root", *rig.names] and len(joints) == rig.mesh.n_vertices


def test_bake_item_bakes_then_finds_its_outputs_current(project, tmp_path):
    (item,) = plan([project], tmp_path / "out", "npz")
    first = BakeResult.from_dict(bake_item(item))
    assert first.status == "baked" and first.outputs == [item.output("npz")] and first.n_vertices == 81
    w, _ = read_weights(item.output("npz"))
    assert w.tobytes() == Rig.open(project).weights().tobytes()
    again = BakeResult.from_dict(bake_item(item.to_dict()))  # plain data, as a worker receives it
    assert again.status == "skipped" and again.key == first.key and again.n_vertices == 81
    forced = BakeResult.from_dict(bake_item(BakeItem.from_dict({**item.to_dict(), "force": True})))
    assert forced.status == "baked"


def test_a_split_item_weighed_per_deformer_equals_the_whole_bake(project, tmp_path):
    (whole,) = plan([project], tmp_path / "whole", "npz")
    bake_item(whole)
    (item,) = plan([project], tmp_path / "split", "npz")
    prepared = bake_item(item, split_vertices=1)
    assert prepared["status"] == "split" and os.path.exists(prepared["staging"])
    groups = deformer_groups(prepared["n_deformers"], 2)
    blocks = [weigh_deformers(prepared["staging"], g) for g in groups]
    done = BakeResult.from_dict(
        finish_split(item.to_dict(), prepared["staging"], prepared["key"], prepared, groups, *blocks)
    )
    assert done.status == "baked" and done.tasks == len(groups) + 2
    assert not os.path.exists(prepared["staging"])
    assert read_weights(item.output("npz"))[0].tobytes() == read_weights(whole.output("npz"))[0].tobytes()


def test_finish_split_refuses_a_block_of_the_wrong_shape(project, tmp_path):
    (item,) = plan([project], tmp_path / "split", "npz")
    prepared = bake_item(item, split_vertices=1)
    groups = deformer_groups(prepared["n_deformers"], 2)
    blocks = [weigh_deformers(prepared["staging"], g)[:-1] for g in groups]  # one vertex short
    done = finish_split(item.to_dict(), prepared["staging"], prepared["key"], prepared, groups, *blocks)
    assert done["status"] == "failed" and "expected (81, 1)" in done["error"]
    assert not os.path.exists(item.output("npz"))


def test_a_project_with_an_exact_deformer_bakes_its_exact_weights(tmp_path):
    rig = two_sided_grid_rig(9, "normalize", False)
    p = tmp_path / "exact.falloff"
    rig.set_metric("right", "exact")
    rig.save(p)
    (item,) = plan([p], tmp_path / "out", "npz")
    done = BakeResult.from_dict(bake_item(item))
    assert done.status == "baked"
    w, names = read_weights(item.output("npz"))
    assert Rig.open(p)["right"].metric == "exact"
    # a flat grid: the exact surface distance is the straight line, so "space" (a closed form)
    # must give the same weights
    rig.set_metric("right", "space")
    np.testing.assert_allclose(w, rig.weights(), atol=1e-12)
    assert names == rig.names
