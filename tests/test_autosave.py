"""Autosave (widget/autosave.py) without a browser: debounce, bound, errors, and a killed kernel."""

from __future__ import annotations

import json
import signal
import threading
import time

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, ProjectFileError, Rig
from falloff.widget import WeightEditor
from falloff.widget.autosave import Autosave

from .geometry import grid
from .processes import run_python


def _rig() -> Rig:
    v, f, col, _ = grid(8, 8)
    rig = Rig(Mesh(v, f))
    rig.add(Deformer("brow", focal=col == 0, falloff=(col > 0) & (col < 4), metric="edges"))
    return rig


def _wait(cond, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.01)
    return False


def test_a_change_is_saved_after_the_delay(tmp_path):
    rig, path = _rig(), tmp_path / "a.falloff"
    saved = []
    saver = Autosave(rig, path, delay=0.2, max_delay=1.0, on_save=saved.append)
    try:
        assert not path.exists() and not saver.dirty  # nothing changed yet: nothing written
        rig.set_regions("brow", focal=[0, 1, 2])
        assert saver.dirty
        assert _wait(lambda: saver.saves == 1)
        assert Rig.open(path)["brow"].focal.tolist() == [0, 1, 2]
        assert saved == [str(path)] and not saver.dirty and saver.last_saved is not None
    finally:
        saver.close()


def test_mark_dirty_saves_a_change_the_rig_does_not_report(tmp_path):
    rig, path = _rig(), tmp_path / "m.falloff"
    saver = Autosave(rig, path, delay=0.05, max_delay=0.5)
    try:
        assert not saver.dirty
        saver.mark_dirty()
        assert saver.dirty
        assert _wait(lambda: saver.saves == 1)
        assert path.exists() and Rig.open(path).names == rig.names and not saver.dirty
    finally:
        saver.close()


def test_a_burst_of_edits_is_one_save(tmp_path):
    rig, path = _rig(), tmp_path / "b.falloff"
    saver = Autosave(rig, path, delay=0.3, max_delay=5.0)
    try:
        for i in range(20):  # a brush stroke
            rig.paint_region("brow", [10 + i], "focal")
        assert _wait(lambda: saver.saves >= 1)
        time.sleep(0.5)
        assert saver.saves == 1
        assert set(range(10, 30)) <= set(Rig.open(path)["brow"].focal.tolist())
    finally:
        saver.close()


def test_continuous_edits_are_still_saved_every_max_delay(tmp_path):
    rig, path = _rig(), tmp_path / "c.falloff"
    saver = Autosave(rig, path, delay=0.3, max_delay=0.6)
    try:
        t0 = time.monotonic()
        i = 0
        while time.monotonic() - t0 < 2.0:  # never quiet for 0.3 s
            rig.paint_region("brow", [10 + i % 40], "focal" if i % 2 else "falloff")
            i += 1
            time.sleep(0.05)
        assert saver.saves >= 2  # a debounce alone would not have saved yet
    finally:
        saver.close()


def test_close_saves_what_is_pending_and_stops(tmp_path):
    rig, path = _rig(), tmp_path / "d.falloff"
    saver = Autosave(rig, path, delay=60, max_delay=120)
    rig.rename("brow", "jaw")
    saver.close()
    assert Rig.open(path).names == ["jaw"]
    rig.rename("jaw", "cheek")  # no longer watched
    time.sleep(0.1)
    assert Rig.open(path).names == ["jaw"] and saver.closed


def test_flush_and_undo_are_saved(tmp_path):
    rig, path = _rig(), tmp_path / "e.falloff"
    saver = Autosave(rig, path, delay=60, max_delay=120)
    try:
        rig.set_regions("brow", focal=[5])
        assert saver.flush() and Rig.open(path)["brow"].focal.tolist() == [5]
        rig.undo()
        assert saver.flush()
        assert Rig.open(path)["brow"].focal.tolist() == np.flatnonzero(grid(8, 8)[2] == 0).tolist()
    finally:
        saver.close()


