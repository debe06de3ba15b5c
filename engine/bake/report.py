"""What a bake says: one :class:`BakeResult` per item, the progress bar and the summary table."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, TextIO

from ..errors import MAX_MESSAGE, clip
from .batch import BakeItem


@dataclass
class BakeResult:
    """What happened to one item.

    Attributes
    ----------
    project, name : str
    status : {"baked", "skipped", "failed"}
    outputs : list of str
        Files written (or found current, when skipped).
    error : str or None
        ``"ErrorType: message"`` for a failed item.
    seconds : float
        Time spent on the item (by the worker that finished it).
    key : str or None
        The item's content key.
    n_vertices, n_deformers : int or None
        Of the baked mesh (the target mesh, with a transfer).
    tasks : int
        Number of tasks the item ran as (more than 1 when split per deformer).
    stages : dict of str to float
        Seconds per stage: ``open`` (read the project, hash the inputs), ``load target``,
        ``transfer``, ``weights``, one per format (``gltf``, ``npz``, ...), ``manifest``.
    """

    project: str
    name: str
    status: str
    outputs: list[str] = field(default_factory=list)
    error: str | None = None
    seconds: float = 0.0
    key: str | None = None
    n_vertices: int | None = None
    n_deformers: int | None = None
    tasks: int = 1
    stages: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """This result as plain data (what a worker process or Dask task returns)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> BakeResult:
        """Rebuild a result from :meth:`to_dict` output."""
        return cls(**d)

    @property
    def ok(self) -> bool:
        """True unless the item failed (baked or skipped as current)."""
        return self.status != "failed"


def failed_result(item: BakeItem, exc: BaseException, t0: float) -> BakeResult:
    """The failed result for ``item``: ``"ErrorType: message"``, clipped so no huge value reaches the summary."""
    try:
        msg = str(exc) or repr(exc)
    except Exception:  # an exception whose message cannot be made
        msg = "(no message)"
    msg = clip(msg, MAX_MESSAGE)  # a 50 MB value quoted in a message must not reach the summary
    return BakeResult(item.project, item.name, "failed", error=f"{type(exc).__name__}: {msg}", seconds=since(t0))


def since(t0: float) -> float:
    """Seconds since ``t0`` (a ``time.perf_counter()`` reading)."""
    return time.perf_counter() - t0


class Progress:
    """A one-line progress bar on stderr: done, failed and remaining items, and elapsed time.

    On a terminal the line is redrawn in place; otherwise (a log file, CI) one line is printed
    per finished item. ``enabled=False`` prints nothing.
    """

    def __init__(self, total: int, *, stream: TextIO | None = None, enabled: bool = True, width: int = 24) -> None:
        self.total = total
        self.done = 0
        self.failed = 0
        self.skipped = 0
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.width = width
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._drawn = False

    @property
    def remaining(self) -> int:
        """Items neither finished nor failed yet."""
        return self.total - self.done - self.failed

    def line(self) -> str:
        """The one-line bar: finished/total, done, current, failed, remaining, elapsed seconds."""
        finished = self.done + self.failed
        fill = int(round(self.width * finished / self.total)) if self.total else self.width
        bar = "#" * fill + "-" * (self.width - fill)
        skipped = f" ({self.skipped} current)" if self.skipped else ""
        return (
            f"bake [{bar}] {finished}/{self.total}  done {self.done}{skipped}  failed {self.failed}  "
            f"remaining {self.remaining}  {time.perf_counter() - self.t0:.1f}s"
        )

    def start(self) -> None:
        """Draw the empty bar (on a terminal only)."""
        if self.enabled and self.tty:
            self._write("\r" + self.line())

    def update(self, result: BakeResult) -> None:
        """Count one finished item and redraw (a terminal) or print one line per item (a log)."""
        if result.status == "failed":
            self.failed += 1
        else:
            self.done += 1
            self.skipped += result.status == "skipped"
        if not self.enabled:
            return
        if self.tty:
            self._write("\r\x1b[2K" + self.line())
        else:
            self._write(f"{self.line()}  {result.status}: {result.name}\n")

    def close(self) -> None:
        """End the bar's line on a terminal."""
        if self.enabled and self.tty and self._drawn:
            self._write("\n")

    def _write(self, s: str) -> None:
        self._drawn = True
        self.stream.write(s)
        self.stream.flush()


def summary_table(results: Sequence[BakeResult], *, width: int = 70) -> str:
    """A plain-text table (item, status, vertices, deformers, seconds, outputs), then each failure's full error."""
    head = ("project", "status", "vertices", "deformers", "seconds", "error / outputs")
    rows = []
    for r in results:
        note = r.error or (", ".join(os.path.basename(o) for o in r.outputs) if r.outputs else "")
        if len(note) > width:
            note = note[: width - 3] + "..."
        rows.append(
            (
                r.name,
                r.status + (f" ({r.tasks} tasks)" if r.tasks > 1 else ""),
                "" if r.n_vertices is None else f"{r.n_vertices:,}",
                "" if r.n_deformers is None else str(r.n_deformers),
                f"{r.seconds:.2f}",
                note,
            )
        )
    widths = [max(len(h), *(len(row[c]) for row in rows)) if rows else len(h) for c, h in enumerate(head)]
    right = {2, 3, 4}

    def fmt(row: Sequence[str]) -> str:
        return "  ".join(
            s.rjust(w) if c in right else s.ljust(w) for c, (s, w) in enumerate(zip(row, widths, strict=True))
        ).rstrip()

    n = {s: sum(r.status == s for r in results) for s in ("baked", "skipped", "failed")}
    lines = [fmt(head), fmt(["-" * w for w in widths]), *(fmt(r) for r in rows)]
    lines.append(f"{len(results)} items: {n['baked']} baked, {n['skipped']} current (skipped), {n['failed']} failed")
    failed = [r for r in results if r.status == "failed"]
    if failed:
        lines.append("failed:")
        lines += [f"  {r.project}: {r.error}" for r in failed]
    return "\n".join(lines)
