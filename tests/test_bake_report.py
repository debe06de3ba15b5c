"""``bake/report.py``: results, the progress line and the summary table."""

from __future__ import annotations

import io
import json
import time

from falloff.engine.bake import BakeItem, BakeResult, Progress, summary_table
from falloff.engine.bake.report import failed_result, since


def test_progress_line_counts_done_failed_remaining():
    s = io.StringIO()
    bar = Progress(3, stream=s)
    bar.update(BakeResult("a", "a", "baked"))
    bar.update(BakeResult("b", "b", "failed", error="X: y"))
    last = s.getvalue().splitlines()[-1]
    assert "2/3" in last and "done 1" in last and "failed 1" in last and "remaining 1" in last


def test_a_result_travels_as_plain_data():
    r = BakeResult("/p/a.falloff", "a", "baked", ["/o/a.npz"], seconds=1.5, key="k", n_vertices=9, stages={"npz": 0.1})
    d = json.loads(json.dumps(r.to_dict()))
    assert BakeResult.from_dict(d) == r
    assert r.ok and BakeResult("p", "a", "skipped").ok and not BakeResult("p", "a", "failed").ok


def test_failed_result_names_the_error_and_clips_a_huge_message():
    item = BakeItem("/p/a.falloff", "/o", "a", ("npz",))
    t0 = time.perf_counter()
    r = failed_result(item, ValueError("x" * 10_000_000), t0)
    assert (r.project, r.name, r.status) == ("/p/a.falloff", "a", "failed")
    assert r.error.startswith("ValueError: xxx") and len(r.error) < 10_000
    assert 0 <= r.seconds <= since(t0)

    class Unprintable(Exception):
        def __str__(self):
            raise RuntimeError("no")

    assert failed_result(item, Unprintable(), t0).error == "Unprintable: (no message)"


def test_progress_on_a_terminal_redraws_one_line():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    s = Tty()
    bar = Progress(2, stream=s, width=4)
    bar.start()
    bar.update(BakeResult("a", "a", "skipped"))
    bar.update(BakeResult("b", "b", "baked"))
    bar.close()
    out = s.getvalue()
    assert out.count("\n") == 1 and out.endswith("\n")  # one line, ended once
    assert "[####] 2/2" in out.split("\r")[-1] and "(1 current)" in out and bar.remaining == 0
    quiet = io.StringIO()
    off = Progress(1, stream=quiet, enabled=False)
    off.update(BakeResult("a", "a", "baked"))
    off.close()
    assert quiet.getvalue() == "" and off.done == 1


def test_summary_table_lists_every_item_then_each_failure():
    results = [
        BakeResult(
            "/p/a.falloff", "a", "baked", ["/o/a.glb", "/o/a.npz"], seconds=1.25, n_vertices=12345, n_deformers=2
        ),
        BakeResult("/p/b.falloff", "b", "skipped", ["/o/b.npz"]),
        BakeResult("/p/c.falloff", "c", "failed", error="ProjectFileError: " + "y" * 200, tasks=3),
    ]
    lines = summary_table(results, width=40).splitlines()
    assert lines[0].split() == ["project", "status", "vertices", "deformers", "seconds", "error", "/", "outputs"]
    assert set(lines[1]) == {"-", " "}
    assert lines[2].split() == ["a", "baked", "12,345", "2", "1.25", "a.glb,", "a.npz"]
    assert lines[3].split() == ["b", "skipped", "0.00", "b.npz"]
    # the note clipped to width 40: 37 characters and "..."
    assert "failed (3 tasks)" in lines[4] and lines[4].endswith("  ProjectFileError: " + "y" * 19 + "...")
    assert lines[5] == "3 items: 1 baked, 1 current (skipped), 1 failed"
    assert lines[6] == "failed:" and lines[7] == "  /p/c.falloff: ProjectFileError: " + "y" * 200
    assert summary_table([]).splitlines()[-1] == "0 items: 0 baked, 0 current (skipped), 0 failed"
