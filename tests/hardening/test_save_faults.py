"""Faults during a save never lose the project: kills, concurrent writers, full disks, sidecars.

- A writer killed (SIGKILL) at random moments, many times: the file always opens, and holds
  either the last version whose save returned or the one being written, never a mix.
- Two processes saving the same file while a third reads it: every read opens a whole version,
  both writers succeed (the later one waits for the lock), or a writer that cannot get the lock
  in time gets a clear error and the file is untouched.
- A full disk (issue 14 item 10) is a clear error and the old file survives; a save or bake
  removes only its own temporary files (item 11); a database viewer's pending ``-wal`` or a
  killed viewer's hot ``-journal`` beside the file never mixes into it (item 2).

The kill and concurrency drivers run in a fresh Python process that forks its writers, so each
kill costs milliseconds, not an interpreter start.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from falloff.engine import Deformer, Mesh, ProjectFileError, Rig, store
from falloff.engine.bake import bake

from ..geometry import grid
from ..processes import child, python_env, run_python
from ..rigs import assert_same_rig, every_field_rig
from . import corpus as C

KILLS = 30


needs_fork = pytest.mark.skipif(not hasattr(os, "fork"), reason="the drivers fork their writers")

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
# After the kills a normal save gets the lock (no killed writer holds it) and leaves no temporary files.
version(rig, k_file + 1)
store.save_rig(rig, path, lock_timeout=5)
report["leftovers"] = sorted(n for n in os.listdir(os.path.dirname(path)) if n.endswith(".tmp"))
report["final"] = check(path, W)
_out = report
"""
)


@needs_fork
@pytest.mark.slow
def test_writer_killed_at_random_moments_never_loses_the_project(tmp_path):
    path = tmp_path / "face.falloff"
    rep = child(KILL_DRIVER, str(path), str(KILLS), "7")
    assert rep["bad"] == []
    assert rep["kills"] == KILLS  # every kill was followed by a file that opened, whole
    assert rep["saves_done"] > 0  # the writers really were saving when killed
    assert rep["leftovers"] == []  # and the save after the kills got the lock within its 5 s timeout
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
_out = {"reads": reads, "writers_seen": sorted(seen), "bad": bad, "codes": codes, "final": check(path, W)}
"""
)


@needs_fork
@pytest.mark.slow
def test_two_writers_and_a_reader_on_one_file(tmp_path):
    path = tmp_path / "shared.falloff"
    rep = child(CONCURRENT_DRIVER, str(path), "12")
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
    rig = C.controlled_rig()
    rig.save(path)
    before = path.read_bytes()
    holder = subprocess.Popen(
        [sys.executable, "-c", LOCK_HOLDER, str(path), "1.5"], stdout=subprocess.PIPE, env=python_env()
    )
    try:
        assert holder.stdout.readline().strip() == b"locked"
        with pytest.raises(ProjectFileError, match="another process.*try again"):
            store.save_rig(rig, path, lock_timeout=0.3)
        assert path.read_bytes() == before  # untouched
        rig.rename(0, "waited")
        store.save_rig(rig, path, lock_timeout=30)  # waits for the holder, then saves
        assert Rig.open(path).names[0] == "waited"
    finally:
        holder.kill()
        holder.wait()


# A save held just before its new file replaces the old one: the new version is written and
# fsynced (os.replace is the last step); the parent kills it there.
HELD_SAVE = """
import os, sys, time
from falloff.engine import store
from tests.rigs import every_field_rig
path, marker = sys.argv[1], sys.argv[2]
rig = every_field_rig(2)
real_replace = os.replace

def held(src, dst, *args, **kwargs):
    if os.path.realpath(dst) == os.path.realpath(path):
        with open(marker + ".part", "w") as f:
            f.write(src)
        real_replace(marker + ".part", marker)  # the parent sees the marker only once it holds the path
        time.sleep(120)
    return real_replace(src, dst, *args, **kwargs)

os.replace = held
store.save_rig(rig, path)
"""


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


def test_process_killed_mid_save_leaves_the_old_file(tmp_path):
    old = every_field_rig(1)
    path = tmp_path / "face.falloff"
    old.save(path)
    before = path.read_bytes()
    marker = tmp_path / "inside-save"
    proc = subprocess.Popen(
        [sys.executable, "-c", HELD_SAVE, str(path), str(marker)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env=python_env(),
    )
    _wait_for(marker, proc)
    tmp_written = Path(marker.read_text())
    assert tmp_written.exists() and tmp_written.stat().st_size > 0  # the new version was fully written
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert path.read_bytes() == before
    assert_same_rig(old, Rig.open(path))
    # The next save cleans up what the killed one left.
    old.save(path)
    assert not tmp_written.exists()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".face")) == [".face.falloff.lock"]


# -------------------------------------------------------------------------- full disk (item 10)


FULL_DISK = """
import json, os, resource, signal, sys
import numpy as np
from falloff.engine import Rig
from falloff.engine.errors import FalloffError
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead
rig = Rig.open(sys.argv[1])
rig.mesh  # everything computed before the disk "fills"
rig.weights()
_out = {}
calls = (("save", lambda: rig.save(sys.argv[1]), 65536), ("npz", lambda: rig.export_weights(sys.argv[2], "npz"), 1024))
for what, call, limit in calls:
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
    try:
        call()
        _out[what] = "written"
    except FalloffError as exc:
        _out[what] = [type(exc).__name__, isinstance(exc, OSError), str(exc)]
    except Exception as exc:
        _out[what] = ["raw " + type(exc).__name__, False, str(exc)]
