"""The project file: a rig's record in one SQLite database (stdlib sqlite3; nothing to install or start).

This module reads and writes :class:`~falloff.engine.record.RigRecord` and never imports the Rig:
``Rig.open``/``Rig.save`` (and :mod:`falloff.engine.store`, the public names) turn records into rigs.

The patent keeps the model and its weights in a database; a ``.falloff`` file is that database::

    meta(key TEXT PRIMARY KEY, value TEXT)        format = "falloff-project", schema_version, ...
    mesh(id = 0, name, n_vertices, n_faces, vertices BLOB, faces BLOB)
    model(id = 0, spec TEXT)                       -- schema 2 only: a NURBS surface / spline curve
    rig(id = 0, blend TEXT)
    deformers(ord INTEGER PRIMARY KEY, name TEXT UNIQUE, spec TEXT,        -- Deformer.to_dict() JSON
              color TEXT, hidden INTEGER, locked INTEGER,
              fingerprint TEXT, n_weights INTEGER, weights BLOB)           -- its computed weights
    blended(id = 0, n_rows, n_cols, weights BLOB)                          -- rig.weights()

Arrays are raw little-endian blobs (float64 vertices and weights, int64 faces) with their shape in
columns beside them, never pickle. The ``fingerprint`` column holds the deformer's fingerprint and
the SHA-256 of its weights blob (``FP:SHA``).

A file is untrusted data: :func:`falloff.engine.io.schema.opened` checks it before any row is read.
Cached weights are installed only when their checksum holds and the fingerprint still matches.

Saving is atomic (:func:`falloff.engine._files.atomic_write`): a fresh database without a journal
in a temporary file in the target's folder, fsynced, moved over the old file with ``os.replace``
(through a symlink, to its target; a read-only file needs ``overwrite=True``); SQLite's files
beside the old one (``-wal``, ``-shm``, ``-journal``) are removed just before the move. A process
killed mid-save leaves the previous file intact. Two processes saving the same file take turns on
a lock file (``.NAME.lock`` beside it, ``fcntl.flock``/``msvcrt.locking``); one that waits longer
than ``lock_timeout`` gets a clear :class:`ProjectFileError`.

Every problem with a file (missing, truncated, not SQLite, not ours, a newer schema, hostile or
inconsistent content) raises :class:`~falloff.engine.errors.ProjectFileError` saying what is wrong.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sqlite3
import time
import warnings
from typing import Any

import numpy as np

from .._files import atomic_write, package_version, temp_files, write_target
from ..blend import check_blend_mode
from ..cvnet import points_of
from ..deformer import Deformer
from ..errors import BlendError, FalloffError, ProjectFileError, clip, qclip
from ..mesh import Mesh
from ..record import DeformerRecord, RigRecord
from .lock import file_lock
from .model_table import PARAMETRIC_SCHEMA, model_spec, read_model, write_model
from .schema import (
    FORMAT,
    MESH_SCHEMA,
    SCHEMA,
    SCHEMA_VERSION,
    decode_array,
    encode_array,
    one_row,
    opened,
    text_cell,
)

__all__ = [
    "check_text",
    "project_info",
    "read_blended",
    "read_record",
    "write_record",
]

_MAX_SPEC = 1 << 28  # bytes of one deformer's JSON
_SIDECARS = ("-wal", "-shm", "-journal")  # SQLite's files beside a database; ours never has any


def _seal(fingerprint: str, blob: bytes) -> str:
    """The stored fingerprint column: the deformer's fingerprint and a checksum of its weights."""
    return f"{fingerprint}:{hashlib.sha256(blob).hexdigest()}"


def check_text(value: str, what: str, error: type[FalloffError]) -> None:
    """Refuse text that cannot be stored as UTF-8 (lone surrogates)."""
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise error(f"{what} {qclip(value)} holds a lone surrogate, which no file can store; rename it") from None


# ---------------------------------------------------------------------------------- save


