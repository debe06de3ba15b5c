"""Project data is never lost: killed saves, concurrent saves, hostile and corrupted files.

- A writer killed (SIGKILL) at random moments, many times: the file always opens, and holds
  either the last version whose save returned or the one being written, never a mix.
- Two processes saving the same file while a third reads it: every read opens a whole version,
  both writers succeed (the later one waits for the lock), or a writer that cannot get the lock
  in time gets a clear error and the file is untouched.
- Hostile or corrupted files (wrong types, huge declared sizes, SQL-like strings, a future
  schema, views, triggers and extra tables, pickle payloads) give a clear ProjectFileError and run no code.

The kill and concurrency drivers run in a fresh Python process that forks its writers, so each
kill costs milliseconds, not an interpreter start.
"""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from falloff.engine import Deformer, FalloffError, Mesh, ProjectFileError, Rig, Warp
from falloff.engine.controls import MatrixControl

from .geometry import grid

REPO = Path(__file__).resolve().parents[1]
KILLS = 30

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="the drivers fork their writers")


def _run(code: str, *args: str, timeout: float = 120.0) -> dict:
    """Run a driver script in a fresh interpreter; it prints one JSON line with its findings."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


COMMON = """
import json, os, signal, struct, sys, time, warnings
import numpy as np
from falloff.engine import Deformer, Mesh, Rig, Warp, store
from falloff.engine.controls import MatrixControl
from tests.geometry import grid

def build():
    v, f, col, row = grid(40, 40)
    rig = Rig(Mesh(v, f, name="sheet"))
    rig.add(Deformer("a0", focal=col < 3, falloff=(col >= 3) & (col < 20), metric="edges", warp=Warp.cubic(),
                     control=MatrixControl().translate((0, 0, 1))))
    rig.add(Deformer("b0", focal=row < 3, falloff=(row >= 3) & (row < 25), metric="space"))
    rig.add(Deformer("c0", focal=col > 36, falloff=(col > 20) & (col <= 36), metric="surface"))
    rig.weights()  # computed before any fork: the writers only serialize
    return rig

def version(rig, k):
    # Version k lives in two rows of one table and in another table: a torn save would mix them.
    rig.rename(0, f"a{k}")
    rig.rename(1, f"b{k}")
    rig.set_color(2, "#%06x" % (k * 7919 % 0xFFFFFF))
    rig.blend = "normalize" if k % 2 else "anchor"

def check(path, W):
    back = Rig.open(path)
    a, b = back.names[0], back.names[1]
    k = int(a[1:])
    assert b == f"b{k}", (a, b)
    assert back.colors[2].lower() == "#%06x" % (k * 7919 % 0xFFFFFF), (k, back.colors)
    assert back.blend == ("normalize" if k % 2 else "anchor")
    assert np.array_equal(back.raw_weights(), W)  # the painted data is all there
    assert back.stats["computed"] == 0  # ...and came from the file, not recomputed
    return k
"""

KILL_DRIVER = (
    COMMON
    + """
path, kills, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
rng = np.random.default_rng(seed)
rig = build()
W = rig.raw_weights().copy()
version(rig, 0)
rig.save(path)
k_file = 0
report = {"kills": 0, "saves_done": 0, "file_was_new": 0, "file_was_old": 0, "bad": []}
for i in range(kills):
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the writer: save versions k_file + 1, + 2, ... until killed
        os.close(r)
        k = k_file
        while True:
            k += 1
            version(rig, k)
            store.save_rig(rig, path)
            os.write(w, struct.pack("<q", k))
    os.close(w)
    time.sleep(float(rng.uniform(0.0, 0.3)))
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)
    data = b""
    while chunk := os.read(r, 65536):
        data += chunk
    os.close(r)
    done = [struct.unpack("<q", data[j:j + 8])[0] for j in range(0, len(data) - len(data) % 8, 8)]
    last_done = done[-1] if done else k_file
    try:
        k = check(path, W)
    except Exception as exc:
        report["bad"].append(f"kill {i}: {type(exc).__name__}: {exc}")
        break
    if k not in (last_done, last_done + 1):
        report["bad"].append(f"kill {i}: file holds version {k}, last finished save was {last_done}")
    report["file_was_new" if k == last_done + 1 else "file_was_old"] += 1
    report["kills"] += 1
    report["saves_done"] += len(done)
    k_file = k
