"""The bake: recompute and export the weights of many project files, resumably, in parallel.

One **item** is one project file (``.falloff``, see :mod:`falloff.engine.store`), optionally with
a dense **target mesh** its regions are transferred to (:mod:`falloff.engine.transfer`). Baking an
item opens the project, recomputes every deformer's weights and the blend from the regions (the
weights stored in the project are not trusted), and writes the chosen exports into the output
folder as ``NAME.glb`` (glTF skin), ``NAME.npz``, ``NAME.xml`` (Maya deformerWeights),
``NAME.json`` and ``NAME.usda`` (UsdSkel), then a manifest ``.falloff-manifests/NAME.bake.json``
(a folder of its own, so no output name can be a manifest's).

Resume
    The manifest holds the item's **content key**: a SHA-256 of the mesh arrays, the blend mode,
    each deformer's name, lock and :meth:`~falloff.engine.Deformer.fingerprint`, the target
    mesh file's bytes, the formats and the falloff version. A rerun skips an item whose key
    matches its manifest and whose outputs are all present at the recorded sizes, before any
    transfer or weight is computed; anything else is redone. The manifest is written last, so
    an interrupted item has none (or a stale one) and is redone. ``force=True`` redoes all.
Atomic outputs
    Every file is written to a temporary file in the output folder and moved into place with
    ``os.replace``: a reader never sees half a file, and a killed bake leaves the old one (and a
    temporary file, which the item's next bake removes once it is an hour old).
Failures
    An item that fails (unreadable project, broken mesh, an export refusing the data) is
    reported with its error and the batch goes on; :func:`bake` returns every item's result.
Where it runs
    ``mode="serial"`` in this process; ``"processes"`` (the default) in local worker processes
    (``concurrent.futures.ProcessPoolExecutor``, nothing to start); ``"dask"`` on a Dask
    distributed scheduler (``scheduler="tcp://host:8786"``, or a ``distributed.Client``). Dask
    gets one task per project, holding paths and plain data only, and reschedules the tasks of
    a worker that dies; a project whose mesh has at least ``split_vertices`` vertices gets one
    task per deformer (plus one to prepare and one to export; deformers share tasks when the
    cluster has fewer workers than deformers), so one huge asset spreads over the cluster. The
    workers read and write the paths they are given, so they need the same file system (a
    shared volume) as the machine that starts the bake. A task whose workers keep dying (an item
    that crashes its process) ends as ``KilledWorker`` after Dask's ``allowed-failures`` and
    fails alone; a scheduler with ``distributed.scheduler.worker-saturation: 1.0`` keeps tasks
    queued on that worker from sharing the blame. Dask is imported only in that mode.

>>> from falloff.engine.bake import bake
>>> results = bake(["assets/*.falloff"], "baked/", formats=("gltf", "npz", "maya"))
>>> [r.status for r in results]      # "baked", "skipped" or "failed"
"""

from __future__ import annotations

import contextlib
import dataclasses
import glob
import hashlib
import io
import json
import multiprocessing
import os
import socket
import ssl
import struct
import sys
import time
import unicodedata
import uuid
import warnings
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as futures_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field
from typing import Any, TextIO

import numpy as np

from ._files import atomic_write, glob_files, open_regular, package_version, read_regular, temp_files
from .deformer import Deformer
from .errors import MAX_MESSAGE, ExportError, FalloffError, MeshFileError, clip, qclip
from .mesh import Mesh
from .record import DeformerRecord, RigRecord
from .rig import Rig
from .transfer import transfer_rig

__all__ = [
    "BAKE_VERSION",
    "EXTENSIONS",
    "FORMATS",
    "BakeItem",
    "BakeResult",
    "Progress",
    "bake",
    "bake_item",
    "check_scheduler_address",
    "content_key",
    "deformer_groups",
    "expand_projects",
    "finish_split",
    "parse_formats",
    "plan",
    "probe_scheduler",
    "summary_table",
    "weigh_deformers",
]

BAKE_VERSION = 1
EXTENSIONS = {"gltf": ".glb", "npz": ".npz", "maya": ".xml", "json": ".json", "usd": ".usda"}
FORMATS = tuple(EXTENSIONS)
MANIFEST = ".bake.json"
#: Folder of the manifests inside the output folder: a namespace of their own, so that no output
#: (``a.bake.falloff`` gives ``a.bake.json``) can be another item's manifest.
MANIFESTS = ".falloff-manifests"
STAGING = ".falloff-bake"
DEFAULT_SPLIT_VERTICES = 500_000
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
DEFAULT_SCHEDULER_PORT = 8786
CONNECT_TIMEOUT = 10.0  # seconds for a scheduler to answer (Dask's own client may wait forever)


