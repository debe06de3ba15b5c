"""The project file's SQLite schema, its cells' codecs, and how an untrusted file is opened.

A file is untrusted data. :func:`opened` (the one way a reader gets at one) first checks the SQLite
header against the file's size (:func:`check_header`), then opens it read-only
(:func:`connect_ro`: ``mode=ro&immutable=1``, no locks, and no ``-wal`` or ``-journal`` beside it
is ever read; ``trusted_schema=OFF``; ``SQLITE_LIMIT_LENGTH`` = the file's size), compares the
schema with the writer's, object by object (:func:`read_meta`: SQL text, whitespace normalized; a
view, trigger, extra table, column or index, a generated column or a default expression is refused
before any row is read), and checks that the values' lengths add up to at most the file's size
(:func:`check_cells`). Each blob's length is checked against its declared shape before
``numpy.frombuffer`` (:func:`decode_array`).
"""

from __future__ import annotations

import contextlib
import functools
import os
import sqlite3
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .._files import open_regular
from ..errors import ProjectFileError, clip, qclip
from .model_table import MODEL_TABLE, PARAMETRIC_SCHEMA

__all__ = [
    "FORMAT",
    "MESH_SCHEMA",
    "SCHEMA",
    "SCHEMA_VERSION",
    "TABLES",
    "check_cells",
    "check_header",
    "connect_ro",
    "decode_array",
    "encode_array",
    "one_row",
    "opened",
    "read_meta",
    "text_cell",
]

FORMAT = "falloff-project"
SCHEMA_VERSION = 2  # the newest this version reads; 2 adds the parametric model (model_table.py)
MESH_SCHEMA = 1  # what a mesh project is saved as, so older falloff versions still open it
_SQLITE_MAGIC = b"SQLite format 3\x00"
_MAX_ELEMENTS = 1 << 31  # per array; larger declared sizes are refused before anything is allocated

#: The tables every project file has (schema 2 adds :data:`~.model_table.MODEL_TABLE`).
SCHEMA = """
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
TABLES = ("meta", "mesh", "rig", "deformers", "blended")

# ------------------------------------------------------------------------------ arrays


def encode_array(arr: np.ndarray, dtype: str) -> bytes:
    """The raw bytes of ``arr`` as ``dtype`` (``"<f8"``, ``"<i8"``), C order: a blob cell."""
    return np.ascontiguousarray(arr, dtype=np.dtype(dtype)).tobytes()


def decode_array(blob: Any, dtype: str, shape: tuple[int, ...], what: str, path: str) -> np.ndarray:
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

# ---------------------------------------------------------------------------------- open


def check_header(path: str) -> int:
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


def connect_ro(path: str, size: int) -> sqlite3.Connection:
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
        for stmt in SCHEMA.split(";"):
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
    missing = [t for t in TABLES if found.get(t, (None,))[0] != "table"]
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


def read_meta(con: sqlite3.Connection, path: str) -> dict[str, Any]:
    """The ``meta`` table, once the schema is exactly the writer's for its version.

    Raises
    ------
    ProjectFileError
        Not a falloff project, a newer or invalid schema version, or any schema object that the
        writer of that version does not create.
    """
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


def one_row(con: sqlite3.Connection, sql: str, what: str, path: str) -> tuple:
    """The one row ``sql`` selects; a table with none or several is damage (:class:`ProjectFileError`)."""
    rows = con.execute(sql).fetchmany(2)
    if len(rows) != 1:
        raise ProjectFileError(f"{path} is damaged: it has {len(rows)} {what} rows, expected one")
    return rows[0]


def text_cell(v: Any, what: str, path: str, limit: int = 1 << 20) -> str:
    """A text cell of at most ``limit`` characters; anything else is damage (:class:`ProjectFileError`)."""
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


def check_cells(con: sqlite3.Connection, path: str, size: int, version: int = MESH_SCHEMA) -> None:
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


@contextlib.contextmanager
def opened(path: str | os.PathLike[str], *, cells: bool = True) -> Iterator[tuple[sqlite3.Connection, dict[str, Any]]]:
    """Open an untrusted project file read-only and check it before any row is read.

    The header against the file's size, a connection that runs nothing from the file, the schema
    against the writer's (:func:`read_meta`) and, with ``cells``, the values' total length against
    the file's size (:func:`check_cells`). SQLite errors and text that is not UTF-8, raised here or
    in the ``with`` body, become :class:`ProjectFileError`.

    Parameters
    ----------
    path : path
    cells : bool
        Check the cell budget (every reader of rows does; the ``meta`` table alone needs not).

    Yields
    ------
    con : sqlite3.Connection
        Closed when the block ends.
    meta : dict
        The ``meta`` table, ``schema_version`` as an int.
    """
    p = os.fspath(path)
    size = check_header(p)
    con = connect_ro(p, size)
    try:
        meta = read_meta(con, p)
        if cells:
            check_cells(con, p, size, meta["schema_version"])
        yield con, meta
    except (sqlite3.DatabaseError, UnicodeDecodeError) as exc:  # text that is not UTF-8 is damage too
        raise ProjectFileError(
            f"{p} is damaged or not a falloff project (SQLite: {exc}); restore it from a backup"
        ) from None
    finally:
        con.close()