# After the kills a normal save works at once and leaves no temporary files behind.
t0 = time.monotonic()
version(rig, k_file + 1)
store.save_rig(rig, path, lock_timeout=5)
report["save_after_s"] = time.monotonic() - t0
report["leftovers"] = sorted(n for n in os.listdir(os.path.dirname(path)) if n.endswith(".tmp"))
report["final"] = check(path, W)
print(json.dumps(report))
"""
)


@pytest.mark.slow
def test_writer_killed_at_random_moments_never_loses_the_project(tmp_path):
    path = tmp_path / "face.falloff"
    rep = _run(KILL_DRIVER, str(path), str(KILLS), "7")
    assert rep["bad"] == []
    assert rep["kills"] == KILLS  # every kill was followed by a file that opened, whole
    assert rep["saves_done"] > 0  # the writers really were saving when killed
    assert rep["leftovers"] == [] and rep["save_after_s"] < 5
    assert rep["final"] >= rep["saves_done"]


CONCURRENT_DRIVER = (
    COMMON
    + """
path, rounds = sys.argv[1], int(sys.argv[2])
rig = build()
W = rig.raw_weights().copy()
version(rig, 0)
rig.save(path)
go_r, go_w = os.pipe()
pids = []
for who in (1, 2):
    pid = os.fork()
    if pid == 0:
        os.close(go_w)
        os.read(go_r, 1)  # start together
        status = 0
        try:
            for j in range(rounds):
                version(rig, who * 100000 + j)
                store.save_rig(rig, path, lock_timeout=60)
        except Exception as exc:
            print(f"writer {who}: {type(exc).__name__}: {exc}", file=sys.stderr)
            status = 1
        os._exit(status)
    pids.append(pid)
