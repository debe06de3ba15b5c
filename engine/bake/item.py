"""Baking one item where this code runs (a worker process, a Dask task, or here): open, prepare
(transfer to the target mesh, fresh weights), weigh and export; or, for a large mesh, stage it
for one task per deformer and finish it from their weights."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import os
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .._files import atomic_write, temp_files
from ..deformer import Deformer
from ..errors import ExportError, FalloffError
from ..mesh import Mesh
from ..record import DeformerRecord, RigRecord
from ..rig import Rig
from ..transfer import transfer_rig
from .batch import STAGING, BakeItem
from .manifest import content_key, current_outputs, file_digest, read_manifest, write_manifest
from .report import BakeResult, failed_result, since

STALE_TEMP_SECONDS = 3600.0


def _remove_stale_temps(item: BakeItem) -> None:
    """Temporary files of this item's outputs left by a killed bake (older than an hour, so a
    concurrent bake's file being written is never touched)."""
    now = time.time()
    for path in [*(item.output(f) for f in item.formats), item.manifest]:
        for tmp in temp_files(path):
            with contextlib.suppress(OSError):
                if now - os.path.getmtime(tmp) > STALE_TEMP_SECONDS:
                    os.unlink(tmp)


def write_outputs(item: BakeItem, rig: Rig, stages: dict[str, float] | None = None) -> list[str]:
    """Write the item's formats from a weighed rig (each atomically); returns their paths, timing each in ``stages``."""
    os.makedirs(item.out_dir, exist_ok=True)
    _remove_stale_temps(item)
    files = []
    for fmt in item.formats:
        t = time.perf_counter()
        path = item.output(fmt)
        if fmt == "gltf":
            rig.export_gltf(path)
        elif fmt in ("npz", "maya", "json"):
            rig.export_weights(path, fmt)
        else:
            rig.export_usd(path)
        files.append(path)
        if stages is not None:
            stages[fmt] = since(t)
    return files


def _open(item: BakeItem) -> tuple[Rig, str]:
    """The saved rig and the item's content key (cheap: no transfer, no weights)."""
    saved = Rig.open(item.project)
    digest = file_digest(item.target_mesh) if item.target_mesh is not None else None
    return saved, content_key(saved, item.formats, digest)


def _prepare(item: BakeItem, saved: Rig, stages: dict[str, float]) -> Rig:
    """The rig to bake: on the target mesh when there is one, and fresh (nothing seeded from the
    file), so that every weight is recomputed from the regions."""
    source = saved
    if item.target_mesh is not None and saved.is_parametric:
        raise FalloffError(
            f"{item.project} is weighed on the control points of a {type(saved.model).__name__}; "
            "a target mesh applies to mesh projects only: bake it without --target-mesh"
        )
    if item.target_mesh is not None:
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a dense scan's few zero-area faces are fine here
            dense = Mesh.load(item.target_mesh)
        stages["load target"] = since(t)
        t = time.perf_counter()
        source = transfer_rig(saved, dense)
        stages["transfer"] = since(t)
    record = source.to_record(weights=False)
    fresh = tuple(dataclasses.replace(r, deformer=r.deformer.copy()) for r in record.deformers)
    return Rig.from_record(dataclasses.replace(record, deformers=fresh))


def bake_item(
    item: BakeItem | dict[str, Any],
    on_start: Callable[[str], Any] | None = None,
    split_vertices: int | None = None,
) -> dict[str, Any]:
    """Bake one item where this function runs (a worker process, a Dask task, or here).

    Parameters
    ----------
    item : BakeItem or its ``to_dict()``
    on_start : callable, optional
        Called with the project path before anything else (instrumentation; fault injection in
        the tests). Runs in the worker.
    split_vertices : int, optional
        When the mesh has at least this many vertices and more than one deformer, nothing is
        computed: the prepared rig is staged (``.falloff-bake/`` in the output folder) and the
        result has status ``"split"`` so the caller can run :func:`weigh_deformers` per deformer
        (or group of deformers, :func:`deformer_groups`) and :func:`finish_split`.

    Returns
    -------
    dict
        :meth:`BakeResult.to_dict` (plain data), or for ``"split"`` also ``staging``.
        Exceptions in the item are caught and returned as a failed result; only
        ``KeyboardInterrupt`` and ``SystemExit`` propagate.
    """
    it = item if isinstance(item, BakeItem) else BakeItem.from_dict(item)
    t0 = time.perf_counter()
    try:
        if on_start is not None:
            on_start(it.project)
        stages: dict[str, float] = {}
        saved, key = _open(it)
        stages["open"] = since(t0)
        if not it.force:
            files = current_outputs(it, key)
            if files is not None:  # checked before any transfer or weight: a resume costs little
                nv = (read_manifest(it) or {}).get("n_vertices")
                return BakeResult(
                    it.project, it.name, "skipped", files, seconds=since(t0), key=key,
                    n_vertices=nv if isinstance(nv, int) else None, n_deformers=len(saved),
                ).to_dict()  # fmt: skip
        rig = _prepare(it, saved, stages)
        base = {"n_vertices": rig.mesh.n_vertices, "n_deformers": len(rig), "key": key, "stages": stages}
        split = split_vertices is not None and rig.mesh.n_vertices >= split_vertices and len(rig) > 1
        if split and not rig.is_parametric:  # a control net is small: one task weighs it
            t = time.perf_counter()
            staging = _stage(it, rig, key)
            stages["stage"] = since(t)
            res = BakeResult(it.project, it.name, "split", seconds=since(t0), **base).to_dict()
            return {**res, "staging": staging}
        t = time.perf_counter()
        rig.weights()
        stages["weights"] = since(t)
        files = write_outputs(it, rig, stages)
        t = time.perf_counter()
        write_manifest(it, key, rig, since(t0))
        stages["manifest"] = since(t)
        return BakeResult(it.project, it.name, "baked", files, seconds=since(t0), **base).to_dict()
    except Exception as exc:  # one item's failure never stops the batch
        return failed_result(it, exc, t0).to_dict()


