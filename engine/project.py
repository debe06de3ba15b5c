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

A file is untrusted data. Opening it (``mode=ro&immutable=1``: no locks, and no ``-wal`` or
``-journal`` beside it is ever read; ``trusted_schema=OFF``; ``SQLITE_LIMIT_LENGTH`` = the file's
size) first compares the schema with the writer's, object by object (SQL text, whitespace
normalized): a view, trigger, extra table, column or index, a generated column or a default
expression is refused before any row is read. The values' lengths must add up to at most the
file's size; each blob's length is checked against its declared shape before ``numpy.frombuffer``.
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
import functools
import hashlib
import json
import os
import sqlite3
import struct
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ._files import atomic_write, open_regular, package_version, temp_files, write_target
from .blend import check_blend_mode
from .cvnet import points_of
from .deformer import Deformer
from .errors import BlendError, FalloffError, ProjectFileError, clip, qclip
from .mesh import Mesh
from .record import DeformerRecord, RigRecord
from .store_model import MODEL_TABLE, PARAMETRIC_SCHEMA, model_spec, read_model, write_model

__all__ = [
    "FORMAT",
    "MESH_SCHEMA",
    "SCHEMA_VERSION",
    "file_lock",
    "project_info",
    "read_blended",
    "read_record",
    "write_record",
]