os.close(go_r)
os.write(go_w, b"gg")
reads, seen, bad = 0, set(), []
alive, codes = set(pids), {}
while alive:
    try:
        seen.add(check(path, W) // 100000)
        reads += 1
    except Exception as exc:
        bad.append(f"{type(exc).__name__}: {exc}")
    for p in list(alive):
        done, status = os.waitpid(p, os.WNOHANG)
        if done:
            codes[p] = os.waitstatus_to_exitcode(status)
            alive.discard(p)
codes = [codes[p] for p in pids]
print(json.dumps({"reads": reads, "writers_seen": sorted(seen), "bad": bad, "codes": codes,
                  "final": check(path, W)}))
"""
)


@pytest.mark.slow
def test_two_writers_and_a_reader_on_one_file(tmp_path):
    path = tmp_path / "shared.falloff"
    rep = _run(CONCURRENT_DRIVER, str(path), "12")
    assert rep["bad"] == [], rep["bad"][:3]
    assert rep["codes"] == [0, 0]  # both writers saved every round: the later one waited
    assert rep["reads"] > 3
    final = rep["final"]
    assert final // 100000 in (1, 2) and final % 100000 == 11  # the last save of one of the writers
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


LOCK_HOLDER = """
import sys, time
from falloff.engine import store
with store.file_lock(sys.argv[1], 5.0):
    print("locked", flush=True)
    time.sleep(float(sys.argv[2]))
"""


@pytest.mark.slow
def test_a_writer_that_cannot_get_the_lock_gets_a_clear_error(tmp_path):
    path = tmp_path / "busy.falloff"
    rig = _rig()
    rig.save(path)
    before = path.read_bytes()
    env = dict(os.environ, PYTHONPATH=str(REPO))
    holder = subprocess.Popen([sys.executable, "-c", LOCK_HOLDER, str(path), "1.5"], stdout=subprocess.PIPE, env=env)
    try:
        assert holder.stdout.readline().strip() == b"locked"
        from falloff.engine import store

        with pytest.raises(ProjectFileError, match="another process.*try again"):
            store.save_rig(rig, path, lock_timeout=0.3)
        assert path.read_bytes() == before  # untouched
        rig.rename(0, "waited")
        store.save_rig(rig, path, lock_timeout=30)  # waits for the holder, then saves
        assert Rig.open(path).names[0] == "waited"
    finally:
        holder.kill()
        holder.wait()


# ------------------------------------------------------------------------------ hostile files


def _rig() -> Rig:
    v, f, col, row = grid(6, 6)
    rig = Rig(Mesh(v, f))
    rig.add(Deformer("a", focal=[0], falloff=range(1, 15), control=MatrixControl().translate((0, 0, 1))))
    rig.add(Deformer("b", focal=[35], falloff=range(20, 34), warp=Warp.custom([[0, 0], [0.5, 0.2], [1, 1]])))
    return rig


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("projects") / "base.falloff"
    _rig().save(p)
    return p


def _dup_names(con):
    con.execute("ALTER TABLE deformers RENAME TO d2")
    con.execute("CREATE TABLE deformers AS SELECT * FROM d2")
    con.execute("DROP TABLE d2")
    con.execute("UPDATE deformers SET name='a', spec=json_set(spec,'$.name','a') WHERE ord=1")


def _view(con):
    con.execute("ALTER TABLE deformers RENAME TO d2")
    con.execute(
        "CREATE VIEW deformers AS SELECT ord, name, load_extension('/tmp/evil') AS spec, color, hidden, locked, "
        "fingerprint, n_weights, weights FROM d2"
    )


def _many(con):
    con.executemany(
        "INSERT INTO deformers SELECT ?, ?, json_set(spec,'$.name',?), color, hidden, locked, fingerprint, "
        "n_weights, weights FROM deformers WHERE ord=0",
        [(i, f"n{i}", f"n{i}") for i in range(2, 600)],
    )


# A protocol-0 pickle that would run os.system if anything unpickled it (built by hand: no pickle here).
PICKLE_PAYLOAD = b"cos\nsystem\n(S'touch /tmp/falloff-pwned'\ntR."

SPEC = "UPDATE deformers SET spec=json_set(spec, ?, json(?)) WHERE ord=0"
HOSTILE = {
    # (sql or callable, params, words in the error; None: opens, documented)
    "future-schema": ("UPDATE meta SET value='99' WHERE key='schema_version'", (), ("newer", "upgrade")),
    "schema-not-a-number": ("UPDATE meta SET value='x' WHERE key='schema_version'", (), ("not a number",)),
    "schema-huge": ("UPDATE meta SET value='9999999999999999999999' WHERE key='schema_version'", (), ("newer",)),
    "schema-zero": ("UPDATE meta SET value='0' WHERE key='schema_version'", (), ("invalid schema",)),
    "not-our-format": ("UPDATE meta SET value='other' WHERE key='format'", (), ("not a falloff project",)),
    "no-meta": ("DROP TABLE meta", (), ("not a falloff project",)),
    "huge-vertex-count": ("UPDATE mesh SET n_vertices=4000000000000", (), ("more than falloff reads",)),
    "huge-face-count": ("UPDATE mesh SET n_faces=9223372036854775807", (), ("more than falloff reads",)),
    "negative-count": ("UPDATE mesh SET n_vertices=-5", (), ("invalid declared size",)),
    "count-is-text": ("UPDATE mesh SET n_vertices='abc'", (), ("invalid declared size",)),
    "count-is-real": ("UPDATE mesh SET n_vertices=3.5", (), ("invalid declared size",)),
    "vertices-text": ("UPDATE mesh SET vertices='hello'", (), ("not a binary blob",)),
    "vertices-short": ("UPDATE mesh SET vertices=zeroblob(10)", (), ("should hold", "damaged")),
    "vertices-nan": ("UPDATE mesh SET vertices=?", (np.full((36, 3), np.nan).tobytes(),), ("nan",)),
    "faces-out-of-range": ("UPDATE mesh SET faces=?", (np.full((50, 3), 99, np.int64).tobytes(),), ("vertex 99",)),
    "vertices-pickle": ("UPDATE mesh SET vertices=?", (PICKLE_PAYLOAD,), ("should hold",)),
    "weights-pickle": ("UPDATE deformers SET weights=? WHERE ord=0", (PICKLE_PAYLOAD,), ("should hold",)),
    "spec-pickle": ("UPDATE deformers SET spec=? WHERE ord=0", (PICKLE_PAYLOAD.decode(),), ("cannot be read",)),
    "name-huge": ("UPDATE deformers SET name=? WHERE ord=0", ("x" * 2_000_000,), ("characters long",)),
    "spec-not-json": ("UPDATE deformers SET spec='{not json' WHERE ord=0", (), ("cannot be read",)),
    "spec-a-list": ("UPDATE deformers SET spec='[1,2]' WHERE ord=0", (), ("cannot be read",)),
    "spec-deeply-nested": ("UPDATE deformers SET spec=? WHERE ord=0", ("[" * 100000 + "]" * 100000,), ("deformer",)),
    "focal-index-huge": (SPEC, ("$.focal", "[99999999999]"), ("99999999999", "0..35")),
    "focal-strings": (SPEC, ("$.focal", '["a"]'), ("integers",)),
    "focal-nested": (SPEC, ("$.focal", "[[1,2],[3]]"), ("deformer 'a'",)),
    "focal-object": (SPEC, ("$.focal", '{"a":1}'), ("integers",)),
    "focal-fractional": (SPEC, ("$.focal", "[1.5]"), ("integers",)),
    "metric-shell": (SPEC, ("$.metric", '"rm -rf /"'), ("unknown metric",)),
    "metric-number": (SPEC, ("$.metric", "3"), ("unknown metric",)),
    "warp-one-point": (SPEC, ("$.warp", '{"kind":"custom","points":[[0,5]]}'), ("warp",)),
    "warp-string": (SPEC, ("$.warp", '"x"'), ("warp",)),
    "warp-eval": (SPEC, ("$.warp", '{"kind":"__import__(\'os\')"}'), ("unknown warp",)),
    "limit-string": (SPEC, ("$.max_weight", '"x"'), ("deformer 'a'",)),
    "limit-list": (SPEC, ("$.max_weight", "[1]"), ("deformer 'a'",)),
    "limit-out-of-range": (SPEC, ("$.max_weight", "7"), ("max_weight",)),
    "name-not-text": (SPEC, ("$.name", "5"), ("name",)),
    "row-name-differs": (SPEC, ("$.name", '"zzz"'), ("describes",)),
    "offsets-strings": (SPEC, ("$.offsets", '[[1],["x"]]'), ("deformer 'a'",)),
    "offsets-three-lists": (SPEC, ("$.offsets", "[[1],[2],[3]]"), ("offsets",)),
    "offsets-out-of-range": (SPEC, ("$.offsets", "[[1000],[0.5]]"), ("1000",)),
    "overrides-out-of-range": (SPEC, ("$.overrides", "[[1000],[0.5]]"), ("1000",)),
    "position-two-numbers": (SPEC, ("$.position", "[1,2]"), ("position",)),
    "control-unknown": (SPEC, ("$.control", '{"kind":"__import__"}'), ("unknown control",)),
    "control-string": (SPEC, ("$.control", '"os.system"'), ("control",)),
    "control-bad-matrix": (SPEC, ("$.control", '{"kind":"matrix","matrix":"x"}'), ("matrix",)),
    "control-huge-lattice": (SPEC, ("$.control", '{"kind":"lattice","shape":[100000,100000,100000]}'), ("lattice",)),
    "weights-text": ("UPDATE deformers SET weights='x' WHERE ord=0", (), ("not a binary blob",)),
    "weights-short": ("UPDATE deformers SET weights=zeroblob(8) WHERE ord=0", (), ("should hold",)),
    "weight-count-wrong": ("UPDATE deformers SET n_weights=3 WHERE ord=0", (), ("3 weights for 36",)),
    "hidden-2": ("UPDATE deformers SET hidden=2 WHERE ord=0", (), ("expected 0 or 1",)),
    "hidden-text": ("UPDATE deformers SET hidden='yes' WHERE ord=0", (), ("expected 0 or 1",)),
    "colour-not-a-colour": ("UPDATE deformers SET color='red; DROP TABLE mesh' WHERE ord=0", (), ("colour",)),
    "colour-blob": ("UPDATE deformers SET color=x'00ff' WHERE ord=0", (), ("colour must be text",)),
    # only a deformers table without UNIQUE(name) can hold two equal names: the schema check refuses it
    "duplicate-names": (_dup_names, (), ("table 'deformers' whose definition is not the one falloff writes",)),
    "blend-unknown": ("UPDATE rig SET blend='x'", (), ("unknown blend mode",)),
    "blend-blob": ("UPDATE rig SET blend=x'00'", (), ("must be text",)),
    "name-not-utf8": ("UPDATE deformers SET name=CAST(x'ff8b41' AS TEXT) WHERE ord=0", (), ("damaged", "utf-8")),
    "format-not-utf8": ("UPDATE meta SET value=CAST(x'c3' AS TEXT) WHERE key='format'", (), ("damaged", "utf-8")),
    "no-mesh-row": ("DELETE FROM mesh", (), ("0 mesh rows",)),
    "no-deformers-table": ("DROP TABLE deformers", (), ("lacks the deformers",)),
    "view-instead-of-table": (_view, (), ("lacks the deformers",)),
    # documented results: these open
    "sql-like-name": (
        "UPDATE deformers SET name=?, spec=json_set(spec,'$.name',?) WHERE ord=0",
        ("a'); DROP TABLE mesh; --",) * 2,
        None,
    ),
    "unicode-and-nul-name": (
        "UPDATE deformers SET name=?, spec=json_set(spec,'$.name',?) WHERE ord=0",
        ("brow \u202e\x00 😀",) * 2,
        None,
    ),
    "weights-nan-recomputed": ("UPDATE deformers SET weights=? WHERE ord=0", (np.full(36, np.nan).tobytes(),), None),
    "weights-above-1-recomputed": ("UPDATE deformers SET weights=? WHERE ord=0", (np.full(36, 5.0).tobytes(),), None),
    # the schema must be exactly the writer's (issue 14): objects falloff never writes are refused
    "trigger-refused": ("CREATE TRIGGER t AFTER INSERT ON meta BEGIN DELETE FROM mesh; END", (), ("trigger 't'",)),
    "extra-table-refused": ("CREATE TABLE evil (x)", (), ("table 'evil' which falloff never writes",)),
    "600-deformers": (_many, (), None),
    "5000-meta-rows": (
        lambda c: c.executemany("INSERT INTO meta VALUES (?,?)", [(f"k{i}", "v") for i in range(5000)]),
        (),
        None,
    ),
}


@pytest.mark.parametrize("case", list(HOSTILE), ids=list(HOSTILE))
def test_hostile_project_files(base, tmp_path, case):
    sql, params, words = HOSTILE[case]
    p = tmp_path / "x.falloff"
    shutil.copy(base, p)
    con = sqlite3.connect(p)
    if callable(sql):
        sql(con)
    else:
        con.execute(sql, params)
    con.commit()
    con.close()
    before = p.read_bytes()
    if words is None:
        rig = Rig.open(p)
        W = rig.weights()
        assert np.isfinite(W).all() and W.min() >= 0 and W.max() <= 1
        if case.startswith("weights-"):
            ref = _rig().raw_weights()
            assert np.allclose(rig.raw_weights(), ref)  # bad stored weights are recomputed, not used
        if case == "sql-like-name":
            assert rig.names[0] == "a'); DROP TABLE mesh; --"
            rig.save(p)  # and round-trips
            assert Rig.open(p).names[0] == "a'); DROP TABLE mesh; --"
    else:
        with pytest.raises(ProjectFileError) as info:
            Rig.open(p)
        msg = str(info.value).lower()
        assert str(p).lower() in msg  # says which file
        for w in words:
            assert w.lower() in msg, (w, msg)
        assert p.read_bytes() == before  # opening never writes
    assert not os.path.exists("/tmp/falloff-pwned")


def test_raw_bytes_that_are_not_utf8(base, tmp_path):
    # Found by atheris: a non-UTF-8 byte in a text the opener reads escaped as UnicodeDecodeError.
    p = tmp_path / "x.falloff"
    data = base.read_bytes()
    assert data.count(b"falloff-project") == 1
    p.write_bytes(data.replace(b"falloff-project", b"falloff-proj\x8bct"))
    with pytest.raises(ProjectFileError, match="damaged"):
        Rig.open(p)
    with pytest.raises(ProjectFileError, match="refusing to overwrite"):
        _rig().save(p)  # and a save does not replace it blindly


@pytest.mark.parametrize(
    "content, words",
    [
        (b"", ("empty",)),
        (b"SQLite format 3\x00" + b"\x00" * 20, ("truncated",)),
        (b"PK\x03\x04 a zip file" * 20, ("not an sqlite database",)),
        (b"\x80\x04\x95" + PICKLE_PAYLOAD * 30, ("not an sqlite database",)),
    ],
    ids=["empty", "truncated-header", "zip", "pickle-file"],
)
def test_files_that_are_not_projects(tmp_path, content, words):
    p = tmp_path / "x.falloff"
    p.write_bytes(content)
    with pytest.raises(ProjectFileError) as info:
        Rig.open(p)
    for w in words:
        assert w in str(info.value).lower()


def test_truncated_project_at_every_page(base, tmp_path):
    data = base.read_bytes()
    page = 4096 if len(data) % 4096 == 0 else 512
    p = tmp_path / "t.falloff"
    cuts = sorted({*range(0, len(data), page), *range(100, len(data), 997)})
    for cut in cuts:
        p.write_bytes(data[:cut])
        with pytest.raises(ProjectFileError):
            Rig.open(p)


def test_saving_over_a_hostile_file_is_refused_not_lost(base, tmp_path):
    p = tmp_path / "theirs.falloff"
    p.write_bytes(b"someone's thesis" * 100)
    with pytest.raises(ProjectFileError, match="refusing to overwrite"):
        _rig().save(p)
    assert p.read_bytes() == b"someone's thesis" * 100


def test_engine_never_uses_pickle():
    for f in (REPO / "engine").glob("*.py"):
        text = f.read_text()
        assert "import pickle" not in text and "allow_pickle=True" not in text, f
        assert "eval(" not in text.replace("evaluate(", "").replace(".eval(", ""), f


def test_errors_are_falloff_errors(base, tmp_path):
    p = tmp_path / "x.falloff"
    p.write_bytes(base.read_bytes()[:5000])
    with pytest.raises(FalloffError):
        Rig.open(p)