def _stage(item: BakeItem, rig: Rig, key: str) -> str:
    """Write the prepared rig as plain arrays + JSON (no pickle) for the per-deformer tasks."""
    folder = os.path.join(item.out_dir, STAGING)
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f"{item.name}-{key[:16]}.npz")
    spec = {
        "blend": rig.blend,
        "mesh_name": rig.mesh.name,
        "deformers": [d.to_dict() for d in rig.deformers],
        "colors": rig.colors,
        "hidden": rig.hidden,
        "locked": rig.locked,
    }
    buf = io.BytesIO()
    np.savez(buf, vertices=rig.mesh.vertices, faces=rig.mesh.faces, spec=np.array(json.dumps(spec)))
    atomic_write(path, buf.getvalue(), ExportError)
    return path


def _load_stage(path: str) -> Rig:
    with np.load(path, allow_pickle=False) as z:
        vertices, faces, spec = z["vertices"], z["faces"], json.loads(str(z["spec"]))
    rows = zip(spec["deformers"], spec["colors"], spec["hidden"], spec["locked"], strict=True)
    deformers = tuple(DeformerRecord(Deformer.from_dict(d), c, h, lk) for d, c, h, lk in rows)
    return Rig.from_record(RigRecord(Mesh(vertices, faces, name=spec["mesh_name"]), spec["blend"], deformers))


def weigh_deformers(staging: str, indices: Sequence[int]) -> np.ndarray:
    """Some deformers' weights on a staged rig: (n_vertices, len(indices)) float64 (a Dask task)."""
    rig = _load_stage(staging)
    return np.stack([rig.deformer_weights(int(j)) for j in indices], axis=1)


def deformer_groups(n_deformers: int, n_workers: int) -> list[list[int]]:
    """Deformer indices split into ``min(n_deformers, n_workers)`` tasks, round robin.

    One task per deformer when the cluster has a worker for each; fewer, larger tasks otherwise,
    since every task rebuilds the mesh's graph and fronts' work arrays before it starts.
    """
    g = max(1, min(n_deformers, n_workers))
    return [list(range(j, n_deformers, g)) for j in range(g)]


def finish_split(
    item: dict[str, Any],
    staging: str,
    key: str,
    prepared: dict[str, Any],
    groups: list[list[int]],
    *blocks: np.ndarray,
) -> dict[str, Any]:
    """Install the weights computed by :func:`weigh_deformers`, write the exports and the manifest (a Dask task)."""
    it = BakeItem.from_dict(item)
    t0 = time.perf_counter()
    t0_seconds = float(prepared["seconds"])
    stages = dict(prepared.get("stages") or {})
    try:
        rig = _load_stage(staging)
        n = rig.mesh.n_vertices
        cols: dict[int, np.ndarray] = {}
        for idx, block in zip(groups, blocks, strict=True):
            b = np.asarray(block, dtype=np.float64)
            if b.shape != (n, len(idx)):
                raise FalloffError(f"a weight block has shape {b.shape}, expected {(n, len(idx))}")
            cols.update({j: b[:, c] for c, j in enumerate(idx)})
        if sorted(cols) != list(range(len(rig))):
            raise FalloffError(f"weights for deformers {sorted(cols)} but the rig has {len(rig)}")
        for j, d in enumerate(rig.deformers):
            rig.cache_weights(d, cols[j])
        files = write_outputs(it, rig, stages)
        write_manifest(it, key, rig, t0_seconds + since(t0))
        with contextlib.suppress(OSError):
            os.unlink(staging)
        with contextlib.suppress(OSError):
            os.rmdir(os.path.dirname(staging))  # only when empty: other items may still be staged
        return BakeResult(
            it.project,
            it.name,
            "baked",
            files,
            seconds=t0_seconds + since(t0),
            key=key,
            n_vertices=n,
            n_deformers=len(rig),
            tasks=len(groups) + 2,
            stages=stages,
        ).to_dict()
    except Exception as exc:
        return failed_result(it, exc, t0).to_dict()