FORMAT = "falloff-project"
SCHEMA_VERSION = 2  # the newest this version reads; 2 adds the parametric model (store_model.py)
MESH_SCHEMA = 1  # what a mesh project is saved as, so older falloff versions still open it
_SQLITE_MAGIC = b"SQLite format 3\x00"
_MAX_ELEMENTS = 1 << 31  # per array; larger declared sizes are refused before anything is allocated
_MAX_SPEC = 1 << 28  # bytes of one deformer's JSON

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE mesh (
    id INTEGER PRIMARY KEY CHECK (id = 0),
    name TEXT NOT NULL,
    n_vertices INTEGER NOT NULL,
    n_faces INTEGER NOT NULL,
    vertices BLOB NOT NULL,
    faces BLOB NOT NULL
);
CREATE TABLE rig (id INTEGER PRIMARY KEY CHECK (id = 0), blend TEXT NOT NULL);
CREATE TABLE deformers (
    ord INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    spec TEXT NOT NULL,
    color TEXT NOT NULL,
    hidden INTEGER NOT NULL,
    locked INTEGER NOT NULL,
    fingerprint TEXT NOT NULL,
    n_weights INTEGER NOT NULL,
    weights BLOB NOT NULL
);
CREATE TABLE blended (
    id INTEGER PRIMARY KEY CHECK (id = 0),
    n_rows INTEGER NOT NULL,
    n_cols INTEGER NOT NULL,
    weights BLOB NOT NULL
);
"""
_TABLES = ("meta", "mesh", "rig", "deformers", "blended")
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


# ------------------------------------------------------------------------------ arrays


def _blob(arr: np.ndarray, dtype: str) -> bytes:
    return np.ascontiguousarray(arr, dtype=np.dtype(dtype)).tobytes()


def _array(blob: Any, dtype: str, shape: tuple[int, ...], what: str, path: str) -> np.ndarray:
    """Decode a blob of the declared shape, refusing wrong types and sizes before allocating."""
    if not isinstance(blob, bytes):
        raise ProjectFileError(
            f"{path}: {what} is stored as {type(blob).__name__}, not a binary blob; the file is damaged"
        )
    for s in shape:
        if not isinstance(s, int) or isinstance(s, bool) or s < 0:
            raise ProjectFileError(f"{path}: {what} has an invalid declared size {shape!r}; the file is damaged")
    count = int(np.prod(shape, dtype=object))
    if count > _MAX_ELEMENTS:
        raise ProjectFileError(f"{path}: {what} declares {count} elements, more than falloff reads; refusing it")
    dt = np.dtype(dtype)
    if len(blob) != count * dt.itemsize:
        raise ProjectFileError(
            f"{path}: {what} should hold {count * dt.itemsize} bytes for shape {shape} but holds {len(blob)}; "
            "the file is damaged"
        )
    arr = np.frombuffer(blob, dtype=dt).reshape(shape).astype(dt.newbyteorder("="))
    return arr


# -------------------------------------------------------------------------------- locking


@contextlib.contextmanager
def file_lock(path: str, timeout: float) -> Iterator[None]:
    """Hold an exclusive lock on ``.NAME.lock`` beside ``path`` (waits up to ``timeout`` s).

    Raises
    ------
    ProjectFileError
        When the lock file cannot be made or another process holds the lock past ``timeout``.
    """
    folder, name = os.path.split(os.path.abspath(path))
    lock_path = os.path.join(folder, f".{name}.lock")
    try:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ProjectFileError(f"cannot save {path}: cannot create its lock file ({exc.strerror})") from None
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                _lock(fd)
                break
            except (BlockingIOError, PermissionError):
                if time.monotonic() >= deadline:
                    raise ProjectFileError(
                        f"cannot save {path}: another process has been saving it for over {timeout:g} s "
                        f"(lock {lock_path}); try again when it is done"
                    ) from None
                time.sleep(0.005)
        try:
            yield
        finally:
            _unlock(fd)
    finally:
        os.close(fd)


if os.name == "nt":  # pragma: no cover - Windows
    import msvcrt

    def _lock(fd: int) -> None:
        os.lseek(fd, 0, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)

    def _unlock(fd: int) -> None:
        os.lseek(fd, 0, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_UNLCK, 1)

else:
    import fcntl

    def _lock(fd: int) -> None:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)

    def _unlock(fd: int) -> None:
        fcntl.flock(fd, fcntl.LOCK_UN)


# ---------------------------------------------------------------------------------- save


def write_record(
    record: RigRecord,
    path: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    lock_timeout: float = 30.0,
    _before_replace: Any = None,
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
        wblob = _blob(w, "<f8")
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
        atomic_write(
            target, fill, ProjectFileError, force=overwrite, sidecars=_SIDECARS, before_replace=_before_replace
        )


def _write_db(
    tmp: str, mesh: Mesh, blend: str, rows: list[tuple], blended: np.ndarray, spec_model: str | None
) -> None:
    faces = np.zeros((0, 3), dtype=np.int64) if spec_model is not None else mesh.faces
    con = sqlite3.connect(tmp, isolation_level=None)
    try:
        con.execute("PRAGMA journal_mode=OFF")  # the temp file is the journal: no sidecar file
        con.execute("PRAGMA synchronous=OFF")  # fsynced once, by atomic_write
        con.execute("BEGIN")
        for stmt in _SCHEMA.split(";"):
            if stmt.strip():
                con.execute(stmt)
        bblob = _blob(blended, "<f8")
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
                _blob(mesh.vertices, "<f8"),
                _blob(faces, "<i8"),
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


# ---------------------------------------------------------------------------------- open


def _check_header(path: str) -> int:
    """Check the SQLite header against the file's size; returns the size (never blocks on a FIFO)."""
    with open_regular(path, "project file", ProjectFileError) as f:
        size = os.fstat(f.fileno()).st_size
        try:
            head = f.read(100)
        except OSError as exc:
            raise ProjectFileError(f"cannot read {clip(path)}: {exc.strerror}") from None
    if size == 0:
        raise ProjectFileError(f"{path} is empty; it is not a falloff project (an interrupted copy?)")
    if head[:16] != _SQLITE_MAGIC[: len(head[:16])]:
        raise ProjectFileError(f"{path} is not a falloff project file (not an SQLite database)")
    if len(head) < 100:
        raise ProjectFileError(f"{path} is truncated: {size} bytes, shorter than an SQLite header")
    page_size = struct.unpack(">H", head[16:18])[0]
    page_size = 65536 if page_size == 1 else page_size
    pages = struct.unpack(">I", head[28:32])[0]
    valid_for = struct.unpack(">I", head[92:96])[0]
    change = struct.unpack(">I", head[24:28])[0]
    if page_size < 512 or page_size & (page_size - 1):
        raise ProjectFileError(f"{path} has a damaged SQLite header (page size {page_size})")
    if pages and valid_for == change and pages * page_size > size:
        raise ProjectFileError(
            f"{path} is truncated: the database declares {pages * page_size} bytes but the file has {size}; "
            "restore it from a backup"
        )
    if size % page_size:
        raise ProjectFileError(f"{path} is truncated or damaged: {size} bytes is not a whole number of pages")
    return size


