"""Resume: the content key that says an item's outputs are current, and the manifest that records it."""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._files import atomic_write, open_regular, package_version, read_regular
from ..errors import ExportError, FalloffError, MeshFileError, clip
from ..rig import Rig
from .batch import BAKE_VERSION, BakeItem


def _mesh_digest(h: Any, vertices: np.ndarray, faces: np.ndarray) -> None:
    for arr, dt in ((vertices, "<f8"), (faces, "<i8")):
        a = np.ascontiguousarray(arr, dtype=np.dtype(dt))
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())


def file_digest(path: str) -> str:
    """SHA-256 of a (target mesh) file's bytes, read in chunks; ``MeshFileError`` if unreadable."""
    h = hashlib.sha256()
    with open_regular(path, "mesh file", MeshFileError) as f:  # a FIFO fails here, never blocks
        try:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        except OSError as exc:
            raise MeshFileError(f"cannot read the target mesh {clip(path)}: {exc.strerror}") from None
    return h.hexdigest()


def content_key(rig: Rig, formats: Sequence[str], target_digest: str | None = None) -> str:
    """The content hash that decides whether an item must be baked again.

    Covers the mesh arrays, the blend mode, each deformer's name, lock and fingerprint (regions,
    metric, warp, limits, corrections, control position), the target mesh's content digest and
    the formats, plus :data:`BAKE_VERSION` and the installed falloff version (a new release
    may compute other weights, so its first bake redoes everything).
    """
    h = hashlib.sha256()
    h.update(f"falloff-bake-{BAKE_VERSION}|{package_version()}|{rig.blend}|".encode())
    if rig.is_parametric:  # degree, knots and rational weights change the surface metric too
        h.update(json.dumps(rig.model.to_dict(), sort_keys=True).encode())
    else:
        _mesh_digest(h, rig.mesh.vertices, rig.mesh.faces)
    for d, locked in zip(rig.deformers, rig.locked, strict=True):
        h.update(json.dumps([d.name, bool(locked), d.fingerprint()]).encode())
    h.update(json.dumps([sorted(formats), target_digest]).encode())
    return h.hexdigest()


_MAX_MANIFEST = 1 << 26  # bytes


def read_manifest(item: BakeItem) -> dict[str, Any] | None:
    """The item's manifest, or None when missing or damaged in any way (the item is then redone)."""
    try:
        data = read_regular(item.manifest, "manifest", FalloffError, _MAX_MANIFEST)
        m = json.loads(data.decode("utf-8"))
    except (FalloffError, OSError, ValueError, RecursionError):  # '[' * 100000 nests too deep
        return None
    return m if isinstance(m, dict) else None


def current_outputs(item: BakeItem, key: str) -> list[str] | None:
    """The outputs if the manifest says they are current for ``key`` and they are all there."""
    m = read_manifest(item)
    if not m or m.get("key") != key or not isinstance(m.get("outputs"), dict):
        return None
    files = []
    for fmt in item.formats:
        entry = m["outputs"].get(fmt)
        path = item.output(fmt)
        if not isinstance(entry, dict) or entry.get("file") != os.path.basename(path):
            return None
        try:
            if os.path.getsize(path) != entry.get("size"):
                return None
        except OSError:
            return None
        files.append(path)
    return files


def write_manifest(item: BakeItem, key: str, rig: Rig, seconds: float) -> None:
    """Record ``key`` and each output's size and digest, last, so an interrupted item has no current manifest."""
    outputs = {}
    for fmt in item.formats:
        path = item.output(fmt)
        outputs[fmt] = {"file": os.path.basename(path), "size": os.path.getsize(path), "sha256": file_digest(path)}
    doc = {
        "format": "falloff-bake-manifest",
        "version": BAKE_VERSION,
        "key": key,
        "project": item.project,
        "target_mesh": item.target_mesh,
        "n_vertices": rig.mesh.n_vertices,
        "deformers": rig.names,
        "blend": rig.blend,
        "outputs": outputs,
        "seconds": round(seconds, 4),
        "baked_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    os.makedirs(os.path.dirname(item.manifest), exist_ok=True)
    atomic_write(item.manifest, (json.dumps(doc, indent=1) + "\n").encode(), ExportError)
