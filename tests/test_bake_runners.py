"""``bake/runners.py``: the one choice of where a bake runs, and running serially.

The process pool and Dask runners are tested end to end in test_bake.py (against the serial bake).
"""

from __future__ import annotations

import pytest
from falloff.engine.bake import RUNNERS, BakeResult, choose_runner, plan, run
from falloff.engine.errors import FalloffError


@pytest.fixture(autouse=True)
def _no_scheduler_in_the_environment(monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)


@pytest.mark.parametrize(
    ("runner", "scheduler", "n_items", "workers", "expect"),
    [
        (None, None, 1, None, ("serial", None)),  # one item: no pool to start
        (None, None, 5, 1, ("serial", None)),  # one worker
        (None, None, 5, None, ("processes", None)),
        (None, None, 5, 4, ("processes", None)),
        (None, "tcp://10.0.0.5:8786", 1, None, ("dask", "tcp://10.0.0.5:8786")),  # a scheduler wins
        ("serial", "tcp://10.0.0.5:8786", 5, 4, ("serial", "tcp://10.0.0.5:8786")),  # as asked
        ("processes", None, 1, None, ("processes", None)),
    ],
)
def test_choose_runner(runner, scheduler, n_items, workers, expect):
    assert choose_runner(runner, scheduler, n_items, workers) == expect
    assert expect[0] in RUNNERS


def test_the_environments_scheduler_is_used_unless_another_runner_is_asked(monkeypatch):
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "sched.example:8786")
    assert choose_runner(None, None, 3, None) == ("dask", "sched.example:8786")
    assert choose_runner("dask", None, 3, None) == ("dask", "sched.example:8786")
    assert choose_runner("processes", None, 3, None) == ("processes", None)


def test_a_client_is_passed_through_unchecked():
    class Client:
        def submit(self, *args, **kwargs): ...

    c = Client()
    assert choose_runner(None, c, 3, None) == ("dask", c)


def test_bad_runners_are_usage_errors(raises):
    with raises(FalloffError, "unknown bake runner 'threads'", "serial"):
        choose_runner("threads", None, 3, None)
    with raises(FalloffError, "needs a scheduler", "DASK_SCHEDULER_ADDRESS"):
        choose_runner("dask", None, 3, None)
    with raises(FalloffError, "port in 1..65535"):
        choose_runner("dask", "tcp://h:99999", 3, None)


def test_run_serially_records_each_item_in_order(tmp_path):
    items = plan([tmp_path / "missing1.falloff", tmp_path / "missing2.falloff"], tmp_path / "out", "npz")
    got: list[tuple[int, BakeResult]] = []
    run("serial", items, lambda i, r: got.append((i, r)))
    assert [i for i, _ in got] == [0, 1]
    assert [r.name for _, r in got] == ["missing1", "missing2"]
    assert all(r.status == "failed" and "no such" in r.error for _, r in got)
