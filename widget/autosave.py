"""Autosave: keep a Rig's project file at most a few seconds behind the painting.

A kernel can die at any moment (out of memory, a segfault in a native library, a restart). With
autosave on, every change to the rig (an edit, undo or redo: anything :meth:`Rig.observe`
reports) schedules a save of the whole project to one path:

- **debounced**: the save runs ``delay`` seconds after the last change, so a brush stroke of a
  hundred samples is one save, not a hundred;
- **bounded**: while changes keep coming, a save still runs at most ``max_delay`` seconds after
  the first unsaved one, so a crash loses at most about ``max_delay`` seconds of work;
- **atomic and locked**: :meth:`Rig.save` writes a temporary file and renames it, so a crash in
  the middle of an autosave leaves the previous save; two kernels on one file take turns;
- **off the kernel thread**: saves run on a daemon thread, holding ``lock`` (pass the editor's
  model lock so no edit lands half-way through a save);
- **never raises into the notebook**: a failed save (folder gone, disk full, a file that is not
  ours) is reported through ``on_error`` and retried at the next change or after ``max_delay``.

Examples
--------
>>> saver = Autosave(rig, "face.falloff", delay=1.0, max_delay=5.0)
>>> rig.set_regions("brow", focal=[1, 2, 3])   # saved about a second later
>>> saver.close()                              # saves what is pending, stops watching
"""

from __future__ import annotations

import os
import threading
import time
import weakref
from collections.abc import Callable
from typing import Any

__all__ = ["Autosave"]


class Autosave:
    """Save ``rig`` to ``path`` shortly after every change (debounced, bounded, atomic).

    Parameters
    ----------
    rig : Rig
        The model to watch (through ``rig.observe``) and save (``rig.save``).
    path : path
        The project file. An existing file that is not a falloff project is never replaced (the
        save fails with a clear error, reported through ``on_error``) unless ``overwrite``.
    delay : float
        Seconds of quiet after a change before saving.
    max_delay : float
        Longest time a change stays unsaved while changes keep coming (>= ``delay``).
    lock : threading.RLock, optional
        Held while saving; pass the lock that guards edits of the rig.
    on_save : callable, optional
        Called with the path after each successful save (e.g. to show "saved 12:03:04").
    on_error : callable, optional
        Called with the exception when a save fails.
    overwrite : bool
        Passed to ``rig.save``.
    """

    def __init__(
        self,
        rig: Any,
        path: str | os.PathLike[str],
        *,
        delay: float = 2.0,
        max_delay: float = 10.0,
        lock: Any = None,
        on_save: Callable[[str], Any] | None = None,
        on_error: Callable[[BaseException], Any] | None = None,
        overwrite: bool = False,
    ) -> None:
        if not hasattr(rig, "observe") or not hasattr(rig, "save"):
            raise TypeError("Autosave needs a falloff Rig (with observe() and save())")
        delay, max_delay = float(delay), float(max_delay)
        if not (delay >= 0 and max_delay >= delay):
            raise ValueError(f"autosave needs 0 <= delay <= max_delay, got delay={delay}, max_delay={max_delay}")
        self.rig = rig
        self.path = os.fspath(path)
        self.delay = delay
        self.max_delay = max_delay
        self.lock = lock if lock is not None else threading.RLock()
        self.on_save = on_save
        self.on_error = on_error
        self.overwrite = overwrite
        self.saves = 0
        self.failures = 0
        self.last_saved: float | None = None  # time.time() of the last successful save
        self.last_error: BaseException | None = None
        self._cond = threading.Condition()
        self._first_dirty: float | None = None  # monotonic time of the oldest unsaved change
        self._last_change = 0.0
        self._closed = False
        self._saving = False
        self._unsubscribe = rig.observe(self._changed)
        self._thread = threading.Thread(target=self._loop, name="falloff-autosave", daemon=True)
        self._thread.start()
        # A kernel that shuts down normally saves what is pending.
        self._finalizer = weakref.finalize(self, Autosave._at_exit, weakref.ref(self))

    # ------------------------------------------------------------------ state
    @property
    def dirty(self) -> bool:
        """True while a change is not saved yet (or a save is running)."""
        with self._cond:
            return self._first_dirty is not None or self._saving

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran: nothing more is saved."""
        return self._closed

    def __repr__(self) -> str:
        state = "closed" if self._closed else ("unsaved changes" if self.dirty else "saved")
        return f"Autosave({self.path!r}, delay={self.delay:g}s, max_delay={self.max_delay:g}s, {state})"

    # ------------------------------------------------------------------ control
    def _changed(self, change: Any = None) -> None:
        now = time.monotonic()
        with self._cond:
            if self._closed:
                return
            self._last_change = now
            if self._first_dirty is None:
                self._first_dirty = now
            self._cond.notify_all()

    def mark_dirty(self) -> None:
        """Schedule a save as if the rig had changed (for changes the rig does not report)."""
        self._changed()

    def flush(self, timeout: float = 60.0) -> bool:
        """Save now if anything is unsaved, and wait for it; returns True when all is saved.

        Returns False (without raising) when the save fails or ``timeout`` passes; the error is
        in :attr:`last_error`.
        """
        with self._cond:
            failures = self.failures
            if self._first_dirty is not None:
                self._last_change = self._first_dirty = time.monotonic() - self.max_delay  # due now
                self._cond.notify_all()
            end = time.monotonic() + timeout
            while (self._first_dirty is not None or self._saving) and self._thread.is_alive():
                left = end - time.monotonic()
                if left <= 0 or (self.failures > failures and not self._saving):
                    break
                self._cond.wait(min(left, 0.05))
            return self._first_dirty is None and not self._saving

    def close(self, save: bool = True) -> None:
        """Stop watching the rig; with ``save`` (default), first save what is pending."""
        if self._closed:
            return
        if save:
            self.flush()
        self._unsubscribe()
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        self._thread.join(timeout=5)

    @staticmethod
    def _at_exit(ref: Any) -> None:
        saver = ref()
        if saver is not None and not saver._closed:
            saver.close()

    # ------------------------------------------------------------------ worker
    def _due(self) -> float | None:
        """Monotonic time the pending save is due, or None when nothing is pending."""
        if self._first_dirty is None:
            return None
        return min(self._last_change + self.delay, self._first_dirty + self.max_delay)

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._closed:
                    due = self._due()
                    if due is not None and (now := time.monotonic()) >= due:
                        break
                    self._cond.wait(None if due is None else max(due - now, 0.001))
                if self._closed:
                    return
                self._first_dirty = None
                self._saving = True
            try:
                with self.lock:
                    self.rig.save(self.path, overwrite=self.overwrite)
            except BaseException as exc:  # noqa: BLE001 - a failed autosave must never kill the thread
                with self._cond:
                    self.failures += 1
                    self.last_error = exc
                    if self._first_dirty is None:  # retry after max_delay, or sooner after the next change
                        now = time.monotonic()
                        self._first_dirty, self._last_change = now, now + self.max_delay - self.delay
                self._call(self.on_error, exc)
            else:
                with self._cond:
                    self.saves += 1
                    self.last_saved = time.time()
                    self.last_error = None
                self._call(self.on_save, self.path)
            finally:
                with self._cond:
                    self._saving = False
                    self._cond.notify_all()

    @staticmethod
    def _call(fn: Callable[..., Any] | None, arg: Any) -> None:
        if fn is None:
            return
        try:
            fn(arg)
        except Exception:  # noqa: BLE001 - a broken status display must not stop autosaving
            pass