def write_record(
    record: RigRecord,
    path: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    lock_timeout: float = 30.0,
) -> None:
    """Write a rig's record to an SQLite project file, atomically.

    Parameters
    ----------
    record : RigRecord
        With every deformer's ``weights`` and ``fingerprint`` and the ``blended`` weights
        (``Rig.to_record()`` gives them).
    path : path
        The project file (conventionally ``.falloff``).
    overwrite : bool
        An existing file that is not a falloff project, or is from a newer schema, or is
        read-only, is refused (nothing is lost) unless this is True. Older falloff projects are
        always replaced. A symlink is written through: its target is replaced, the link stays.
    lock_timeout : float
        Seconds to wait for another process saving the same file.

    Raises
    ------
    ProjectFileError
        When the folder is not writable, the target is not ours or read-only, the lock is not
        obtained, or the disk is full (the old file is then untouched).
    """
    p = os.fspath(path)
    mesh = points_of(record.model)
    names = [r.deformer.name for r in record.deformers]
    if len(set(names)) != len(names):  # e.g. renamed behind the rig's back
        raise ProjectFileError(f"cannot save {clip(p)}: two deformers share a name; rename one (rig.rename)")
    for name in (*names, mesh.name):
        check_text(name, "a name", ProjectFileError)
    if record.blended is None or any(r.weights is None or r.fingerprint is None for r in record.deformers):
        raise ProjectFileError(f"cannot save {clip(p)}: the record has no weights; use Rig.to_record()")
    # Everything is computed before touching the disk: a failure here leaves no trace.
    blended = np.asarray(record.blended, dtype=np.float64)
    spec_model = model_spec(record.model)  # None for a mesh: the file stays schema 1
    rows = []
    for j, r in enumerate(record.deformers):
        d = r.deformer
        spec = json.dumps(d.to_dict(), allow_nan=False, separators=(",", ":"))
        w = np.asarray(r.weights, dtype=np.float64)
        wblob = encode_array(w, "<f8")
        seal = _seal(r.fingerprint, wblob)
        rows.append((j, d.name, spec, r.color, int(r.hidden), int(r.locked), seal, len(w), wblob))
    target = write_target(p, ProjectFileError, force=overwrite)
    with file_lock(target, lock_timeout):
        if os.path.exists(target) and not overwrite:
            _check_replaceable(target)
        for stale in temp_files(target):
            with contextlib.suppress(OSError):
                os.unlink(stale)  # left by a killed save; we hold the lock, so nobody is writing it

        def fill(tmp: str) -> None:
            try:
                _write_db(tmp, mesh, record.blend, rows, blended, spec_model)
            except sqlite3.Error as exc:  # a full disk, a quota, an I/O error
                raise ProjectFileError(
                    f"cannot save {clip(p)}: {exc}; free some disk space or save elsewhere (the old file is untouched)"
                ) from None

        # The new file is a fresh database without a journal; whatever lies beside the old one
        # (a viewer's -wal, a hot -journal) belongs to the old content and goes with it.
        atomic_write(target, fill, ProjectFileError, force=overwrite, sidecars=_SIDECARS)