def _connect_ro(path: str, size: int) -> sqlite3.Connection:
    """A read-only connection that runs nothing from the file and allocates at most ``size`` per value.

    ``immutable=1``: SQLite neither locks nor looks at ``-wal`` / ``-journal`` files beside the
    database. A falloff project never has any (it is written whole and renamed into place), so
    whatever lies there is someone else's and must not mix into what is read.
    """
    uri = Path(os.path.abspath(path)).as_uri() + "?mode=ro&immutable=1"
    try:
        con = sqlite3.connect(uri, uri=True)
        # No value read can be longer than the file itself: this bounds every allocation.
        con.setlimit(sqlite3.SQLITE_LIMIT_LENGTH, max(1 << 16, min(size, (1 << 31) - 1)))
        con.execute("PRAGMA query_only=ON")
        with contextlib.suppress(sqlite3.DatabaseError):
            con.execute("PRAGMA trusted_schema=OFF")  # no functions from the schema (views, triggers)
    except sqlite3.Error as exc:
        raise ProjectFileError(f"cannot open {path} as a database: {exc}") from None
    return con


def _norm_sql(sql: Any) -> Any:
    return " ".join(sql.split()) if isinstance(sql, str) else sql


@functools.cache
def _expected_schema(version: int = MESH_SCHEMA) -> dict[str, tuple[str, str, Any]]:
    """name -> (type, table, normalized SQL) of every object the writer creates for a schema
    version (autoindexes too): schema 2 adds the parametric ``model`` table."""
    con = sqlite3.connect(":memory:")
    try:
        for stmt in _SCHEMA.split(";"):
            if stmt.strip():
                con.execute(stmt)
        if version >= PARAMETRIC_SCHEMA:
            con.execute(MODEL_TABLE)
        rows = con.execute("SELECT type, name, tbl_name, sql FROM sqlite_master").fetchall()
    finally:
        con.close()
    return {name: (kind, tbl, _norm_sql(sql)) for kind, name, tbl, sql in rows}


def _schema(con: sqlite3.Connection, path: str) -> dict[str, tuple[Any, Any, Any]]:
    """The file's schema objects; reading it parses but never runs the file's SQL."""
    rows = con.execute("SELECT type, name, tbl_name, sql FROM sqlite_master LIMIT 101").fetchall()
    if len(rows) > 100:
        raise ProjectFileError(f"{path} is not a falloff project: its schema has over 100 objects")
    return {name: (kind, tbl, _norm_sql(sql)) for kind, name, tbl, sql in rows}


def _check_schema(found: dict[str, tuple[Any, Any, Any]], path: str, version: int) -> None:
    """Refuse any schema but exactly the writer's: no views, triggers, extra tables, generated
    columns or defaults, which SQLite would evaluate while reading rows."""
    want = _expected_schema(version)
    missing = [t for t in _TABLES if found.get(t, (None,))[0] != "table"]
    if missing:
        raise ProjectFileError(f"{path} is damaged: it lacks the {', '.join(missing)} table(s)")
    for name, obj in sorted(found.items(), key=lambda kv: str(kv[0])):
        if want.get(name) != obj:
            kind = obj[0] if isinstance(obj[0], str) else "object"
            what = f"{kind} {qclip(name, 60)}"
            why = "which falloff never writes" if name not in want else "whose definition is not the one falloff writes"
            raise ProjectFileError(
                f"{path} is not a falloff project as written by falloff: it has a {what} {why}; "
                "refusing to read it (a file edited by another tool, or a hostile one)"
            )
    lost = sorted(set(want) - set(found))
    if lost:
        raise ProjectFileError(f"{path} is damaged: it lacks {', '.join(lost)}")


