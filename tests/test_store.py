"""The SQLite project file: bit-exact round trips, atomic saves, locking, and clear errors."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from falloff.engine import Deformer, FalloffError, Mesh, ProjectFileError, Rig, Warp, store
from falloff.engine.controls import CurveControl, LatticeControl, MatrixControl, SurfaceControl

from .geometry import grid

REPO = Path(__file__).resolve().parents[1]


def build_rig(version: int = 1) -> Rig:
    """A small rig touching every saved field; ``version`` changes names and regions."""
    v, f, col, _ = grid(9, 7, width=1.0, height=0.75)
    mesh = Mesh(v, f, name="sheet")
    left = Deformer(
        f"left{version}",
        focal=np.flatnonzero(col == 0),
        falloff=np.flatnonzero((col > 0) & (col < 5)),
        metric="edges",
        warp=Warp.bspline(),
        max_weight=0.9,
        min_weight=0.05,
        control=MatrixControl(pivot=(0.0, 0.375, 0.0)).rotate(20.0, (0, 0, 1)).translate((0.1, 0.2, 0.3)),
    )
    right = Deformer(
        "right",
        focal=np.flatnonzero(col == 8 - version),
        falloff=np.flatnonzero((col > 3) & (col < 8 - version)),
        metric="space",
        warp=Warp.custom([[0, 0], [0.3, 0.6], [1, 1]]),
        control=LatticeControl((-0.1, -0.1, -0.1), (1.1, 0.9, 0.1), (3, 2, 2)).move_point((2, 1, 1), (0, 0, 0.2)),
    )
    right.set_offsets([3, 4], [0.1, -0.2])
    right.set_overrides([10], [0.123456789012345678])
    wire = Deformer(
        "wire",
        focal=[31],
        falloff=[22, 23, 30, 32, 39, 40],
        metric="surface",
        control=CurveControl([[0, 0, 0], [1, 0.5, 0]], [[0, 0, 1], [1, 0.5, 0]]),
    )
    patch = Deformer(
        "patch",
        falloff=np.arange(63),
        position=(0.5, 0.3, 0.0),
        control=SurfaceControl([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]),
    )
    rig = Rig(mesh, [left, right, wire, patch], blend="anchor")
    rig.set_color("wire", "#123ABC")
    rig.set_hidden("patch")
    rig.set_locked("right")
    return rig


def same_rig(a: Rig, b: Rig) -> None:
    assert a.mesh.vertices.tobytes() == b.mesh.vertices.tobytes()
    assert a.mesh.faces.tobytes() == b.mesh.faces.tobytes()
    assert a.mesh.name == b.mesh.name
    assert (a.names, a.colors, a.hidden, a.locked, a.blend) == (b.names, b.colors, b.hidden, b.locked, b.blend)
    for da, db in zip(a.deformers, b.deformers, strict=True):
        assert json.dumps(da.to_dict()) == json.dumps(db.to_dict())
        assert da.control == db.control
        assert da.fingerprint() == db.fingerprint()
    assert a.weights().tobytes() == b.weights().tobytes()
    assert a.deform().tobytes() == b.deform().tobytes()


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> tuple[Rig, Path]:
    rig = build_rig()
    path = tmp_path_factory.mktemp("store") / "face.falloff"
    rig.save(path)
    return rig, path


# ---------------------------------------------------------------------------- round trip


def test_round_trip_is_bit_exact(saved):
    rig, path = saved
    back = Rig.open(path)
    assert back.stats["computed"] == 0
    same_rig(rig, back)
    assert back.stats["computed"] == 0  # the saved weights were used, nothing recomputed
    assert not back.can_undo


def test_saved_weights_are_raw_float64_blobs(saved):
    rig, path = saved
    con = sqlite3.connect(path)
    try:
        rows, cols, blob = con.execute("SELECT n_rows, n_cols, weights FROM blended").fetchone()
        assert (rows, cols) == rig.weights().shape
        assert np.frombuffer(blob, "<f8").reshape(rows, cols).tobytes() == rig.weights().tobytes()
        meta = dict(con.execute("SELECT key, value FROM meta"))
        assert meta["format"] == "falloff-project" and meta["schema_version"] == str(store.MESH_SCHEMA)
        specs = [json.loads(s) for (s,) in con.execute("SELECT spec FROM deformers ORDER BY ord")]
        assert [s["name"] for s in specs] == rig.names
    finally:
        con.close()
    w, names = store.read_blended(path)
    assert names == rig.names and w.tobytes() == rig.weights().tobytes()
    assert store.project_info(path)["schema_version"] == store.MESH_SCHEMA  # older falloff opens it


def test_resave_and_edit_after_open(saved, tmp_path):
    rig, path = saved
    back = Rig.open(path)
    back.set_regions("left1", focal=[0, 9])
    back.undo()
    second = tmp_path / "again.falloff"
    back.save(second)
    same_rig(rig, Rig.open(second))


def test_stale_weights_are_recomputed(saved, tmp_path):
    rig, path = saved
    copy = tmp_path / "stale.falloff"
    copy.write_bytes(path.read_bytes())
    con = sqlite3.connect(copy)
    con.execute("UPDATE deformers SET fingerprint = 'old' WHERE name = 'wire'")
    con.commit()
    con.close()
    back = Rig.open(copy)
    assert back.weights().tobytes() == rig.weights().tobytes()
    assert back.stats["computed"] == 1


def test_no_pickle_in_the_engine_files():
    files = sorted((REPO / "engine").rglob("*.py"))
    names = {p.relative_to(REPO / "engine").as_posix() for p in files}
    assert {"store.py", "export.py", "rig.py", "controls/__init__.py", "bake/item.py", "blend.py"} <= names
    for path in files:
        src = path.read_text(encoding="utf-8")
        assert "import pickle" not in src and "allow_pickle=True" not in src, path


# ------------------------------------------------------------------------- overwriting


def test_refuses_to_overwrite_what_is_not_ours(tmp_path):
    rig = build_rig()
    notes = tmp_path / "notes.falloff"
    notes.write_text("my notes")
    with pytest.raises(ProjectFileError, match="refusing to overwrite"):
        rig.save(notes)
    assert notes.read_text() == "my notes"
    rig.save(notes, overwrite=True)
    same_rig(rig, Rig.open(notes))
    # A project from a newer schema is not replaced by an older one either.
    con = sqlite3.connect(notes)
    con.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    con.commit()
    con.close()
    with pytest.raises(ProjectFileError, match="newer"):
        rig.save(notes)
    with pytest.raises(ProjectFileError, match="does not exist"):
        rig.save(tmp_path / "missing" / "x.falloff")


# -------------------------------------------------------------------------- crash safety

CHILD = """
import os, sys, time
sys.path.insert(0, {tests!r})
from test_store_child import build
from falloff.engine import store
rig = build({version})
path, marker, mode = sys.argv[1], sys.argv[2], sys.argv[3]