def _write_db(tmp: str, mesh: Mesh, blend: str, rows: list[tuple], blended: np.ndarray, spec_model: str | None) -> None:
    faces = np.zeros((0, 3), dtype=np.int64) if spec_model is not None else mesh.faces
    con = sqlite3.connect(tmp, isolation_level=None)
    try:
        con.execute("PRAGMA journal_mode=OFF")  # the temp file is the journal: no sidecar file
        con.execute("PRAGMA synchronous=OFF")  # fsynced once, by atomic_write
        con.execute("BEGIN")
        for stmt in SCHEMA.split(";"):
            if stmt.strip():
                con.execute(stmt)
        bblob = encode_array(blended, "<f8")
        con.executemany(
            "INSERT INTO meta VALUES (?, ?)",
            [
                ("format", FORMAT),
                ("blended_sha256", hashlib.sha256(bblob).hexdigest()),
                ("schema_version", str(PARAMETRIC_SCHEMA if spec_model is not None else MESH_SCHEMA)),
                ("falloff_version", package_version()),
                ("saved_at", time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())),
            ],
        )
        con.execute(
            "INSERT INTO mesh VALUES (0, ?, ?, ?, ?, ?)",
            (
                str(mesh.name),
                int(mesh.n_vertices),
                len(faces),
                encode_array(mesh.vertices, "<f8"),
                encode_array(faces, "<i8"),
            ),
        )
        if spec_model is not None:
            write_model(con, spec_model)
        con.execute("INSERT INTO rig VALUES (0, ?)", (blend,))
        con.executemany("INSERT INTO deformers VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)
        con.execute(
            "INSERT INTO blended VALUES (0, ?, ?, ?)",
            (int(blended.shape[0]), int(blended.shape[1]), bblob),
        )
        con.execute("COMMIT")
    finally:
        con.close()


def _check_replaceable(path: str) -> None:
    """Refuse to overwrite a file that is not an older-or-equal falloff project."""
    try:
        info = project_info(path)
    except ProjectFileError as exc:
        raise ProjectFileError(
            f"refusing to overwrite {path}: {exc}. Save elsewhere, or pass overwrite=True to replace it"
        ) from None
    if info["schema_version"] > SCHEMA_VERSION:
        raise ProjectFileError(
            f"refusing to overwrite {path}: it was saved by a newer falloff (schema {info['schema_version']}) "
            "and saving would lose what this version does not know; upgrade falloff or pass overwrite=True"
        )


def project_info(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``meta`` table of a project file (format, schema_version, falloff_version, saved_at).

    Raises
    ------
    ProjectFileError
        As :func:`open_rig` does for files that are not readable falloff projects.
    """
    with opened(path, cells=False) as (_con, meta):
        return meta


def read_record(path: str | os.PathLike[str]) -> RigRecord:
    """Read a project file written by :func:`write_record` (``Rig.save``) into a record.

    Every deformer is checked against the stored mesh; cached weights come with their fingerprint
    only when their checksum holds (``Rig.from_record`` then uses them while it still matches).

    Returns
    -------
    RigRecord

    Raises
    ------
    ProjectFileError
        Missing, empty, truncated or damaged file; not SQLite; SQLite but not a falloff project;
        a newer schema; content of the wrong type or size. Never runs code from the file.
    """
    p = os.fspath(path)
    with opened(p) as (con, _meta):
        return _read_record(con, p)


def _verified_weights(fp: str, blob: bytes) -> str | None:
    """The fingerprint of cached weights whose checksum matches, else None (recompute them)."""
    head, sep, digest = fp.rpartition(":")
    if not sep or hashlib.sha256(blob).hexdigest() != digest:
        return None
    return head


def _read_record(con: sqlite3.Connection, path: str) -> RigRecord:
    name, nv, nf, vblob, fblob = one_row(
        con, "SELECT name, n_vertices, n_faces, vertices, faces FROM mesh", "mesh", path
    )
    name = text_cell(name, "the mesh name", path)
    vertices = decode_array(vblob, "<f8", (nv, 3), "the mesh vertices", path)
    faces = decode_array(fblob, "<i8", (nf, 3), "the mesh faces", path)
    model = read_model(con, path, vertices, nf)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the mesh was checked (and warned about) when first loaded
            mesh = Mesh(vertices, faces, name=name) if model is None else model.net
    except FalloffError as exc:
        raise ProjectFileError(f"{path}: the stored mesh is invalid ({exc})") from None
    if model is None and (mesh.n_vertices != nv or mesh.n_faces != nf):
        raise ProjectFileError(f"{path}: the stored mesh does not match its declared size")
    (blend,) = one_row(con, "SELECT blend FROM rig", "rig", path)
    blend = text_cell(blend, "the blend mode", path)
    try:
        check_blend_mode(blend)
    except BlendError:
        raise ProjectFileError(f"{path}: unknown blend mode {qclip(blend, 80)}; the file is damaged or newer") from None
    query = "SELECT ord, name, spec, color, hidden, locked, fingerprint, n_weights, weights FROM deformers ORDER BY ord"
    records = []
    for _ord, dname, spec, color, hidden, locked, fp, nw, wblob in con.execute(query):
        dname = text_cell(dname, "a deformer name", path)
        spec = text_cell(spec, f"the description of deformer {qclip(dname, 80)}", path, _MAX_SPEC)
        for v, what in ((hidden, "hidden"), (locked, "locked")):
            if v not in (0, 1) or isinstance(v, float):
                raise ProjectFileError(
                    f"{path}: deformer {qclip(dname, 80)} has {what}={qclip(v, 40)}, expected 0 or 1"
                )
        try:
            d = Deformer.from_dict(json.loads(spec))
        except (ValueError, RecursionError) as exc:
            raise ProjectFileError(
                f"{path}: deformer {qclip(dname, 80)} cannot be read ({type(exc).__name__}: {exc})"
            ) from None
        except (TypeError, KeyError, AttributeError, IndexError, OverflowError) as exc:
            raise ProjectFileError(
                f"{path}: deformer {qclip(dname, 80)} is malformed ({type(exc).__name__}: {exc})"
            ) from None
        if d.name != dname:
            raise ProjectFileError(
                f"{path}: deformer row {qclip(dname, 80)} describes {qclip(d.name, 80)}; the file is damaged"
            )
        n = mesh.n_vertices
        for what, idx in (
            ("focal", d.focal),
            ("falloff", d.falloff),
            ("offsets", d.offsets[0]),
            ("overrides", d.overrides[0]),
        ):
            if len(idx) and (int(idx.max()) >= n or int(idx.min()) < 0):
                raise ProjectFileError(
                    f"{path}: deformer {qclip(dname, 80)} has {what} vertex {int(idx.max())} but the mesh has "
                    f"vertices 0..{n - 1}; the file is damaged"
                )
        try:
            d.validate(mesh)  # a stored mask of the wrong length fails here, not at weights()
        except FalloffError as exc:
            raise ProjectFileError(f"{path}: deformer {qclip(dname, 80)} does not fit the mesh ({exc})") from None
        color = text_cell(color, "a colour", path, 64)
        if nw != mesh.n_vertices:
            raise ProjectFileError(
                f"{path}: deformer {qclip(dname, 80)} stores {qclip(nw, 40)} weights for {mesh.n_vertices} vertices"
            )
        w = decode_array(wblob, "<f8", (nw,), f"weights of {qclip(dname, 80)}", path)
        fp = _verified_weights(text_cell(fp, "a fingerprint", path, 256), wblob)
        records.append(DeformerRecord(d, color, bool(hidden), bool(locked), w, fp))
    return RigRecord(mesh if model is None else model, blend, tuple(records))


def read_blended(path: str | os.PathLike[str]) -> tuple[np.ndarray, list[str]]:
    """The blended weight matrix and deformer names as saved, without building a Rig.

    Returns
    -------
    weights : (n_points, n_deformers) float64
    names : list of str
        (n_deformers,)
    """
    p = os.fspath(path)
    with opened(p) as (con, meta):
        rows, cols, blob = one_row(con, "SELECT n_rows, n_cols, weights FROM blended", "blended", p)
        w = decode_array(blob, "<f8", (rows, cols), "the blended weights", p)
        digest = meta.get("blended_sha256")  # absent in files saved before issue 14
        if digest is not None and digest != hashlib.sha256(blob).hexdigest():
            raise ProjectFileError(
                f"{p}: the blended weights fail their checksum (changed after saving); open it with Rig.open, "
                "which recomputes them"
            )
        names = [text_cell(n, "a deformer name", p) for (n,) in con.execute("SELECT name FROM deformers ORDER BY ord")]
    if len(names) != w.shape[1]:
        raise ProjectFileError(f"{p}: {len(names)} deformers but {w.shape[1]} weight columns")
    return w, names
