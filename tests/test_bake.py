"""The bake: every format, resume, atomic outputs, failures that stay alone, local processes and Dask.

Expected weights come from the projects' deformers evaluated one by one on the project mesh and
blended with :func:`falloff.engine.blend.blend` (not through the bake). The Dask tests run a real
``distributed.LocalCluster`` of two worker processes on loopback; one test kills a worker in the
middle of the batch and checks that every output is still right.

Each module of the package has its own tests too: test_bake_batch.py, test_bake_item.py,
test_bake_manifest.py, test_bake_report.py, test_bake_runners.py, test_bake_scheduler.py.
"""

from __future__ import annotations

import functools
import json
import os
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, Rig, Warp, distance_field, export
from falloff.engine.bake import (
    bake,
    summary_table,
)
from falloff.engine.blend import blend

from . import bake_hooks
from .rigs import two_sided_grid_rig

NAMES = ("alpha", "bravo", "charlie", "delta")


def _woody_rig(m: Mesh) -> Rig:
    d = distance_field(m, [0], "surface")
    s = m.scale
    return Rig(
        m,
        [
            Deformer("head", focal=d < 0.05 * s, falloff=(d >= 0.05 * s) & (d < 0.3 * s)),
            Deformer("foot", focal=d > 0.8 * d[np.isfinite(d)].max(), metric="edges", warp=Warp.linear()),
        ],
    )


def _spot_rig() -> Rig:
    m = Mesh.example("spot")
    z = m.vertices[:, 2]
    top = z.max()
    return Rig(
        m,
        [Deformer("nose", focal=z > top - 0.05, falloff=(z <= top - 0.05) & (z > top - 0.4), metric="space")],
        blend="anchor",
    )


def _make(folder: Path, woody: Mesh) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    rigs = {"alpha": _woody_rig(woody), "bravo": _spot_rig(), "charlie": two_sided_grid_rig(21, "normalize", True)}
    rigs["delta"] = two_sided_grid_rig(15, "none", False)
    out = {}
    for name, rig in rigs.items():
        out[name] = folder / f"{name}.falloff"
        rig.save(out[name])
    return out


@pytest.fixture(scope="module")
def projects(tmp_path_factory, real_mesh) -> dict[str, Path]:
    return _make(tmp_path_factory.mktemp("projects"), real_mesh("woody"))


@pytest.fixture(scope="module")
def expected(projects) -> dict[str, tuple[np.ndarray, list[str]]]:
    """Each project's blended weights, from its deformers one by one and the blend function."""
    out = {}
    for name, path in projects.items():
        rig = Rig.open(path)
        raw = np.stack([Deformer.from_dict(d.to_dict()).weights(rig.mesh) for d in rig.deformers], axis=1)
        out[name] = (blend(raw, rig.blend, locked=np.array(rig.locked)), rig.names)
    return out


@pytest.fixture(scope="module")
def serial(projects, tmp_path_factory) -> Path:
    """The reference serial bake (npz + glTF) every other way of running is compared with."""
    out = tmp_path_factory.mktemp("serial")
    res = bake([str(p) for p in projects.values()], out, "gltf,npz", runner="serial")
    assert [r.status for r in res] == ["baked"] * len(projects)
    return out


def _copy(projects: dict[str, Path], folder: Path) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    return {n: Path(shutil.copy(p, folder / p.name)) for n, p in projects.items()}


def _same_as_serial(out: Path, serial: Path, names=NAMES) -> None:
    for n in names:
        w, nm = export.read_npz(out / f"{n}.npz")
        w0, nm0 = export.read_npz(serial / f"{n}.npz")
        assert nm == nm0
        np.testing.assert_array_equal(w, w0)
        assert (out / f"{n}.glb").read_bytes() == (serial / f"{n}.glb").read_bytes()


def _no_temp_files(out: Path) -> None:
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]


# ------------------------------------------------------------------------------- serial