def test_a_failing_save_is_reported_not_raised_and_retried(tmp_path):
    rig = _rig()
    folder = tmp_path / "gone"
    errors = []
    saver = Autosave(rig, folder / "f.falloff", delay=0.05, max_delay=0.2, on_error=errors.append)
    try:
        rig.rename("brow", "x")
        assert _wait(lambda: saver.failures >= 1)
        assert isinstance(errors[0], ProjectFileError) and "does not exist" in str(errors[0])
        assert not saver.flush(timeout=2)  # reports failure, does not raise
        folder.mkdir()
        assert _wait(lambda: saver.saves == 1, timeout=5)  # retried by itself
        assert Rig.open(folder / "f.falloff").names == ["x"]
    finally:
        saver.close()


def test_never_replaces_a_file_that_is_not_a_project(tmp_path):
    rig, path = _rig(), tmp_path / "notes.falloff"
    path.write_bytes(b"my notes" * 100)
    saver = Autosave(rig, path, delay=0.05, max_delay=0.1)
    try:
        rig.rename("brow", "x")
        assert _wait(lambda: saver.failures >= 1)
        assert "refusing to overwrite" in str(saver.last_error)
        assert path.read_bytes() == b"my notes" * 100
    finally:
        saver.close(save=False)


def test_saves_hold_the_model_lock(tmp_path):
    rig, path = _rig(), tmp_path / "g.falloff"
    lock = threading.RLock()
    saver = Autosave(rig, path, delay=0.05, max_delay=0.1, lock=lock)
    try:
        with lock:
            rig.rename("brow", "held")
            time.sleep(0.4)
            assert saver.saves == 0  # waits for the lock: never saves a half-made edit
        assert _wait(lambda: saver.saves == 1)
    finally:
        saver.close()


def test_bad_arguments():
    with pytest.raises(TypeError, match="Rig"):
        Autosave(object(), "x.falloff")
    with pytest.raises(ValueError, match="delay"):
        Autosave(_rig(), "x.falloff", delay=5, max_delay=1)


KERNEL = """
import json, os, sys, time
from falloff.engine import Deformer, Mesh, Rig
from falloff.widget.autosave import Autosave
from tests.geometry import grid
path, log = sys.argv[1], sys.argv[2]
v, f, col, _ = grid(8, 8)
rig = Rig(Mesh(v, f))
rig.add(Deformer("brow", focal=col == 0, falloff=(col > 0) & (col < 4), metric="edges"))
saver = Autosave(rig, path, delay=0.2, max_delay=0.5)
t0 = time.monotonic()
for i in range(1, 60):  # paint for 3 s, logging when each edit was made
    rig.paint_region("brow", [i], "focal")
    with open(log, "a") as fh:
        fh.write(json.dumps([i, time.monotonic() - t0]) + "\\n")
    time.sleep(0.05)
os.kill(os.getpid(), 9)  # the kernel dies mid-stroke: no atexit, no flush
"""


@pytest.mark.slow
def test_a_killed_kernel_loses_at_most_the_last_max_delay_seconds(tmp_path):
    path, log = tmp_path / "k.falloff", tmp_path / "edits.log"
    proc = run_python(KERNEL, str(path), str(log))
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    edits = [json.loads(line) for line in log.read_text().splitlines()]
    end = edits[-1][1]
    focal = set(Rig.open(path)["brow"].focal.tolist())  # the file opens: whole, not torn
    kept = [i for i, _ in edits if i in focal]
    lost = [(i, t) for i, t in edits if i not in focal]
    assert kept == list(range(1, len(kept) + 1))  # a prefix of the edits, in order
    # Only edits from the last max_delay (0.5 s) plus one save's time may be missing.
    assert all(end - t <= 1.0 for _, t in lost), lost


def test_editor_autosave_wires_rig_changes_to_the_project_file(tmp_path):
    """WeightEditor(autosave=path): an edit made through the editor's rig lands in the file."""

    path = tmp_path / "auto.falloff"
    editor = WeightEditor(Mesh.example("spot"), autosave=path, autosave_delay=0.05, autosave_max_delay=0.2)
    try:
        name = editor.rig.names[0]
        editor.rig.set_regions(name, focal=[0, 1, 2], falloff=list(range(3, 60)))
        deadline = time.time() + 20
        auto = editor.autosave
        while time.time() < deadline and not (path.exists() and auto.saves > 0 and not auto.dirty):
            time.sleep(0.05)
        back = Rig.open(path)
        assert back[name].focal.tolist() == [0, 1, 2]
        assert back[name].falloff.tolist() == list(range(3, 60))
    finally:
        editor.close()
    assert editor.autosave.closed
