"""The project file: a Rig in one SQLite database (stdlib sqlite3; nothing to install or start).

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
columns beside them, never pickle. Opening reads them with ``numpy.frombuffer`` after checking the
blob's length against the declared shape, and installs the saved weights in the rig's cache when
the deformer's fingerprint still matches, so nothing is recomputed.

Saving is atomic: the database is written to a temporary file in the same folder, fsynced, and
moved over the old file with ``os.replace``; a process killed mid-save leaves the previous file
intact. Two processes saving the same file take turns on a lock file (``.NAME.lock`` beside it,
``fcntl.flock``/``msvcrt.locking``); one that waits longer than ``lock_timeout`` gets a clear
:class:`ProjectFileError`.

Every problem with a file (missing, truncated, not SQLite, not ours, a newer schema, hostile or
inconsistent content) raises :class:`~falloff.engine.errors.ProjectFileError` saying what is wrong.
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import sqlite3
import struct
import tempfile
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import FalloffError, ProjectFileError
from .store_model import PARAMETRIC_SCHEMA, model_spec, read_model, write_model

if TYPE_CHECKING:
    from .rig import Rig

__all__ = ["FORMAT", "SCHEMA_VERSION", "open_rig", "project_info", "save_rig"]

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
def _file_lock(path: str, timeout: float):
    """Hold an exclusive lock on ``.NAME.lock`` beside ``path`` (waits up to ``timeout`` s)."""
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


def _fsync_dir(folder: str) -> None:
    if os.name == "nt":  # pragma: no cover
        return
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


# ---------------------------------------------------------------------------------- save


def save_rig(
    rig: Rig,
    path: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    lock_timeout: float = 30.0,
    _before_replace: Any = None,
) -> None:
    """Write ``rig`` to an SQLite project file, atomically.

    Parameters
    ----------
    rig : Rig
    path : path
        The project file (conventionally ``.falloff``).
    overwrite : bool
        An existing file that is not a falloff project, or is from a newer schema, is refused
        (nothing is lost) unless this is True. Older falloff projects are always replaced.
    lock_timeout : float
        Seconds to wait for another process saving the same file.

    Raises
    ------
    ProjectFileError
        When the folder is not writable, the target is not ours, or the lock is not obtained.
    """
    p = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(folder):
        raise ProjectFileError(f"cannot save {p}: the folder {folder} does not exist")
    if os.path.isdir(p):
        raise ProjectFileError(f"cannot save {p}: it is a folder")
    # Compute everything before touching the disk: a failure here leaves no trace.
    raw = rig.raw_weights()
    blended = rig.weights()
    mesh = rig.mesh
    spec_model = model_spec(rig)  # None for a mesh: the file stays schema 1
    faces = np.zeros((0, 3), dtype=np.int64) if spec_model is not None else mesh.faces
    rows = []
    for j, d in enumerate(rig.deformers):
        spec = json.dumps(d.to_dict(), allow_nan=False, separators=(",", ":"))
        rows.append(
            (
                j,
                d.name,
                spec,
                rig.colors[j],
                int(rig.hidden[j]),
                int(rig.locked[j]),
                d.fingerprint(),
                int(raw.shape[0]),
                _blob(raw[:, j], "<f8"),
            )
        )
    with _file_lock(p, lock_timeout):
        if os.path.exists(p) and not overwrite:
            _check_replaceable(p)
        for stale in glob.glob(os.path.join(folder, glob.escape("." + os.path.basename(p)) + ".*.tmp")):
            with contextlib.suppress(OSError):
                os.unlink(stale)  # left by a killed save; we hold the lock, so nobody is writing it
        fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(p) + ".", suffix=".tmp", dir=folder)
        os.close(fd)
        try:
            con = sqlite3.connect(tmp, isolation_level=None)
            try:
                con.execute("PRAGMA journal_mode=OFF")  # the temp file is the journal
                con.execute("PRAGMA synchronous=OFF")  # fsynced below, once
                con.execute("BEGIN")
                for stmt in _SCHEMA.split(";"):
                    if stmt.strip():
                        con.execute(stmt)
                from importlib import metadata

                try:
                    version = metadata.version("falloff")
                except metadata.PackageNotFoundError:  # pragma: no cover - running from a checkout
                    version = "unknown"
                con.executemany(
                    "INSERT INTO meta VALUES (?, ?)",
                    [
                        ("format", FORMAT),
                        ("schema_version", str(PARAMETRIC_SCHEMA if spec_model is not None else MESH_SCHEMA)),
                        ("falloff_version", version),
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
                con.execute("INSERT INTO rig VALUES (0, ?)", (rig.blend,))
                con.executemany("INSERT INTO deformers VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)
                con.execute(
                    "INSERT INTO blended VALUES (0, ?, ?, ?)",
                    (int(blended.shape[0]), int(blended.shape[1]), _blob(blended, "<f8")),
                )
                con.execute("COMMIT")
            finally:
                con.close()
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
            from .export import file_mode

            os.chmod(tmp, file_mode(p))
            if _before_replace is not None:
                _before_replace(tmp)
            os.replace(tmp, p)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
        _fsync_dir(folder)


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


def _check_header(path: str) -> None:
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as f:
            head = f.read(100)
    except FileNotFoundError:
        raise ProjectFileError(f"no such project file: {path}") from None
    except IsADirectoryError:
        raise ProjectFileError(f"{path} is a folder, not a project file") from None
    except PermissionError:
        raise ProjectFileError(f"cannot read {path}: permission denied") from None
    except OSError as exc:
        raise ProjectFileError(f"cannot read {path}: {exc.strerror}") from None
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


def _connect_ro(path: str) -> sqlite3.Connection:
    from pathlib import Path

    uri = Path(os.path.abspath(path)).as_uri() + "?mode=ro"
    try:
        con = sqlite3.connect(uri, uri=True)
        con.execute("PRAGMA query_only=ON")
        with contextlib.suppress(sqlite3.DatabaseError):
            con.execute("PRAGMA trusted_schema=OFF")  # no functions from the schema (views, triggers)
    except sqlite3.Error as exc:
        raise ProjectFileError(f"cannot open {path} as a database: {exc}") from None
    return con


def _read_meta(con: sqlite3.Connection, path: str) -> dict[str, Any]:
    objs = dict(con.execute("SELECT name, type FROM sqlite_master WHERE name IN (?, ?, ?, ?, ?)", _TABLES).fetchall())
    if objs.get("meta") != "table":
        raise ProjectFileError(f"{path} is an SQLite database but not a falloff project (no meta table)")
    meta = {}
    for key, value in con.execute("SELECT key, value FROM meta LIMIT 1000"):
        meta[key] = value
    if meta.get("format") != FORMAT:
        raise ProjectFileError(
            f"{path} is an SQLite database but not a falloff project (format {meta.get('format')!r})"
        )
    try:
        version = int(meta.get("schema_version", ""))
    except (TypeError, ValueError):
        raise ProjectFileError(f"{path}: the schema version {meta.get('schema_version')!r} is not a number") from None
    meta["schema_version"] = version
    if version > SCHEMA_VERSION:
        raise ProjectFileError(
            f"{path} was saved by a newer falloff (project schema {version}; this version reads up to "
            f"{SCHEMA_VERSION}); upgrade falloff to open it"
        )
    if version < 1:
        raise ProjectFileError(f"{path} has an invalid schema version {version}")
    missing = [t for t in _TABLES if objs.get(t) != "table"]
    if missing:
        raise ProjectFileError(f"{path} is damaged: it lacks the {', '.join(missing)} table(s)")
    return meta


def project_info(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``meta`` table of a project file (format, schema_version, falloff_version, saved_at).

    Raises
    ------
    ProjectFileError
        As :func:`open_rig` does for files that are not readable falloff projects.
    """
    p = os.fspath(path)
    _check_header(p)
    con = _connect_ro(p)
    try:
        return _read_meta(con, p)
    except (sqlite3.DatabaseError, UnicodeDecodeError) as exc:  # text that is not UTF-8 is damage too
        raise ProjectFileError(f"{p} is damaged or not a falloff project ({exc})") from None
    finally:
        con.close()