def _read_meta(con: sqlite3.Connection, path: str) -> dict[str, Any]:
    found = _schema(con, path)
    if found.get("meta", (None,))[0] != "table":
        raise ProjectFileError(f"{path} is an SQLite database but not a falloff project (no meta table)")
    if found["meta"] != _expected_schema()["meta"] or found.get("sqlite_autoindex_meta_1") != _expected_schema().get(
        "sqlite_autoindex_meta_1"
    ):
        raise ProjectFileError(f"{path} is an SQLite database but not a falloff project (its meta table is not ours)")
    meta = {}
    for key, value in con.execute("SELECT key, value FROM meta LIMIT 1000"):
        meta[key] = value
    if meta.get("format") != FORMAT:
        raise ProjectFileError(
            f"{path} is an SQLite database but not a falloff project (format {qclip(meta.get('format'), 80)})"
        )
    try:
        version = int(meta.get("schema_version", ""))
    except (TypeError, ValueError):
        raise ProjectFileError(
            f"{path}: the schema version {qclip(meta.get('schema_version'), 80)} is not a number"
        ) from None
    meta["schema_version"] = version
    if version > SCHEMA_VERSION:
        raise ProjectFileError(
            f"{path} was saved by a newer falloff (project schema {version}; this version reads up to "
            f"{SCHEMA_VERSION}); upgrade falloff to open it"
        )
    if version < 1:
        raise ProjectFileError(f"{path} has an invalid schema version {version}")
    _check_schema(found, path, version)
    return meta