"""


def test_a_full_disk_during_a_save_is_a_clear_error(tmp_path):
    """Item 10: a full disk raised a raw sqlite3.OperationalError; the old file must survive."""
    v, f, _, _ = grid(60, 60)  # a project of ~600 KB
    big = Rig(Mesh(v, f, name="big"), [Deformer("a", focal=[0], falloff=range(1, 900), metric="space")])
    p = tmp_path / "big.falloff"
    big.save(p)
    before = p.read_bytes()
    res = child(FULL_DISK, str(p), str(tmp_path / "w.npz"))
    assert res["save"][:2] == ["ProjectFileError", True] and "old file is untouched" in res["save"][2]
    assert res["npz"][0] == "ExportError"
    assert p.read_bytes() == before and Rig.open(p).names == ["a"]
    assert not [q for q in tmp_path.iterdir() if q.name.endswith(".tmp")]


def test_the_cli_reports_a_full_disk(tmp_path):
    """Item 10: ``falloff bake`` onto a full disk: the item fails with its reason, exit 1, no traceback."""
    project = C.base_project(tmp_path)
    code = textwrap.dedent(
        """
        import resource, signal, sys
        from falloff.engine.cli import main
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (2048, resource.RLIM_INFINITY))
        sys.exit(main(["bake", sys.argv[1], "--out", sys.argv[2], "-q", "--format", "gltf,npz"]))
        """
    )
    out = run_python(code, str(project), str(tmp_path / "o"))
    assert out.returncode == 1, out.stdout + out.stderr
    assert "Traceback" not in out.stderr and "failed" in out.stdout and "File too large" in out.stdout


# -------------------------------------------------------------------- temporary files (item 11)


def test_a_save_removes_only_its_own_temporary_files(tmp_path):
    """Item 11: saving x.falloff deleted the temp file of a concurrent save of x.falloff.v2.falloff."""
    p = tmp_path / "x.falloff"
    mine = tmp_path / ".x.falloff.0123456789ab.tmp"  # left by a killed save of x.falloff
    theirs = [tmp_path / ".x.falloff.v2.falloff.0123456789ab.tmp", tmp_path / ".x.falloff.v2.falloff.k1ll3d.tmp",
              tmp_path / ".x.falloff.tmp", tmp_path / ".xx.falloff.0123456789ab.tmp"]  # fmt: skip
    for q in (mine, *theirs):
        q.write_bytes(b"partial")
    C.base_rig().save(p)
    assert not mine.exists() and all(q.exists() for q in theirs)


def test_a_bake_removes_only_its_own_temporary_files(tmp_path):
    project = C.base_project(tmp_path)
    out = tmp_path / "o"
    out.mkdir()
    mine, theirs = out / ".base.npz.0123456789ab.tmp", out / ".base.npz.v2.npz.0123456789ab.tmp"
    for q in (mine, theirs):
        q.write_bytes(b"partial")
        os.utime(q, (0, 0))
    assert bake([project], out, "npz", runner="serial")[0].status == "baked"
    assert not mine.exists() and theirs.exists()


# ----------------------------------------------------------------------- sidecar files (item 2)


def _other_rig() -> Rig:
    rig = C.base_rig("ours")
    rig.rename("a", "a-new")
    rig.blend = "anchor"
    return rig


def _plain_sqlite_view(p: Path) -> tuple[str, str, list[str], str]:
    """What any SQLite reader (not falloff's immutable one) sees in the file, and its integrity."""
    con = sqlite3.connect(p)
    try:
        name = con.execute("SELECT name FROM mesh").fetchone()[0]
        blend = con.execute("SELECT blend FROM rig").fetchone()[0]
        names = [r[0] for r in con.execute("SELECT name FROM deformers ORDER BY ord")]
        ok = con.execute("PRAGMA integrity_check").fetchone()[0]
    finally:
        con.close()
    return name, blend, names, ok


def test_a_viewers_pending_wal_never_mixes_into_a_save(tmp_path):
    """Item 2: a -wal left by a database viewer with a change pending."""
    p = C.base_project(tmp_path, "w.falloff")
    viewer = C.viewer_wal(p)
    try:
        _other_rig().save(p)
        assert not os.path.exists(f"{p}-wal") and not os.path.exists(f"{p}-shm")
        back = Rig.open(p)
        assert (back.mesh.name, back.blend, back.names) == ("ours", "anchor", ["a-new", "b"])
        assert _plain_sqlite_view(p) == ("ours", "anchor", ["a-new", "b"], "ok")
    finally:
        viewer.close()  # the viewer checkpoints into the file it had open: the old one
    assert _plain_sqlite_view(p) == ("ours", "anchor", ["a-new", "b"], "ok")
    assert Rig.open(p).mesh.name == "ours"


def test_a_wal_beside_a_project_is_not_read(tmp_path):
    """Item 2: falloff reads the file itself (immutable), never someone's -wal beside it."""
    p = C.base_project(tmp_path, "w.falloff")
    viewer = C.viewer_wal(p)
    try:
        assert Rig.open(p).mesh.name == "sheet"
    finally:
        viewer.close()


def test_a_hot_journal_beside_a_project(tmp_path):
    """Item 2: a -journal of a viewer killed mid-transaction; the fresh save opens whole."""
    p = C.base_project(tmp_path, "j.falloff")
    out = run_python(C.HOT_JOURNAL, str(p), timeout=60)
    assert out.returncode == -signal.SIGKILL
    assert os.path.getsize(f"{p}-journal") > 0
    _other_rig().save(p)
    assert not os.path.exists(f"{p}-journal")
    assert _plain_sqlite_view(p) == ("ours", "anchor", ["a-new", "b"], "ok")
    assert Rig.open(p).names == ["a-new", "b"]