def open_rig(path: str | os.PathLike[str]) -> Rig:
    """Read a project file written by :func:`save_rig` (or ``Rig.save``) into a new Rig.

    Raises
    ------
    ProjectFileError
        Missing, empty, truncated or damaged file; not SQLite; SQLite but not a falloff project;
        a newer schema; content of the wrong type or size. Never runs code from the file.
    """
    p = os.fspath(path)
    _check_header(p)
    con = _connect_ro(p)
    try:
        _read_meta(con, p)
        return _read_rig(con, p)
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


def _read_rig(con: sqlite3.Connection, path: str) -> Rig:
    from .deformer import Deformer
    from .mesh import Mesh
    from .rig import Rig

    name, nv, nf, vblob, fblob = _one(con, "SELECT name, n_vertices, n_faces, vertices, faces FROM mesh", "mesh", path)
    name = _text(name, "the mesh name", path)
    vertices = _array(vblob, "<f8", (nv, 3), "the mesh vertices", path)
    faces = _array(fblob, "<i8", (nf, 3), "the mesh faces", path)
    model = read_model(con, path, vertices, nf)
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the mesh was checked (and warned about) when first loaded
            mesh = Mesh(vertices, faces, name=name) if model is None else model.net
    except FalloffError as exc:
        raise ProjectFileError(f"{path}: the stored mesh is invalid ({exc})") from None
    if model is None and (mesh.n_vertices != nv or mesh.n_faces != nf):
        raise ProjectFileError(f"{path}: the stored mesh does not match its declared size")
    (blend,) = _one(con, "SELECT blend FROM rig", "rig", path)
    blend = _text(blend, "the blend mode", path)
    from .blend import BLEND_MODES

    if blend not in BLEND_MODES:
        raise ProjectFileError(f"{path}: unknown blend mode {blend!r}; the file is damaged or newer")
    rig = Rig(mesh if model is None else model, blend=blend)
    query = "SELECT ord, name, spec, color, hidden, locked, fingerprint, n_weights, weights FROM deformers ORDER BY ord"
    seeds = []
    with rig._paused_history(), rig.transaction("open"):  # one step, not one capture of all per add
        for _ord, dname, spec, color, hidden, locked, fp, nw, wblob in con.execute(query):
            dname = _text(dname, "a deformer name", path)
            spec = _text(spec, f"the description of deformer {dname!r}", path, _MAX_SPEC)
            for v, what in ((hidden, "hidden"), (locked, "locked")):
                if v not in (0, 1) or isinstance(v, float):
                    raise ProjectFileError(f"{path}: deformer {dname!r} has {what}={v!r}, expected 0 or 1")
            try:
                d = Deformer.from_dict(json.loads(spec))
            except (ValueError, RecursionError) as exc:
                raise ProjectFileError(
                    f"{path}: deformer {dname!r} cannot be read ({type(exc).__name__}: {exc})"
                ) from None
            except (TypeError, KeyError, AttributeError, IndexError, OverflowError) as exc:
                raise ProjectFileError(
                    f"{path}: deformer {dname!r} is malformed ({type(exc).__name__}: {exc})"
                ) from None
            if d.name != dname:
                raise ProjectFileError(f"{path}: deformer row {dname!r} describes {d.name!r}; the file is damaged")
            n = mesh.n_vertices
            for what, idx in (
                ("focal", d.focal),
                ("falloff", d.falloff),
                ("offsets", d.offsets[0]),
                ("overrides", d.overrides[0]),
            ):
                if len(idx) and (int(idx.max()) >= n or int(idx.min()) < 0):
                    raise ProjectFileError(
                        f"{path}: deformer {dname!r} has {what} vertex {int(idx.max())} but the mesh has "
                        f"vertices 0..{n - 1}; the file is damaged"
                    )
            color = _text(color, "a colour", path, 64)
            try:
                rig.add(d, color=color, hidden=bool(hidden), locked=bool(locked))
            except FalloffError as exc:
                raise ProjectFileError(f"{path}: deformer {dname!r} cannot be added ({exc})") from None
            if nw != mesh.n_vertices:
                raise ProjectFileError(
                    f"{path}: deformer {dname!r} stores {nw!r} weights for {mesh.n_vertices} vertices"
                )
            seeds.append(
                (d, _text(fp, "a fingerprint", path, 256), _array(wblob, "<f8", (nw,), f"weights of {dname!r}", path))
            )
    for d, fp, w in seeds:
        if d.fingerprint() == fp and np.all(np.isfinite(w)) and w.min(initial=0) >= 0 and w.max(initial=0) <= 1:
            rig.cache_weights(d, w, fp)
    rig.clear_history()
    return rig


def read_blended(path: str | os.PathLike[str]) -> tuple[np.ndarray, list[str]]:
    """The blended weight matrix and deformer names as saved, without building a Rig."""
    p = os.fspath(path)
    _check_header(p)
    con = _connect_ro(p)
    try:
        _read_meta(con, p)
        rows, cols, blob = _one(con, "SELECT n_rows, n_cols, weights FROM blended", "blended", p)
        w = _array(blob, "<f8", (rows, cols), "the blended weights", p)
        names = [_text(n, "a deformer name", p) for (n,) in con.execute("SELECT name FROM deformers ORDER BY ord")]
    except (sqlite3.DatabaseError, UnicodeDecodeError) as exc:  # text that is not UTF-8 is damage too
        raise ProjectFileError(f"{p} is damaged (SQLite: {exc})") from None
    finally:
        con.close()
    if len(names) != w.shape[1]:
        raise ProjectFileError(f"{p}: {len(names)} deformers but {w.shape[1]} weight columns")
    return w, names