def project_info(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``meta`` table of a project file (format, schema_version, falloff_version, saved_at).

    Raises
    ------
    ProjectFileError
        As :func:`open_rig` does for files that are not readable falloff projects.
    """
    p = os.fspath(path)
    size = _check_header(p)
    con = _connect_ro(p, size)
    try:
        return _read_meta(con, p)
    except (sqlite3.DatabaseError, UnicodeDecodeError) as exc:  # text that is not UTF-8 is damage too
        raise ProjectFileError(f"{p} is damaged or not a falloff project ({exc})") from None
    finally:
        con.close()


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
    size = _check_header(p)
    con = _connect_ro(p, size)
    try:
        meta = _read_meta(con, p)
        _check_cells(con, p, size, meta["schema_version"])
        return _read_record(con, p)
    except (sqlite3.DatabaseError, UnicodeDecodeError) as exc:  # text that is not UTF-8 is damage too
        raise ProjectFileError(f"{p} is damaged (SQLite: {exc}); restore it from a backup") from None
    finally:
        con.close()


def _one(con: sqlite3.Connection, sql: str, what: str, path: str) -> tuple:
    rows = con.execute(sql).fetchmany(2)
    if len(rows) != 1:
        raise ProjectFileError(f"{path} is damaged: it has {len(rows)} {what} rows, expected one")
    return rows[0]


def _text(v: Any, what: str, path: str, limit: int = 1 << 20) -> str:
    if not isinstance(v, str):
        raise ProjectFileError(f"{path}: {what} must be text, got {type(v).__name__}; the file is damaged")
    if len(v) > limit:
        raise ProjectFileError(
            f"{path}: {what} is {len(v)} characters long, more than falloff reads ({limit}); the file is damaged"
        )
    return v


_TOTAL_SQL = """SELECT
  (SELECT total(length(key)) + total(length(value)) FROM meta)
+ (SELECT total(length(name)) + total(length(vertices)) + total(length(faces)) FROM mesh)
+ (SELECT total(length(blend)) FROM rig)
+ (SELECT total(length(name)) + total(length(spec)) + total(length(color)) + total(length(fingerprint))
          + total(length(weights)) FROM deformers)
+ (SELECT total(length(weights)) FROM blended)"""


def _check_cells(con: sqlite3.Connection, path: str, size: int, version: int = MESH_SCHEMA) -> None:
    """Refuse a file whose values add up to more than the file holds (cells sharing pages).

    Each stored byte is in the file once, so this bounds everything the reader will allocate by
    the file's size, before any value is fetched (``length()`` of a blob reads only its header).
    """
    sql = _TOTAL_SQL + ("\n+ (SELECT total(length(spec)) FROM model)" if version >= PARAMETRIC_SCHEMA else "")
    (total,) = con.execute(sql).fetchone()
    if total is None or total > size:
        raise ProjectFileError(
            f"{path} is damaged: its values add up to {total:.0f} bytes but the file holds {size}; refusing it"
        )


def _verified_weights(fp: str, blob: bytes) -> str | None:
    """The fingerprint of cached weights whose checksum matches, else None (recompute them)."""
    head, sep, digest = fp.rpartition(":")
    if not sep or hashlib.sha256(blob).hexdigest() != digest:
        return None
    return head


def _read_record(con: sqlite3.Connection, path: str) -> RigRecord:
    name, nv, nf, vblob, fblob = _one(con, "SELECT name, n_vertices, n_faces, vertices, faces FROM mesh", "mesh", path)
    name = _text(name, "the mesh name", path)
    vertices = _array(vblob, "<f8", (nv, 3), "the mesh vertices", path)
    faces = _array(fblob, "<i8", (nf, 3), "the mesh faces", path)
    model = read_model(con, path, vertices, nf)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the mesh was checked (and warned about) when first loaded
            mesh = Mesh(vertices, faces, name=name) if model is None else model.net
    except FalloffError as exc:
        raise ProjectFileError(f"{path}: the stored mesh is invalid ({exc})") from None
    if model is None and (mesh.n_vertices != nv or mesh.n_faces != nf):
        raise ProjectFileError(f"{path}: the stored mesh does not match its declared size")
    (blend,) = _one(con, "SELECT blend FROM rig", "rig", path)
    blend = _text(blend, "the blend mode", path)
    try:
        check_blend_mode(blend)
    except BlendError:
        raise ProjectFileError(f"{path}: unknown blend mode {qclip(blend, 80)}; the file is damaged or newer") from None
    query = "SELECT ord, name, spec, color, hidden, locked, fingerprint, n_weights, weights FROM deformers ORDER BY ord"
    records = []
    for _ord, dname, spec, color, hidden, locked, fp, nw, wblob in con.execute(query):
        dname = _text(dname, "a deformer name", path)
        spec = _text(spec, f"the description of deformer {qclip(dname, 80)}", path, _MAX_SPEC)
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
            d.check(mesh)  # a stored mask of the wrong length fails here, not at weights()
        except FalloffError as exc:
            raise ProjectFileError(f"{path}: deformer {qclip(dname, 80)} does not fit the mesh ({exc})") from None
        color = _text(color, "a colour", path, 64)
        if nw != mesh.n_vertices:
            raise ProjectFileError(
                f"{path}: deformer {qclip(dname, 80)} stores {qclip(nw, 40)} weights for {mesh.n_vertices} vertices"
            )
        w = _array(wblob, "<f8", (nw,), f"weights of {qclip(dname, 80)}", path)
        fp = _verified_weights(_text(fp, "a fingerprint", path, 256), wblob)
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
    size = _check_header(p)
    con = _connect_ro(p, size)
    try:
        meta = _read_meta(con, p)
        _check_cells(con, p, size, meta["schema_version"])
        rows, cols, blob = _one(con, "SELECT n_rows, n_cols, weights FROM blended", "blended", p)
        w = _array(blob, "<f8", (rows, cols), "the blended weights", p)
        digest = meta.get("blended_sha256")  # absent in files saved before issue 14
        if digest is not None and digest != hashlib.sha256(blob).hexdigest():
            raise ProjectFileError(
                f"{p}: the blended weights fail their checksum (changed after saving); open it with Rig.open, "
                "which recomputes them"
            )
        names = [_text(n, "a deformer name", p) for (n,) in con.execute("SELECT name FROM deformers ORDER BY ord")]
    except (sqlite3.DatabaseError, UnicodeDecodeError) as exc:  # text that is not UTF-8 is damage too
        raise ProjectFileError(f"{p} is damaged (SQLite: {exc})") from None
    finally:
        con.close()
    if len(names) != w.shape[1]:
        raise ProjectFileError(f"{p}: {len(names)} deformers but {w.shape[1]} weight columns")
    return w, names