def test_every_format_holds_the_recomputed_weights(projects, expected, tmp_path):
    res = bake([str(projects["alpha"]), str(projects["charlie"])], tmp_path, "gltf,npz,maya,json,usd", runner="serial")
    assert [r.status for r in res] == ["baked", "baked"]
    assert set(res[0].stages) == {"open", "weights", "gltf", "npz", "maya", "json", "usd", "manifest"}
    assert sum(res[0].stages.values()) <= res[0].seconds
    for n in ("alpha", "charlie"):
        w, names = expected[n]
        npz, nm = export.read_npz(tmp_path / f"{n}.npz", n_vertices=len(w))
        assert nm == names
        np.testing.assert_allclose(npz, w, rtol=0, atol=1e-12)
        js, _ = export.read_json(tmp_path / f"{n}.json", n_vertices=len(w))
        np.testing.assert_allclose(js, w, rtol=0, atol=1e-12)
        maya, nm = export.read_maya(tmp_path / f"{n}.xml", n_vertices=len(w))
        assert nm == names
        np.testing.assert_allclose(maya, w, rtol=0, atol=1e-12)
        joints, jw, jnames = export.read_gltf_weights(tmp_path / f"{n}.glb")
        assert jnames == [export.ROOT_JOINT, *names]
        # Each vertex's influence on deformer j, read back from the skin, is its blended weight
        # (renormalized with the rest joint over at most 4 influences: exact for 2 deformers).
        got = np.zeros((len(w), len(names) + 1))
        np.add.at(got, (np.arange(len(w))[:, None].repeat(4, 1), joints), jw)
        rest = np.maximum(1 - w.sum(axis=1), 0)
        want = np.concatenate([rest[:, None], w], axis=1)
        want /= want.sum(axis=1, keepdims=True)
        np.testing.assert_allclose(got, want, atol=2e-7)
        usd = (tmp_path / f"{n}.usda").read_text()
        assert usd.startswith("#usda 1.0") and "primvars:skel:jointWeights" in usd
        assert all(f'"falloff_root/{x}"' in usd for x in names)
        man = json.loads((tmp_path / ".falloff-manifests" / f"{n}.bake.json").read_text())
        assert set(man["outputs"]) == {"gltf", "npz", "maya", "json", "usd"}
        assert man["deformers"] == names
    _no_temp_files(tmp_path)
    # Outputs are readable files, not mkstemp's private 0600.
    assert (tmp_path / "alpha.npz").stat().st_mode & 0o044


def test_weights_are_recomputed_not_copied_from_the_project(projects, expected, tmp_path):
    """A project whose stored weights are stale (edited elsewhere) still bakes the right weights."""

    p = Path(shutil.copy(projects["charlie"], tmp_path / "charlie.falloff"))
    con = sqlite3.connect(p)
    n = con.execute("SELECT n_rows, n_cols FROM blended").fetchone()
    con.execute("UPDATE blended SET weights = ?", (np.full(n, 0.5).tobytes(),))
    rows = con.execute("SELECT ord, n_weights FROM deformers").fetchall()
    for o, nw in rows:
        con.execute("UPDATE deformers SET weights = ? WHERE ord = ?", (np.full(nw, 0.25).tobytes(), o))
    con.commit()
    con.close()
    (r,) = bake([p], tmp_path / "out", "npz", runner="serial")
    assert r.status == "baked"
    w, _ = export.read_npz(tmp_path / "out" / "charlie.npz")
    np.testing.assert_allclose(w, expected["charlie"][0], atol=1e-12)