def hook(tmp):
    with open(marker + ".part", "w") as f:
        f.write(tmp)
    os.replace(marker + ".part", marker)  # the parent sees the marker only once it holds the path
    time.sleep(120)

if mode == "hook":
    store.save_rig(rig, path, _before_replace=hook)
else:
    other = build({version} + 1)
    open(marker, "w").close()
    for i in range(100000):
        store.save_rig(rig if i % 2 else other, path)
"""

CHILD_BUILD = """
import sys
sys.path.insert(0, {repo!r})
from tests.test_store import build_rig as build
"""


def _child(tmp_path: Path, version: int) -> Path:
    (tmp_path / "test_store_child.py").write_text(CHILD_BUILD.format(repo=str(REPO)))
    script = tmp_path / f"child{version}.py"
    script.write_text(CHILD.format(tests=str(tmp_path), version=version))
    return script


def _wait_for(marker: Path, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while not marker.exists():
        if proc.poll() is not None:
            out = proc.stdout.read().decode() if proc.stdout else ""
            raise AssertionError(f"child exited early ({proc.returncode}):\n{out}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            raise AssertionError("child never reached the save")
        time.sleep(0.01)


def _python_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    return env


def test_process_killed_mid_save_leaves_the_old_file(tmp_path):
    old = build_rig(1)
    path = tmp_path / "face.falloff"
    old.save(path)
    before = path.read_bytes()
    marker = tmp_path / "inside-save"
    proc = subprocess.Popen(
        [sys.executable, str(_child(tmp_path, 2)), str(path), str(marker), "hook"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env=_python_env(),
    )
    _wait_for(marker, proc)
    tmp_written = Path(marker.read_text())
    assert tmp_written.exists() and tmp_written.stat().st_size > 0  # the new version was fully written
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert path.read_bytes() == before
    same_rig(old, Rig.open(path))
    # The next save cleans up what the killed one left.
    old.save(path)
    assert not tmp_written.exists()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".face")) == [".face.falloff.lock"]


def test_process_killed_at_random_moments_always_leaves_a_readable_file(tmp_path):
    path = tmp_path / "face.falloff"
    build_rig(1).save(path)
    script = _child(tmp_path, 1)
    versions = {tuple(build_rig(1).names), tuple(build_rig(2).names)}
    rng = np.random.default_rng(11)
    for attempt in range(3):
        marker = tmp_path / f"started{attempt}"
        proc = subprocess.Popen(
            [sys.executable, str(script), str(path), str(marker), "loop"],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            env=_python_env(),
        )
        _wait_for(marker, proc)
        time.sleep(float(rng.uniform(0.05, 0.4)))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        back = Rig.open(path)
        assert tuple(back.names) in versions


def test_two_processes_saving_the_same_file(tmp_path):
    path = tmp_path / "shared.falloff"
    build_rig(1).save(path)
    go = tmp_path / "go"
    code = textwrap.dedent(
        f"""
        import os, sys, time
        sys.path.insert(0, {str(REPO)!r})
        from tests.test_store import build_rig
        from falloff.engine import Rig, store
        rig = build_rig(int(sys.argv[1]))
        open(sys.argv[2], "w").close()
        while not os.path.exists({str(go)!r}):
            time.sleep(0.005)
        for _ in range(10):
            store.save_rig(rig, {str(path)!r})
            Rig.open({str(path)!r})
        print("ok")
        """
    )
    ready = [tmp_path / f"ready{v}" for v in (1, 2)]
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, str(v), str(r)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            env=_python_env(),
        )
        for v, r in zip((1, 2), ready, strict=True)
    ]
    for r, p in zip(ready, procs, strict=True):
        _wait_for(r, p)
    go.touch()  # both start saving at once
    outs = [p.communicate(timeout=120)[0].decode() for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    assert tuple(Rig.open(path).names) in {tuple(build_rig(1).names), tuple(build_rig(2).names)}
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_a_save_waiting_too_long_for_the_lock_gets_a_clear_error(tmp_path):
    path = tmp_path / "busy.falloff"
    rig = build_rig()
    rig.save(path)
    before = path.read_bytes()
    with store.file_lock(str(path), 1.0):  # another writer holds the lock
        t0 = time.monotonic()
        with pytest.raises(ProjectFileError, match="another process"):
            store.save_rig(rig, path, lock_timeout=0.3)
        assert time.monotonic() - t0 >= 0.3
    assert path.read_bytes() == before
    rig.save(path)  # lock released: fine again


# ---------------------------------------------------------------------------- bad files


def _sql(*statements):
    def mutate(path: Path) -> None:
        con = sqlite3.connect(path)
        for s in statements:
            con.execute(s)
        con.commit()
        con.close()

    return mutate


def _bytes(fn):
    def mutate(path: Path) -> None:
        path.write_bytes(fn(path.read_bytes()))

    return mutate


def _other_sqlite(path: Path) -> None:
    path.unlink()
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE songs (title TEXT)")
    con.commit()
    con.close()


def _corrupt_schema_page(data: bytes) -> bytes:
    b = bytearray(data)
    b[100:1000] = os.urandom(900)
    return bytes(b)


def _view_instead_of_table(path: Path) -> None:
    _sql(
        "ALTER TABLE deformers RENAME TO d2",
        "CREATE VIEW deformers AS SELECT * FROM d2",
    )(path)


BAD_FILES = {
    "empty": (_bytes(lambda b: b""), "empty"),
    "text": (_bytes(lambda b: b"hello, this is a text file\n" * 10), "not an SQLite"),
    "tiny truncation": (_bytes(lambda b: b[:50]), "truncated"),
    "half truncation": (_bytes(lambda b: b[: len(b) // 2]), "truncated"),
    "last page missing": (_bytes(lambda b: b[:-4096]), "truncated"),
    "odd size": (_bytes(lambda b: b + b"xyz"), "truncated or damaged"),
    "schema page garbage": (_bytes(_corrupt_schema_page), "damaged|not a falloff"),
    "other sqlite": (_other_sqlite, "not a falloff project"),
    "other format": (_sql("UPDATE meta SET value = 'spreadsheet' WHERE key = 'format'"), "not a falloff project"),
    "newer schema": (_sql("UPDATE meta SET value = '3' WHERE key = 'schema_version'"), "newer falloff"),
    "schema not a number": (_sql("UPDATE meta SET value = 'two' WHERE key = 'schema_version'"), "not a number"),
    "missing table": (_sql("DROP TABLE blended"), "lacks the blended"),
    "view": (_view_instead_of_table, "lacks the deformers"),
    "huge declared size": (_sql("UPDATE mesh SET n_vertices = 1000000000000"), "more than falloff reads"),
    "negative size": (_sql("UPDATE mesh SET n_faces = -3"), "invalid declared size"),
    "size as text": (_sql("UPDATE mesh SET n_vertices = 'many'"), "invalid declared size"),
    "vertices as text": (_sql("UPDATE mesh SET vertices = 'abc'"), "not a binary blob"),
    "short blob": (_sql("UPDATE mesh SET vertices = zeroblob(24)"), "should hold"),
    "faces out of range": (
        _sql("UPDATE mesh SET faces = CAST(x'FFFFFFFFFFFFFF7F' || substr(faces, 9) AS BLOB)"),
        "stored mesh is invalid",
    ),
    "nan vertices": (
        _sql("UPDATE mesh SET vertices = CAST(x'000000000000F87F' || substr(vertices, 9) AS BLOB)"),
        "stored mesh is invalid",
    ),
    "two mesh rows": (  # only a table of another definition can hold two: refused by the schema check
        _sql(
            "DROP TABLE mesh",
            "CREATE TABLE mesh (id, name, n_vertices, n_faces, vertices, faces)",
            "INSERT INTO mesh VALUES (0, 'a', 0, 0, x'', x'')",
            "INSERT INTO mesh VALUES (1, 'b', 0, 0, x'', x'')",
        ),
        "table 'mesh' whose definition is not the one falloff writes",
    ),
    "bad blend": (_sql("UPDATE rig SET blend = 'mix'"), "unknown blend"),
    "spec not json": (_sql("UPDATE deformers SET spec = '{' WHERE ord = 0"), "cannot be read"),
    "spec a list": (_sql("UPDATE deformers SET spec = '[1, 2]' WHERE ord = 0"), "cannot be read|malformed"),
    "spec deep nesting": (
        _sql("UPDATE deformers SET spec = '" + "[" * 100000 + "' WHERE ord = 0"),
        "cannot be read|malformed",
    ),
    "spec wrong types": (
        _sql("""UPDATE deformers SET spec = '{"name": "left1", "focal": "abc"}' WHERE ord = 0"""),
        "cannot be read|malformed",
    ),
    "spec bad metric": (
        _sql("""UPDATE deformers SET spec = '{"name": "left1", "metric": "telepathy"}'
                               WHERE ord = 0"""),
        "cannot be read|malformed",
    ),
    "spec bad control": (
        _sql("""UPDATE deformers SET spec = '{"name": "left1", "control": {"kind": "x"}}'
                                WHERE ord = 0"""),
        "cannot be read|malformed",
    ),
    "spec name mismatch": (_sql("""UPDATE deformers SET spec = '{"name": "other"}' WHERE ord = 0"""), "describes"),
    "duplicate names": (
        _sql("UPDATE deformers SET spec = replace(spec, '\"right\"', '\"left1\"'), name = 'x' WHERE name = 'right'"),
        "describes|cannot be added",
    ),
    "spec index out of range": (
        _sql("""UPDATE deformers SET spec = '{"name": "left1", "falloff": [0, 63]}'
                                       WHERE ord = 0"""),
        "mesh has vertices 0..62",
    ),
    "hidden not a flag": (_sql("UPDATE deformers SET hidden = 'yes'"), "expected 0 or 1"),
    "weights wrong length": (_sql("UPDATE deformers SET weights = zeroblob(8)"), "should hold"),
    "colour not text": (_sql("UPDATE deformers SET color = x'00'"), "must be text"),
    "text not utf-8": (_sql("UPDATE mesh SET name = CAST(x'FFFE' AS TEXT)"), "damaged"),
}


@pytest.mark.parametrize("case", list(BAD_FILES), ids=list(BAD_FILES))
def test_broken_files_give_clear_errors(saved, tmp_path, case):
    _, good = saved
    mutate, match = BAD_FILES[case]
    path = tmp_path / "broken.falloff"
    path.write_bytes(good.read_bytes())
    mutate(path)
    with pytest.raises(ProjectFileError, match=match) as info:
        Rig.open(path)
    assert isinstance(info.value, FalloffError) and isinstance(info.value, OSError)
    assert str(path) in str(info.value)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(ProjectFileError, match="no such project file"):
        Rig.open(tmp_path / "nope.falloff")
    with pytest.raises(ProjectFileError, match="folder"):
        Rig.open(tmp_path)