# ---------------------------------------------------------------------------------- items


@dataclass(frozen=True)
class BakeItem:
    """One project to bake. Plain data (strings), so it travels to any worker as it is.

    Attributes
    ----------
    project : str
        Path of the project file.
    out_dir : str
        Output folder.
    name : str
        Stem of the output files (the project's stem, made unique within a batch).
    formats : tuple of str
        Among :data:`FORMATS`.
    target_mesh : str or None
        Dense mesh file to transfer the regions to, or None to bake on the project's own mesh.
    force : bool
        Bake even if the manifest says the outputs are current.
    """

    project: str
    out_dir: str
    name: str
    formats: tuple[str, ...]
    target_mesh: str | None = None
    force: bool = False

    def to_dict(self) -> dict[str, Any]:
        """This item as plain data (JSON- and Dask-friendly; ``formats`` as a list)."""
        return {**asdict(self), "formats": list(self.formats)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> BakeItem:
        """Rebuild an item from :meth:`to_dict` output."""
        return cls(**{**d, "formats": tuple(d["formats"])})

    def output(self, fmt: str) -> str:
        """Path of the output file for ``fmt``."""
        return os.path.join(self.out_dir, self.name + EXTENSIONS[fmt])

    @property
    def manifest(self) -> str:
        """Path of this item's manifest, ``OUT/.falloff-manifests/NAME.bake.json``."""
        return os.path.join(self.out_dir, MANIFESTS, self.name + MANIFEST)


@dataclass
class BakeResult:
    """What happened to one item.

    Attributes
    ----------
    project, name : str
    status : {"baked", "skipped", "failed"}
    outputs : list of str
        Files written (or found current, when skipped).
    error : str or None
        ``"ErrorType: message"`` for a failed item.
    seconds : float
        Time spent on the item (by the worker that finished it).
    key : str or None
        The item's content key.
    n_vertices, n_deformers : int or None
        Of the baked mesh (the target mesh, with a transfer).
    tasks : int
        Number of tasks the item ran as (more than 1 when split per deformer).
    stages : dict of str to float
        Seconds per stage: ``open`` (read the project, hash the inputs), ``load target``,
        ``transfer``, ``weights``, one per format (``gltf``, ``npz``, ...), ``manifest``.
    """

    project: str
    name: str
    status: str
    outputs: list[str] = field(default_factory=list)
    error: str | None = None
    seconds: float = 0.0
    key: str | None = None
    n_vertices: int | None = None
    n_deformers: int | None = None
    tasks: int = 1
    stages: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """This result as plain data (what a worker process or Dask task returns)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> BakeResult:
        """Rebuild a result from :meth:`to_dict` output."""
        return cls(**d)

    @property
    def ok(self) -> bool:
        """True unless the item failed (baked or skipped as current)."""
        return self.status != "failed"


def parse_formats(formats: str | Iterable[str]) -> tuple[str, ...]:
    """``"gltf,npz,maya"`` or an iterable of names -> validated tuple (order kept, no repeats)."""
    parts = formats.split(",") if isinstance(formats, str) else list(formats)
    out: list[str] = []
    for p in parts:
        f = str(p).strip().lower()
        f = {"glb": "gltf", "xml": "maya", "usda": "usd"}.get(f, f)
        if not f:
            continue
        if f not in EXTENSIONS:
            raise FalloffError(f"unknown bake format {p!r}; use some of {', '.join(FORMATS)}")
        if f not in out:
            out.append(f)
    if not out:
        raise FalloffError(f"no bake format given; use some of {', '.join(FORMATS)}")
    return tuple(out)


def expand_projects(patterns: Iterable[str | os.PathLike[str]]) -> tuple[list[str], list[str]]:
    """Expand paths and globs (``**`` recurses) in order, each project file once.

    A path that exists is taken literally, even if it looks like a glob (``shot[v2].falloff``);
    anything else with ``*``, ``?`` or ``[`` is a glob. Globs follow symlinked folders but never
    enter one real folder twice, so a symlink loop neither repeats a project nor runs on; two
    paths to one file (a link, a repeated pattern) give one item.

    Returns
    -------
    paths : list of str
        Existing files matched by a glob, and every literal path (existing or not, so a missing
        one is reported as a failed item rather than dropped).
    unmatched : list of str
        Glob patterns that matched nothing.
    """
    paths: list[str] = []
    unmatched: list[str] = []
    seen: set[str] = set()
    for pat in patterns:
        s = os.fspath(pat)
        if os.path.lexists(s) or not glob.has_magic(s):
            hits = [s]
        else:
            hits = glob_files(s)
            if not hits:
                unmatched.append(s)
        for h in hits:
            a = os.path.abspath(h)
            real = os.path.realpath(a)
            if real not in seen:
                seen.add(real)
                paths.append(a)
    return paths, unmatched


def _name_key(name: str) -> str:
    """Names that one file system may take for the same file (case, Unicode normal form) share a key."""
    return unicodedata.normalize("NFC", name).casefold()


def plan(
    projects: Sequence[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    formats: str | Iterable[str] = ("gltf", "npz", "maya"),
    *,
    target_mesh: str | os.PathLike[str] | None = None,
    force: bool = False,
) -> list[BakeItem]:
    """Items for already-expanded project paths.

    Output names are the project stems; stems shared by several projects (ignoring case and
    Unicode normal form, as macOS and Windows file systems do) get a short hash of the project's
    full path appended, so no two items write the same files. Manifests live in their own folder
    (:data:`MANIFESTS`), so no output can be another item's manifest.
    ``target_mesh`` may hold ``{stem}``: it is filled in per project
    (``"dense/{stem}.obj"``); otherwise every project transfers to the same mesh.
    """
    fmts = parse_formats(formats)
    out = os.path.abspath(os.fspath(out_dir))
    paths = [os.path.abspath(os.fspath(p)) for p in projects]
    stems = [os.path.splitext(os.path.basename(p))[0] or "project" for p in paths]
    shared = Counter(_name_key(s) for s in stems)
    taken: set[str] = set()
    items = []
    for p, stem in zip(paths, stems, strict=True):
        name = stem
        if shared[_name_key(stem)] > 1:
            name = f"{stem}-{hashlib.sha1(p.encode('utf-8', 'surrogateescape')).hexdigest()[:8]}"
        k = 0
        while _name_key(name) in taken:  # a stem that happens to equal another's hashed name
            k += 1
            name = f"{stem}-{hashlib.sha1(f'{p}|{k}'.encode('utf-8', 'surrogateescape')).hexdigest()[:8]}"
        taken.add(_name_key(name))
        tm = None
        if target_mesh is not None:
            tm = os.fspath(target_mesh)
            if "{stem}" in tm:
                tm = tm.replace("{stem}", stem)
            tm = os.path.abspath(tm)
        items.append(BakeItem(p, out, name, fmts, tm, bool(force)))
    return items


# ------------------------------------------------------------------------------ hashing


def _mesh_digest(h: Any, vertices: np.ndarray, faces: np.ndarray) -> None:
    for arr, dt in ((vertices, "<f8"), (faces, "<i8")):
        a = np.ascontiguousarray(arr, dtype=np.dtype(dt))
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())


def _file_digest(path: str) -> str:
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


# ----------------------------------------------------------------------------- outputs


_MAX_MANIFEST = 1 << 26  # bytes


def _read_manifest(item: BakeItem) -> dict[str, Any] | None:
    """The item's manifest, or None when missing or damaged in any way (the item is then redone)."""
    try:
        data = read_regular(item.manifest, "manifest", FalloffError, _MAX_MANIFEST)
        m = json.loads(data.decode("utf-8"))
    except (FalloffError, OSError, ValueError, RecursionError):  # '[' * 100000 nests too deep
        return None
    return m if isinstance(m, dict) else None


def _current(item: BakeItem, key: str) -> list[str] | None:
    """The outputs if the manifest says they are current for ``key`` and they are all there."""
    m = _read_manifest(item)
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


def _write_manifest(item: BakeItem, key: str, rig: Rig, seconds: float) -> None:
    outputs = {}
    for fmt in item.formats:
        path = item.output(fmt)
        outputs[fmt] = {"file": os.path.basename(path), "size": os.path.getsize(path), "sha256": _file_digest(path)}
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


def _write_outputs(item: BakeItem, rig: Rig, stages: dict[str, float] | None = None) -> list[str]:
    os.makedirs(item.out_dir, exist_ok=True)
    _remove_stale_temps(item)
    files = []
    for fmt in item.formats:
        t = time.perf_counter()
        path = item.output(fmt)
        if fmt == "gltf":
            rig.export_gltf(path)
        elif fmt == "npz":
            rig.export_npz(path)
        elif fmt == "maya":
            rig.export_maya(path)
        elif fmt == "json":
            rig.export_json(path)
        else:
            rig.export_usd(path)
        files.append(path)
        if stages is not None:
            stages[fmt] = _since(t)
    return files


# ------------------------------------------------------------------------------- baking


def _open(item: BakeItem) -> tuple[Rig, str]:
    """The saved rig and the item's content key (cheap: no transfer, no weights)."""
    saved = Rig.open(item.project)
    digest = _file_digest(item.target_mesh) if item.target_mesh is not None else None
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
        stages["load target"] = _since(t)
        t = time.perf_counter()
        source = transfer_rig(saved, dense)
        stages["transfer"] = _since(t)
    record = source.to_record(weights=False)
    fresh = tuple(dataclasses.replace(r, deformer=r.deformer.copy()) for r in record.deformers)
    return Rig.from_record(dataclasses.replace(record, deformers=fresh))


def _failed(item: BakeItem, exc: BaseException, t0: float) -> BakeResult:
    try:
        msg = str(exc) or repr(exc)
    except Exception:  # an exception whose message cannot be made
        msg = "(no message)"
    msg = clip(msg, MAX_MESSAGE)  # a 50 MB value quoted in a message must not reach the summary
    return BakeResult(item.project, item.name, "failed", error=f"{type(exc).__name__}: {msg}", seconds=_since(t0))


def _since(t0: float) -> float:
    return time.perf_counter() - t0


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
        stages["open"] = _since(t0)
        if not it.force:
            files = _current(it, key)
            if files is not None:  # checked before any transfer or weight: a resume costs little
                nv = (_read_manifest(it) or {}).get("n_vertices")
                return BakeResult(
                    it.project, it.name, "skipped", files, seconds=_since(t0), key=key,
                    n_vertices=nv if isinstance(nv, int) else None, n_deformers=len(saved),
                ).to_dict()  # fmt: skip
        rig = _prepare(it, saved, stages)
        base = {"n_vertices": rig.mesh.n_vertices, "n_deformers": len(rig), "key": key, "stages": stages}
        split = split_vertices is not None and rig.mesh.n_vertices >= split_vertices and len(rig) > 1
        if split and not rig.is_parametric:  # a control net is small: one task weighs it
            t = time.perf_counter()
            staging = _stage(it, rig, key)
            stages["stage"] = _since(t)
            res = BakeResult(it.project, it.name, "split", seconds=_since(t0), **base).to_dict()
            return {**res, "staging": staging}
        t = time.perf_counter()
        rig.weights()
        stages["weights"] = _since(t)
        files = _write_outputs(it, rig, stages)
        t = time.perf_counter()
        _write_manifest(it, key, rig, _since(t0))
        stages["manifest"] = _since(t)
        return BakeResult(it.project, it.name, "baked", files, seconds=_since(t0), **base).to_dict()
    except Exception as exc:  # one item's failure never stops the batch
        return _failed(it, exc, t0).to_dict()


# ----------------------------------------------------------------- per-deformer (large meshes)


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
        files = _write_outputs(it, rig, stages)
        _write_manifest(it, key, rig, t0_seconds + _since(t0))
        with contextlib.suppress(OSError):
            os.unlink(staging)
        with contextlib.suppress(OSError):
            os.rmdir(os.path.dirname(staging))  # only when empty: other items may still be staged
        return BakeResult(
            it.project,
            it.name,
            "baked",
            files,
            seconds=t0_seconds + _since(t0),
            key=key,
            n_vertices=n,
            n_deformers=len(rig),
            tasks=len(groups) + 2,
            stages=stages,
        ).to_dict()
    except Exception as exc:
        return _failed(it, exc, t0).to_dict()


# ----------------------------------------------------------------------------- progress


class Progress:
    """A one-line progress bar on stderr: done, failed and remaining items, and elapsed time.

    On a terminal the line is redrawn in place; otherwise (a log file, CI) one line is printed
    per finished item. ``enabled=False`` prints nothing.
    """

    def __init__(self, total: int, *, stream: TextIO | None = None, enabled: bool = True, width: int = 24) -> None:
        self.total = total
        self.done = 0
        self.failed = 0
        self.skipped = 0
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.width = width
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._drawn = False

    @property
    def remaining(self) -> int:
        """Items neither finished nor failed yet."""
        return self.total - self.done - self.failed

    def line(self) -> str:
        """The one-line bar: finished/total, done, current, failed, remaining, elapsed seconds."""
        finished = self.done + self.failed
        fill = int(round(self.width * finished / self.total)) if self.total else self.width
        bar = "#" * fill + "-" * (self.width - fill)
        skipped = f" ({self.skipped} current)" if self.skipped else ""
        return (
            f"bake [{bar}] {finished}/{self.total}  done {self.done}{skipped}  failed {self.failed}  "
            f"remaining {self.remaining}  {time.perf_counter() - self.t0:.1f}s"
        )

    def start(self) -> None:
        """Draw the empty bar (on a terminal only)."""
        if self.enabled and self.tty:
            self._write("\r" + self.line())

    def update(self, result: BakeResult) -> None:
        """Count one finished item and redraw (a terminal) or print one line per item (a log)."""
        if result.status == "failed":
            self.failed += 1
        else:
            self.done += 1
            self.skipped += result.status == "skipped"
        if not self.enabled:
            return
        if self.tty:
            self._write("\r\x1b[2K" + self.line())
        else:
            self._write(f"{self.line()}  {result.status}: {result.name}\n")

    def close(self) -> None:
        """End the bar's line on a terminal."""
        if self.enabled and self.tty and self._drawn:
            self._write("\n")

    def _write(self, s: str) -> None:
        self._drawn = True
        self.stream.write(s)
        self.stream.flush()


# ------------------------------------------------------------------------------ the batch


def bake(
    projects: Iterable[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    formats: str | Iterable[str] = ("gltf", "npz", "maya"),
    *,
    target_mesh: str | os.PathLike[str] | None = None,
    force: bool = False,
    mode: str | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    split_vertices: int | None = DEFAULT_SPLIT_VERTICES,
    progress: bool | Progress = False,
    on_start: Callable[[str], Any] | None = None,
    connect_timeout: float = CONNECT_TIMEOUT,
) -> list[BakeResult]:
    """Bake every project (paths or globs) into ``out_dir``; returns one result per item, in order.

    Parameters
    ----------
    projects : iterable of path or glob
        A glob that matches nothing, or a missing file, becomes a failed item.
    out_dir : path
        Created if missing.
    formats : str or iterable of str
        Among ``gltf`` (.glb), ``npz``, ``maya`` (.xml), ``json``, ``usd`` (.usda).
    target_mesh : path, optional
        Dense mesh the regions are transferred to (may contain ``{stem}``; see :func:`plan`).
    force : bool
        Bake every item even if its outputs are current.
    mode : {"serial", "processes", "dask"}, optional
        Default: ``"dask"`` when a scheduler is given (or ``DASK_SCHEDULER_ADDRESS`` is set),
        else ``"processes"`` (``"serial"`` for a single item or ``workers=1``).
    workers : int, optional
        Local worker processes (default: the CPU count, at most one per item).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (``"tcp://10.0.0.5:8786"``) or a connected client.
    split_vertices : int or None
        With Dask: meshes with at least this many vertices get one task per deformer.
    progress : bool or Progress
        Show a progress bar on stderr.
    on_start : callable, optional
        See :func:`bake_item`; must be picklable for the parallel modes.
    connect_timeout : float
        Seconds a Dask scheduler has to answer (:func:`probe_scheduler`) before the bake fails.

    Returns
    -------
    list of BakeResult
    """
    paths, unmatched = expand_projects(projects)
    items = plan(paths, out_dir, formats, target_mesh=target_mesh, force=force)
    os.makedirs(items[0].out_dir if items else os.fspath(out_dir), exist_ok=True)
    if scheduler is None and mode in (None, "dask"):
        scheduler = os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    if mode is None:
        if scheduler is not None:
            mode = "dask"
        elif len(items) <= 1 or workers == 1:
            mode = "serial"
        else:
            mode = "processes"
    if mode not in ("serial", "processes", "dask"):
        raise FalloffError(f"unknown bake mode {mode!r}; use 'serial', 'processes' or 'dask'")
    if mode == "dask" and scheduler is None:
        raise FalloffError("mode='dask' needs a scheduler address (or set DASK_SCHEDULER_ADDRESS)")
    if mode == "dask" and not hasattr(scheduler, "submit"):
        scheduler = check_scheduler_address(scheduler)  # a usage error, before anything is baked
    total = len(items) + len(unmatched)
    bar = progress if isinstance(progress, Progress) else Progress(total, enabled=bool(progress))
    bar.total = total
    results: dict[int, BakeResult] = {}
    extra = [BakeResult(p, p, "failed", error=f"FalloffError: no project file matches {p!r}") for p in unmatched]

    def record(i: int, r: BakeResult) -> None:
        results[i] = r
        bar.update(r)

    clobbers = _overwrites_inputs(items)
    good = [i for i in range(len(items)) if i not in clobbers]
    todo = [items[i] for i in good]

    def record_todo(j: int, r: BakeResult) -> None:
        record(good[j], r)

    bar.start()
    try:
        for r in extra:
            bar.update(r)
        for i, why in clobbers.items():
            record(i, BakeResult(items[i].project, items[i].name, "failed", error=f"FalloffError: {why}"))
        if not todo:
            pass
        elif mode == "serial":
            for j, it in enumerate(todo):
                record_todo(j, BakeResult.from_dict(bake_item(it, on_start)))
        elif mode == "processes":
            _run_processes(todo, workers, on_start, record_todo)
        else:
            _run_dask(todo, scheduler, split_vertices, on_start, record_todo, connect_timeout)
    finally:
        bar.close()
    return [results[i] for i in range(len(items))] + extra


def _overwrites_inputs(items: Sequence[BakeItem]) -> dict[int, str]:
    """Items one of whose outputs (or manifest) is a project or target mesh of the batch, and why.

    No output may replace an input: such an item is not baked at all (it fails, saying which).
    """
    inputs: dict[str, str] = {}
    for it in items:
        for path in (it.project, it.target_mesh):
            if path is not None:
                inputs[os.path.realpath(path)] = path
    out = {}
    for i, it in enumerate(items):
        for path in [*(it.output(f) for f in it.formats), it.manifest]:
            hit = inputs.get(os.path.realpath(path))
            if hit is not None:
                out[i] = f"its output {clip(path)} would replace the input {clip(hit)}; bake into another --out folder"
                break
    return out


# What a worker needs, imported once in the fork server rather than in every worker.
_PRELOAD = ["falloff.engine.bake", "falloff.engine.rig", "falloff.engine.store", "falloff.engine.export"]


def _mp_context(multiprocessing: Any) -> Any:
    """The fork server where there is one (workers are forked from a clean process that has
    imported the engine once), else spawn. Never plain fork: forking this process, which may
    hold the fronts' threads or open3d's, can hang the child."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(_PRELOAD)
        return ctx
    return multiprocessing.get_context("spawn")  # pragma: no cover - Windows


def _run_processes(
    items: list[BakeItem],
    workers: int | None,
    on_start: Callable[[str], Any] | None,
    record: Callable[[int, BakeResult], None],
) -> None:
    """Local worker processes, robust to a worker that dies (a crash, an out-of-memory kill).

    A dead worker breaks its whole pool, and every unfinished item with it; nothing says which
    item killed it. So the unfinished items go to a new pool once more (a one-off crash costs
    nothing); if that pool breaks too, the rest run one at a time in a single-worker pool, where
    the item that was running when the worker died is known: it alone is reported failed, and
    the others go on.
    """
    n = max(1, min(workers or os.cpu_count() or 1, len(items)))
    ctx = _mp_context(multiprocessing)
    todo = list(range(len(items)))
    breaks = 0
    while todo:
        alone = breaks >= 2
        broken: list[int] = []
        pool = ProcessPoolExecutor(max_workers=1 if alone else min(n, len(todo)), mp_context=ctx)
        try:
            futures = {pool.submit(bake_item, items[i].to_dict(), on_start): i for i in todo}
            for fut in futures_completed(futures):
                i = futures[fut]
                try:
                    record(i, BakeResult.from_dict(fut.result()))
                except BrokenProcessPool:
                    broken.append(i)
                except Exception as exc:  # e.g. a result that could not be sent back
                    record(i, _failed(items[i], exc, time.perf_counter()))
        except BaseException:  # Ctrl-C: drop what has not started instead of waiting for it
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
        broken.sort()
        if broken:
            breaks += 1
            if alone:  # one worker runs the items in order: the first unfinished one was running
                culprit = broken.pop(0)
                died = FalloffError("the worker process died while baking this item (a crash, or out of memory)")
                record(culprit, _failed(items[culprit], died, time.perf_counter()))
        todo = broken


def check_scheduler_address(address: Any) -> str:
    """A Dask scheduler address as given (``tcp://host:8786``, ``host:8786``, ``tls://...``), checked.

    Raises
    ------
    FalloffError
        For anything that is not ``[scheme://]host[:port]`` with a known scheme and a port in
        1..65535, before any connection is tried.
    """
    if not isinstance(address, str) or not address.strip():
        raise FalloffError(f"a scheduler address must be text like 'tcp://10.0.0.5:8786', got {qclip(address, 80)}")
    a = address.strip()
    hint = "give it as tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786"
    if len(a) > 512 or any(c.isspace() or not c.isprintable() for c in a):
        raise FalloffError(f"scheduler address {qclip(a, 80)} is not an address; {hint}")
    scheme, sep, rest = a.partition("://")
    if not sep:
        scheme, rest = "tcp", a
    if scheme not in SCHEMES:
        raise FalloffError(f"scheduler address {qclip(a, 80)} has an unknown scheme {qclip(scheme, 20)}; {hint}")
    if scheme == "inproc":
        return a
    host, port = _host_port(rest)
    if not host or port is None or not 1 <= port <= 65535 or "/" in host or "@" in host:
        raise FalloffError(f"scheduler address {qclip(a, 80)} needs a host and a port in 1..65535; {hint}")
    return a


def _host_port(rest: str) -> tuple[str, int | None]:
    if rest.startswith("["):  # [IPv6]:port
        host, _, tail = rest[1:].partition("]")
        port_s = tail[1:] if tail.startswith(":") else ("" if not tail else "x")
    elif rest.count(":") == 1:
        host, port_s = rest.split(":")
    else:
        host, port_s = rest, ""
    if not port_s:
        return host, DEFAULT_SCHEDULER_PORT
    return host, int(port_s) if port_s.isdigit() and len(port_s) <= 5 else None


def _recv_exactly(sock: Any, n: int, deadline: float) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(min(n - len(buf), 1 << 16))
        if not chunk:
            raise ConnectionError("the peer closed the connection")
        buf += chunk
    return bytes(buf)


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Check that a Dask scheduler answers at ``address`` within ``timeout`` seconds.

    ``distributed.Client`` waits forever on a peer that accepts and never answers, and over
    ``tcp://`` allocates whatever length a non-Dask peer (an HTTP server) seems to announce. So
    the peer is asked first, with a deadline: over ``tcp://`` the scheduler's length-prefixed
    greeting is read (and its length checked); over ``tls://`` / ``wss://`` the TLS handshake must
    be answered; over ``ws://`` an HTTP request. ``ucx://`` and ``inproc://`` are not probed.

    Raises
    ------
    FalloffError
        The peer refuses, stays silent, or greets with something that is not a Dask greeting.
    """
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme in ("ucx", "inproc"):
        return
    host, port = _host_port(rest)
    deadline = time.monotonic() + timeout
    silent = FalloffError(
        f"the peer at {qclip(address, 80)} accepted the connection but did not answer within {timeout:g} s: it is "
        "not a Dask scheduler (an HTTP server waits for a request), or it is stuck"
    )
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            if scheme in ("tls", "wss"):
                ctx = ssl.create_default_context()
                ctx.check_hostname = False
                ctx.verify_mode = ssl.CERT_NONE  # only "does it answer": Dask checks certificates itself
                sock.settimeout(max(deadline - time.monotonic(), 0.001))
                try:
                    with ctx.wrap_socket(sock, server_hostname=host):
                        return
                except ssl.SSLError:
                    return  # it answered (e.g. it wants a client certificate): Dask takes it from here
            if scheme == "ws":
                sock.sendall(f"GET / HTTP/1.1\r\nHost: {host}\r\n\r\n".encode("ascii", "replace"))
                _recv_exactly(sock, 1, deadline)
                return
            head = _recv_exactly(sock, 8, deadline)
            (size,) = struct.unpack("<Q", head)
            if not 0 < size <= 1 << 20:  # a greeting is a few hundred bytes
                raise FalloffError(
                    f"the peer at {qclip(address, 80)} is not a Dask scheduler: it sent {qclip(head, 40)}, "
                    "not a Dask greeting (is that the dashboard's HTTP port? the scheduler listens on 8786)"
                )
            _recv_exactly(sock, size, deadline)
    except TimeoutError:
        raise silent from None
    except OSError as exc:
        raise FalloffError(f"cannot reach a Dask scheduler at {qclip(address, 80)}: {exc.strerror or exc}") from None


def _run_dask(
    items: list[BakeItem],
    scheduler: Any,
    split_vertices: int | None,
    on_start: Callable[[str], Any] | None,
    record: Callable[[int, BakeResult], None],
    timeout: float = CONNECT_TIMEOUT,
) -> None:
    """One task per item on a Dask distributed scheduler; large meshes fan out per deformer."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise FalloffError("baking on a Dask scheduler needs dask.distributed: pip install 'falloff[bake]'") from None

    own = not hasattr(scheduler, "submit")
    if own:
        address = check_scheduler_address(scheduler)
        probe_scheduler(address, timeout)
        try:
            client = Client(address, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise FalloffError(f"cannot connect to the Dask scheduler at {address}: {clip(str(exc))}") from None
    else:
        client = scheduler
    batch = uuid.uuid4().hex[:10]
    try:
        kinds: dict[str, tuple[int, str]] = {}
        held: dict[str, list[Any]] = {}  # finish task -> the per-deformer futures it reads
        queue = as_completed(loop=client.loop)  # this client, not whichever is the default
        for i, it in enumerate(items):
            fut = client.submit(bake_item, it.to_dict(), on_start, split_vertices, key=f"falloff-bake-{batch}-{i}")
            kinds[fut.key] = (i, "item")
            queue.add(fut)
        for fut in queue:
            i, kind = kinds[fut.key]
            it = items[i]
            try:
                out = fut.result()
            except Exception as exc:  # KilledWorker after too many deaths, or a lost scheduler
                record(i, _failed(it, exc, time.perf_counter()))
                continue
            finally:
                # Let Dask forget a finished result: were its worker to die later, Dask would rerun
                # the task to rebuild it (harmless, since the rerun finds its outputs current).
                fut.release()
                for col in held.pop(fut.key, ()):
                    col.release()
            if kind == "item" and out.get("status") == "split":
                staging, k, key = out["staging"], int(out["n_deformers"]), out["key"]
                groups = deformer_groups(k, len(client.scheduler_info().get("workers", {})) or k)
                cols = [
                    client.submit(weigh_deformers, staging, g, key=f"falloff-weigh-{batch}-{i}-{j}")
                    for j, g in enumerate(groups)
                ]
                fin = client.submit(
                    finish_split,
                    it.to_dict(),
                    staging,
                    key,
                    {"seconds": float(out["seconds"]), "stages": out.get("stages") or {}},
                    groups,
                    *cols,
                    key=f"falloff-finish-{batch}-{i}",
                )
                kinds[fin.key] = (i, "finish")
                held[fin.key] = cols
                queue.add(fin)
                continue
            record(i, BakeResult.from_dict(out))
    except BaseException:  # Ctrl-C or a lost scheduler: take back what is still queued
        with contextlib.suppress(Exception):
            client.cancel(list(queue.futures))
        raise
    finally:
        if own:
            client.close()


# ------------------------------------------------------------------------------ summary


def summary_table(results: Sequence[BakeResult], *, width: int = 70) -> str:
    """A plain-text table (item, status, vertices, deformers, seconds, outputs), then each failure's full error."""
    head = ("project", "status", "vertices", "deformers", "seconds", "error / outputs")
    rows = []
    for r in results:
        note = r.error or (", ".join(os.path.basename(o) for o in r.outputs) if r.outputs else "")
        if len(note) > width:
            note = note[: width - 3] + "..."
        rows.append(
            (
                r.name,
                r.status + (f" ({r.tasks} tasks)" if r.tasks > 1 else ""),
                "" if r.n_vertices is None else f"{r.n_vertices:,}",
                "" if r.n_deformers is None else str(r.n_deformers),
                f"{r.seconds:.2f}",
                note,
            )
        )
    widths = [max(len(h), *(len(row[c]) for row in rows)) if rows else len(h) for c, h in enumerate(head)]
    right = {2, 3, 4}

    def fmt(row: Sequence[str]) -> str:
        return "  ".join(
            s.rjust(w) if c in right else s.ljust(w) for c, (s, w) in enumerate(zip(row, widths, strict=True))
        ).rstrip()

    n = {s: sum(r.status == s for r in results) for s in ("baked", "skipped", "failed")}
    lines = [fmt(head), fmt(["-" * w for w in widths]), *(fmt(r) for r in rows)]
    lines.append(f"{len(results)} items: {n['baked']} baked, {n['skipped']} current (skipped), {n['failed']} failed")
    failed = [r for r in results if r.status == "failed"]
    if failed:
        lines.append("failed:")
        lines += [f"  {r.project}: {r.error}" for r in failed]
    return "\n".join(lines)
