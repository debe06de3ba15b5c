"""Hooks the bake tests hand to :func:`falloff.engine.bake.bake` (``on_start``).

They run inside the bake's worker processes (local pool or Dask), so they live in a plain
importable module and take only paths and strings (bound with ``functools.partial``).
"""

from __future__ import annotations

import os


def _is(project: str, victim: str) -> bool:
    return os.path.splitext(os.path.basename(project))[0] == victim


def die_once(marker: str, victim: str, project: str) -> None:
    """Kill this worker process (no cleanup, like a crash or an OOM kill) the first time ``victim`` starts."""
    if _is(project, victim) and not os.path.exists(marker):
        with open(marker, "w") as f:
            f.write(str(os.getpid()))
        os._exit(1)


def die_always(victim: str, project: str) -> None:
    """Kill this worker process every time ``victim`` starts (an item that crashes its process)."""
    if _is(project, victim):
        os._exit(1)


def fail_at(victim: str, project: str) -> None:
    """Raise an ordinary error when ``victim`` starts."""
    if _is(project, victim):
        raise RuntimeError(f"injected failure in {victim}")


def interrupt_at(victim: str, project: str) -> None:
    """Stop a serial bake when ``victim`` starts, as Ctrl-C would."""
    if _is(project, victim):
        raise KeyboardInterrupt


def note_where(folder: str, project: str) -> None:
    """Leave ``NAME.where`` saying whether the item ran on a Dask worker or a plain process."""
    try:
        from distributed import get_worker

        where = "dask " + get_worker().address
    except (ImportError, ValueError):
        where = f"process {os.getpid()}"
    with open(os.path.join(folder, os.path.splitext(os.path.basename(project))[0] + ".where"), "w") as f:
        f.write(where)