def test_a_corrupt_project_fails_alone(projects, serial, tmp_path):
    ps = _copy(projects, tmp_path / "in")
    good = ps["alpha"].read_bytes()
    (tmp_path / "in" / "truncated.falloff").write_bytes(good[: len(good) // 2])
    (tmp_path / "in" / "garbage.falloff").write_bytes(b"not a database at all" * 100)
    out = tmp_path / "out"
    pats = [str(tmp_path / "in" / "*.falloff"), str(tmp_path / "in" / "missing.falloff")]
    res = bake(pats, out, "gltf,npz", workers=2)
    by = {r.name: r for r in res}
    assert {n: by[n].status for n in NAMES} == dict.fromkeys(NAMES, "baked")
    for bad in ("truncated", "garbage", "missing"):
        assert by[bad].status == "failed"
        assert by[bad].error.startswith("ProjectFileError:")
        assert not list(out.glob(f"{bad}.*"))
    _same_as_serial(out, serial)
    table = summary_table(res)
    assert "4 baked" in table and "3 failed" in table and "truncated.falloff is truncated" in table


def test_resume_after_an_interrupt_redoes_nothing_done(projects, tmp_path):
    ps = _copy(projects, tmp_path / "in")
    out = tmp_path / "out"
    pats = [str(tmp_path / "in" / "*.falloff")]
    with pytest.raises(KeyboardInterrupt):
        bake(pats, out, "npz,maya", runner="serial", on_start=functools.partial(bake_hooks.interrupt_at, "charlie"))
    done = {n: {f: (out / f"{n}.{f}").stat().st_mtime_ns for f in ("npz", "xml")} for n in ("alpha", "bravo")}
    assert not list(out.glob("charlie.*")) and not list(out.glob("delta.*"))
    res = bake(pats, out, "npz,maya", runner="serial")
    assert [r.status for r in res] == ["skipped", "skipped", "baked", "baked"]
    for n, files in done.items():
        for f, mtime in files.items():
            assert (out / f"{n}.{f}").stat().st_mtime_ns == mtime
    assert [r.status for r in bake(pats, out, "npz,maya", runner="serial")] == ["skipped"] * 4
    # A changed project, a deleted output and another format set are redone; nothing else.
    rig = Rig.open(ps["bravo"])
    rig.set_limits("nose", 0.8, 0.0)
    rig.save(ps["bravo"])
    (out / "delta.xml").unlink()
    res = bake(pats, out, "npz,maya", runner="serial")
    assert [r.status for r in res] == ["skipped", "baked", "skipped", "baked"]
    assert export.read_npz(out / "bravo.npz")[0].max() == pytest.approx(0.8)
    res = bake(pats, out, "npz", runner="serial")
    assert [r.status for r in res] == ["baked"] * 4
    assert [r.status for r in bake(pats, out, "npz", runner="serial", force=True)] == ["baked"] * 4


def test_temp_files_of_a_killed_bake_are_cleared(projects, tmp_path):
    old = tmp_path / ".delta.npz.k1ll3d.tmp"
    fresh = tmp_path / ".delta.npz.wr1t1ng.tmp"  # another bake may be writing this one right now
    other = tmp_path / ".notes.txt.x.tmp"
    for p in (old, fresh, other):
        p.write_bytes(b"partial")
    os.utime(old, (0, 0))
    os.utime(other, (0, 0))
    (r,) = bake([projects["delta"]], tmp_path, "npz", runner="serial")
    assert r.status == "baked"
    assert not old.exists() and fresh.exists() and other.exists()


def test_local_processes_match_serial_and_survive_a_dead_worker(projects, serial, tmp_path):
    marker = tmp_path / "killed"
    hook = functools.partial(bake_hooks.die_once, str(marker), "bravo")
    res = bake([str(p) for p in projects.values()], tmp_path / "out", "gltf,npz", workers=2, on_start=hook)
    assert marker.exists()  # the worker really died
    assert [r.status for r in res] == ["baked"] * 4
    _same_as_serial(tmp_path / "out", serial)
    _no_temp_files(tmp_path / "out")


def test_an_item_that_crashes_its_worker_fails_alone(projects, serial, tmp_path):
    hook = functools.partial(bake_hooks.die_always, "bravo")
    names = ("alpha", "bravo", "charlie")
    res = bake([str(projects[n]) for n in names], tmp_path, "gltf,npz", workers=2, on_start=hook)
    assert [r.status for r in res] == ["baked", "failed", "baked"]
    assert "worker process died while baking this item" in res[1].error
    _same_as_serial(tmp_path, serial, names=("alpha", "charlie"))
    assert not list(tmp_path.glob("bravo.*"))


@pytest.mark.parametrize("runner", ["serial", "processes"])
def test_an_error_anywhere_in_an_item_fails_only_that_item(projects, serial, tmp_path, runner):
    hook = functools.partial(bake_hooks.fail_at, "charlie")
    res = bake([str(p) for p in projects.values()], tmp_path, "gltf,npz", runner=runner, workers=2, on_start=hook)
    assert [r.status for r in res] == ["baked", "baked", "failed", "baked"]
    assert res[2].error == "RuntimeError: injected failure in charlie"
    _same_as_serial(tmp_path, serial, names=("alpha", "bravo", "delta"))


# --------------------------------------------------------------------------------- Dask


@pytest.fixture(scope="module")
def cluster():
    import dask
    import distributed  # in the test extra: never skipped

    # One task per worker thread, none queued behind it: a worker that dies takes only the task it
    # was running with it (Dask's default queues a few more, which then count that death too).
    with (
        dask.config.set({"distributed.scheduler.worker-saturation": 1.0}),
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
        ) as c,
        distributed.Client(c) as client,
    ):
        yield c, client


def test_dask_matches_serial(projects, serial, cluster, tmp_path, monkeypatch):
    c, _ = cluster
    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", c.scheduler_address)  # no scheduler argument: the setting
    hook = functools.partial(bake_hooks.note_where, str(out))
    res = bake([str(p) for p in projects.values()], out, "gltf,npz", on_start=hook)
    assert [r.status for r in res] == ["baked"] * 4
    assert all((out / f"{n}.where").read_text().startswith("dask tcp://127.0.0.1:") for n in NAMES)
    _same_as_serial(out, serial)


def test_dask_one_task_per_deformer_for_large_meshes(projects, serial, cluster, tmp_path):
    _, client = cluster
    res = bake([str(p) for p in projects.values()], tmp_path, "gltf,npz", scheduler=client, split_vertices=500)
    by = {r.name: r for r in res}
    assert [by[n].status for n in NAMES] == ["baked"] * 4
    # woody: 694 vertices, 2 deformers -> prepare + 2 + export; spot has one deformer; the grids are small.
    assert by["alpha"].tasks == 4 and by["bravo"].tasks == 1 and by["charlie"].tasks == 1
    _same_as_serial(tmp_path, serial)
    assert not (tmp_path / ".falloff-bake").exists()


def test_dask_worker_killed_mid_batch(projects, serial, cluster, tmp_path):
    _, client = cluster
    ps = {}
    for k in range(2):  # eight items so that both workers are busy when one dies
        ps.update({f"{n}{k}": p for n, p in _copy(projects, tmp_path / f"in{k}").items()})
    marker = tmp_path / "killed"
    hook = functools.partial(bake_hooks.die_once, str(marker), "charlie")
    res = bake([str(tmp_path / "in*" / "*.falloff")], tmp_path / "out", "gltf,npz", scheduler=client, on_start=hook)
    assert marker.exists()
    # A result lost with the dead worker before the client read it is rebuilt by Dask: that rerun
    # finds its outputs current ("skipped"). The item the worker died on is baked by another one.
    assert {r.status for r in res} <= {"baked", "skipped"}
    assert all(r.status == "baked" for r in res if "charlie" in r.name)
    for r in res:
        n = os.path.splitext(os.path.basename(r.project))[0]
        w, _ = export.read_npz(r.outputs[1])
        np.testing.assert_array_equal(w, export.read_npz(serial / f"{n}.npz")[0])
    _no_temp_files(tmp_path / "out")


def test_usd_output_is_a_valid_skinned_stage(projects, tmp_path):
    """Checked by Pixar's USD (usd-core, in the test extra: never skipped)."""
    import pxr  # noqa: F401
    from pxr import Usd, UsdGeom, UsdSkel

    (r,) = bake([projects["charlie"]], tmp_path, "usd", runner="serial")
    stage = Usd.Stage.Open(r.outputs[0])
    root = UsdSkel.Root(stage.GetPrimAtPath("/Rig"))
    cache = UsdSkel.Cache()
    cache.Populate(root, Usd.TraverseInstanceProxies())
    (binding,) = cache.ComputeSkelBindings(root, Usd.TraverseInstanceProxies())
    skel = cache.GetSkelQuery(binding.GetSkeleton())
    assert [str(j) for j in skel.GetJointOrder()] == ["falloff_root", "falloff_root/left", "falloff_root/right"]
    (target,) = binding.GetSkinningTargets()
    assert target.HasJointInfluences() and target.GetNumInfluencesPerComponent() == 4
    pts = UsdGeom.Mesh(target.GetPrim()).GetPointsAttr().Get()
    assert len(pts) == 441
    assert target.ComputeSkinnedPoints(skel.ComputeSkinningTransforms(Usd.TimeCode.Default()), pts, 0)


def test_dask_an_item_that_keeps_killing_workers_fails_alone(projects, serial, cluster, tmp_path):
    """Dask gives up on a task after its workers died ``allowed-failures`` times (KilledWorker)."""
    _, client = cluster
    hook = functools.partial(bake_hooks.die_always, "bravo")
    res = bake([str(projects[n]) for n in ("bravo", "delta")], tmp_path, "gltf,npz", scheduler=client, on_start=hook)
    assert res[0].status == "failed" and res[0].error.startswith("KilledWorker:")
    assert res[1].status in ("baked", "skipped")  # "skipped": its result died with a worker and was rebuilt
    _same_as_serial(tmp_path, serial, names=("delta",))
    client.wait_for_workers(2, timeout=60)  # the nannies have brought both workers back
