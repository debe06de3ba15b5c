"""widget/scheduler.py: the Coalescer runs only the latest job of each slot."""

from __future__ import annotations

import threading
import time

from falloff.widget.scheduler import Coalescer


def test_coalescer_runs_only_the_latest():
    c = Coalescer()
    ran = []
    gate = threading.Event()

    def job(i):
        def run():
            gate.wait(2)
            ran.append(i)

        return run

    for i in range(50):
        c.request(job(i))
        time.sleep(0.001)
    gate.set()
    assert c.wait(10)
    assert ran[-1] == 49 and len(ran) <= 3 and c.dropped >= 47
    # a hover job in its own slot never replaces a recompute
    ran.clear()
    gate.clear()
    c.request(job("recompute"))
    c.request(job("hover"), slot="hover")
    gate.set()
    c.wait(10)
    assert sorted(map(str, ran)) == ["hover", "recompute"]
    c.close()


def test_idle_while_nothing_runs_or_waits():
    c = Coalescer()
    gate = threading.Event()
    started = threading.Event()
    assert c.idle()

    def job():
        started.set()
        gate.wait(5)

    c.request(job)
    assert started.wait(5)
    assert not c.idle()  # running
    c.request(lambda: None)
    assert not c.idle()  # running, and one pending
    gate.set()
    assert c.wait(10) and c.idle()
    c.close()
