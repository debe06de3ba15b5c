"""A corpus of hostile files and peers, generated in the tests (nothing is committed as a blob).

Each builder writes one file (or sets up one peer) of a class the hardening of issue 14 covers:
SQL in the schema, sidecar files, special files, symlink loops, declared-size bombs, truncation,
encoding, name collisions and unanswered network peers. ``SQL_CASES`` maps a case name to its
builder; a builder takes a folder and returns the path to hand to falloff.

The two sound projects everything starts from: :func:`base_rig` (two deformers, every metric
cheap) and :func:`controlled_rig` (a control and a custom warp stored as well).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import socket
import sqlite3
import threading
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
from falloff.engine import Deformer, FalloffError, Mesh, Rig, Warp
from falloff.engine.controls import MatrixControl

from ..geometry import grid

N = 6  # the base project's grid is N x N vertices


def base_rig(name: str = "sheet") -> Rig:
    """A small project: a 6 x 6 grid, two deformers, every metric cheap."""
    v, f, col, row = grid(N, N)
    rig = Rig(Mesh(v, f, name=name))
    rig.add(Deformer("a", focal=col < 1, falloff=(col >= 1) & (col < 4), metric="edges"))
    rig.add(Deformer("b", focal=row > 4, falloff=(row > 1) & (row <= 4), metric="space"))
    return rig


def controlled_rig() -> Rig:
    """The same 6 x 6 grid; deformer "a" moves with a matrix control, "b" has a custom warp."""
    v, f, _col, _row = grid(N, N)
    rig = Rig(Mesh(v, f))
    rig.add(Deformer("a", focal=[0], falloff=range(1, 15), control=MatrixControl().translate((0, 0, 1))))
    rig.add(Deformer("b", focal=[35], falloff=range(20, 34), warp=Warp.custom([[0, 0], [0.5, 0.2], [1, 1]])))
    return rig


def open_checked(path: str | os.PathLike[str]) -> Rig | None:
    """Open a project that may be hostile: None when it raises a FalloffError (the one allowed
    failure), else the rig, after checking that its blended weights are finite and in [0, 1] and
    its deformed points finite (AssertionError otherwise). The check every fuzzer of project files
    makes (tests/hardening/test_fuzz.py, fuzz_atheris.py)."""
    try:
        rig = Rig.open(path)
    except FalloffError:
        return None
    W = rig.weights()
    if not (np.isfinite(W).all() and W.min(initial=0) >= 0 and W.max(initial=0) <= 1 + 1e-12):
        raise AssertionError(f"blended weights outside [0, 1] or not finite: {W.min(initial=0)}..{W.max(initial=0)}")
    if not np.isfinite(rig.deform()).all():
        raise AssertionError("deformed points not finite")
    return rig


def base_project(folder: Path, name: str = "base.falloff") -> Path:
    """:func:`base_rig` saved as ``folder / name``."""
    p = folder / name
    base_rig().save(p)
    return p


def _edit(folder: Path, *sql: str) -> Path:
    """The base project with SQL run on it (as a database viewer or an attacker would)."""
    p = base_project(folder, "x.falloff")
    con = sqlite3.connect(p)
    for s in sql:
        con.execute(s)
    con.commit()
    con.execute("VACUUM")
    con.close()
    return p


_MESH_COLUMNS = "id, name, n_vertices, n_faces, faces"
_DEF_COLUMNS = "ord, name, spec, color, hidden, locked, fingerprint, n_weights"


def generated_vertices(folder: Path) -> Path:
    """The mesh table re-created with vertices GENERATED AS zeroblob(999999999): 2 GB per read."""
    return _edit(
        folder,
        "ALTER TABLE mesh RENAME TO m2",
        "CREATE TABLE mesh (id INTEGER PRIMARY KEY CHECK (id = 0), name TEXT NOT NULL, n_vertices INTEGER NOT NULL,"
        " n_faces INTEGER NOT NULL, vertices BLOB GENERATED ALWAYS AS (zeroblob(999999999)) VIRTUAL,"
        " faces BLOB NOT NULL)",
        f"INSERT INTO mesh ({_MESH_COLUMNS}) SELECT {_MESH_COLUMNS} FROM m2",
        "DROP TABLE m2",
    )


def unkeyed_deformers(folder: Path) -> Path:
    """deformers without ord as its key, every row's weights a generated zeroblob(9e8): sorting
    them by ord builds every row (77 s and a MemoryError before issue 14)."""
    return _edit(
        folder,
        "ALTER TABLE deformers RENAME TO d2",
        "CREATE TABLE deformers (ord INTEGER, name TEXT, spec TEXT, color TEXT, hidden INTEGER, locked INTEGER,"
        " fingerprint TEXT, n_weights INTEGER, weights BLOB GENERATED ALWAYS AS (zeroblob(900000000)) VIRTUAL)",
        f"INSERT INTO deformers ({_DEF_COLUMNS}) SELECT {_DEF_COLUMNS} FROM d2",
        "DROP TABLE d2",
    )


def default_expression(folder: Path) -> Path:
    """A column whose DEFAULT is an expression, added by rewriting the schema text."""
    p = base_project(folder, "x.falloff")
    con = sqlite3.connect(p)
    con.execute("PRAGMA writable_schema=ON")
    con.execute(
        "UPDATE sqlite_master SET sql = replace(sql, 'blend TEXT NOT NULL', "
        "'blend TEXT NOT NULL DEFAULT (zeroblob(900000000))') WHERE name = 'rig'"
    )
    con.commit()
    con.close()
    return p


SQL_CASES: dict[str, Callable[[Path], Path]] = {
    "generated-vertices": generated_vertices,
    "unkeyed-deformers-zeroblob": unkeyed_deformers,
    "default-expression": default_expression,
    "view": lambda d: _edit(d, "ALTER TABLE blended RENAME TO b2", "CREATE VIEW blended AS SELECT * FROM b2"),
    "trigger": lambda d: _edit(d, "CREATE TRIGGER t AFTER INSERT ON meta BEGIN DELETE FROM mesh; END"),
    "extra-table": lambda d: _edit(d, "CREATE TABLE evil (x)"),
    "extra-index": lambda d: _edit(d, "CREATE INDEX i ON deformers (spec)"),
    "extra-column": lambda d: _edit(d, "ALTER TABLE rig ADD COLUMN note TEXT"),
}


# ------------------------------------------------------------------------------------ sidecars


def viewer_wal(path: Path) -> sqlite3.Connection:
    """Put ``path`` in WAL mode with a change pending in its -wal, as an open database viewer does.

    Returns the viewer's connection (still open: closing it would checkpoint the change).
    """
    con = sqlite3.connect(path, isolation_level=None)
    con.execute("PRAGMA journal_mode=WAL")
    con.execute("PRAGMA wal_autocheckpoint=0")
    con.execute("UPDATE mesh SET name = 'the viewer'")
    con.execute("UPDATE rig SET blend = 'none'")
    assert os.path.getsize(f"{path}-wal") > 0
    return con


HOT_JOURNAL = """
import os, signal, sqlite3, sys
con = sqlite3.connect(sys.argv[1], isolation_level=None)
con.execute("PRAGMA journal_mode=DELETE")
con.execute("PRAGMA cache_size=1")  # spill to the file: the journal must hold the old pages
con.execute("BEGIN IMMEDIATE")
con.execute("UPDATE mesh SET name = 'half-written'")
con.execute("UPDATE deformers SET spec = spec || ' '")
os.kill(os.getpid(), signal.SIGKILL)  # dies mid-transaction: a hot journal stays beside the file
"""


# -------------------------------------------------------------------------------- special files


def fifo(folder: Path, name: str) -> Path:
    p = folder / name
    os.mkfifo(p)
    return p


def symlink_loop_tree(folder: Path, loops: int = 1) -> Path:
    """``d/p.falloff`` and ``loops`` links back up the tree (``d/l0 -> .``, ``d/l1 -> ..``)."""
    d = folder / "d"
    d.mkdir()
    base_rig().save(d / "p.falloff")
    targets = [".", "..", "."]
    for k in range(loops):
        os.symlink(targets[k % len(targets)], d / f"l{k}")
    return d


# ---------------------------------------------------------------------------- declared-size bombs


def npz_bomb(folder: Path, n_vertices: int = 400_000_000) -> Path:
    """A ~0.5 MB .npz whose 'weights' header declares (n_vertices, 2) float64 (6.4 GB)."""
    p = folder / "bomb.npz"
    header = {"descr": "<f8", "fortran_order": False, "shape": (n_vertices, 2)}
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as z:
        with z.open("weights.npy", "w", force_zip64=True) as f:
            f.write(buf.getvalue())
            zeros = b"\0" * (1 << 20)
            for _ in range(64):  # 64 MB of zeros compress to ~64 KB: far less than declared
                f.write(zeros)
        nb = io.BytesIO()
        np.save(nb, np.array(["a", "b"]))
        z.writestr("names.npy", nb.getvalue())
    return p


def json_bomb(folder: Path) -> Path:
    p = folder / "bomb.json"
    doc = {"format": "falloff-weights", "version": 1, "n_vertices": 10**13, "deformers": ["a"], "weights": {"a": []}}
    p.write_text(json.dumps(doc))
    return p


def maya_bomb(folder: Path) -> Path:
    """2 KB of Maya XML declaring a 100,000,000-vertex shape and a few influences."""
    p = folder / "bomb.xml"
    ws = "".join(
        f'<weights deformer="s" source="j{k}" shape="s" size="1"><point index="0" value="1"/></weights>'
        for k in range(20)
    )
    p.write_text(f'<?xml version="1.0"?><deformerWeight><shape name="s" size="100000000"/>{ws}</deformerWeight>')
    return p


def ply_bomb(folder: Path) -> Path:
    p = folder / "bomb.ply"
    p.write_bytes(
        b"ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\nproperty float y\n"
        b"property float z\nelement face 1000000000\nproperty list uchar int vertex_indices\nend_header\n"
        b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"
    )
    return p


# ------------------------------------------------------------------------------- network peers


@contextlib.contextmanager
def peer(kind: str) -> Iterator[str]:
    """A TCP peer on localhost that is not a Dask scheduler; yields its ``tcp://`` address.

    ``"silent"`` accepts and never answers; ``"http"`` answers only after a request (as an HTTP
    server does); ``"junk"`` greets at once with an HTTP response, whose first 8 bytes read as a
    Dask frame length are 3 EiB.
    """
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    srv.settimeout(0.2)
    stop = threading.Event()
    conns: list[socket.socket] = []

    def serve() -> None:
        while not stop.is_set():
            try:
                c, _ = srv.accept()
            except OSError:
                continue
            conns.append(c)
            if kind == "junk":
                c.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
            elif kind == "http":
                c.settimeout(30)
                with contextlib.suppress(OSError):
                    if c.recv(1 << 16):
                        c.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    finally:
        stop.set()
        t.join(5)
        for c in conns:
            c.close()
        srv.close()
