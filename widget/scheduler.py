"""Coalesced background work: only the latest request runs; a fast drag never queues stale work.

The kernel handles widget messages one at a time. If every mouse event recomputed weights in the
handler, a fast drag would queue one recompute per event and the view would lag ever further
behind. Instead handlers only *change state* (cheap) and call :meth:`Coalescer.request`; one
worker thread runs the newest request and drops every older one that it never started.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any


class Coalescer:
    """Run submitted jobs on one worker thread, keeping only the most recent pending job.

    Parameters
    ----------
    on_error : callable, optional
        Called with the exception when a job raises (the worker keeps running).
    lock : threading.RLock, optional
        Held while a job runs, so that handlers that mutate the model can exclude the worker.
    """

    def __init__(self, on_error: Callable[[BaseException], Any] | None = None, lock: Any = None) -> None:
        self.lock = lock if lock is not None else threading.RLock()
        self._on_error = on_error
        self._cond = threading.Condition()
        self._pending: dict[str, Callable[[], Any]] = {}
        self._busy = False
        self._closed = False
        self.submitted = 0
        self.ran = 0
        self.dropped = 0
        self._thread = threading.Thread(target=self._loop, name="falloff-recompute", daemon=True)
        self._thread.start()

    def request(self, job: Callable[[], Any], slot: str = "recompute") -> None:
        """Queue ``job`` in ``slot``, replacing the slot's job if it has not started yet.

        Slots run in the order they were first requested; a hover readout and a recompute live in
        different slots so one never replaces the other.
        """
        with self._cond:
            if slot in self._pending:
                self.dropped += 1
            self._pending[slot] = job
            self.submitted += 1
            self._cond.notify()

    def idle(self) -> bool:
        """True when nothing is running or pending."""
        with self._cond:
            return not self._pending and not self._busy

    def wait(self, timeout: float = 30.0) -> bool:
        """Block until idle (for scripts and tests); return False on timeout."""
        end = time.monotonic() + timeout
        with self._cond:
            while self._pending or self._busy:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def close(self) -> None:
        """Stop the worker after the job in progress."""
        with self._cond:
            self._closed = True
            self._pending.clear()
            self._cond.notify_all()

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._pending and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                slot = next(iter(self._pending))
                job = self._pending.pop(slot)
                self._busy = True
            try:
                with self.lock:
                    job()
                self.ran += 1
            except BaseException as exc:  # noqa: BLE001 - report every failure, keep the worker alive
                if self._on_error is not None:
                    try:
                        self._on_error(exc)
                    except Exception:  # noqa: BLE001
                        pass
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()
