"""Where a bake runs: the one choice of runner, then serially here, in local worker processes, or on a
Dask distributed scheduler (imported only by that runner)."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import time
import uuid
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as futures_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ..errors import FalloffError, clip
from .batch import BakeItem
from .item import bake_item, deformer_groups, finish_split, weigh_deformers
from .report import BakeResult, failed_result
from .scheduler import CONNECT_TIMEOUT, check_scheduler_address, probe_scheduler

RUNNERS = ("serial", "processes", "dask")


def choose_runner(runner: str | None, scheduler: Any, n_items: int, workers: int | None) -> tuple[str, Any]:
    """The one choice of where a bake runs, made before anything is baked.

    Parameters
    ----------
    runner : {"serial", "processes", "dask"} or None
        None: ``"dask"`` when a scheduler is given or ``DASK_SCHEDULER_ADDRESS`` is set, else
        ``"serial"`` for one item or ``workers=1``, else ``"processes"``.
    scheduler : str, distributed.Client or None
    n_items : int
    workers : int or None

    Returns
    -------
    runner : str
    scheduler : str, distributed.Client or None
        The checked address (:func:`check_scheduler_address`) or the client, for ``"dask"``.

    Raises
    ------
    FalloffError
        An unknown runner, ``"dask"`` without a scheduler, or a malformed address (a usage error).
    """
    if scheduler is None and runner in (None, "dask"):
        scheduler = os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    if runner is None:
        if scheduler is not None:
            runner = "dask"
        elif n_items <= 1 or workers == 1:
            runner = "serial"
        else:
            runner = "processes"
    if runner not in RUNNERS:
        raise FalloffError(f"unknown bake runner {runner!r}; use 'serial', 'processes' or 'dask'")
    if runner == "dask" and scheduler is None:
        raise FalloffError("runner='dask' needs a scheduler address (or set DASK_SCHEDULER_ADDRESS)")
    if runner == "dask" and not hasattr(scheduler, "submit"):
        scheduler = check_scheduler_address(scheduler)  # a usage error, before anything is baked
    return runner, scheduler


def run(
    runner: str,
    items: list[BakeItem],
    record: Callable[[int, BakeResult], None],
    *,
    workers: int | None = None,
    scheduler: Any = None,
    split_vertices: int | None = None,
    on_start: Callable[[str], Any] | None = None,
    connect_timeout: float = CONNECT_TIMEOUT,
) -> None:
    """Bake ``items`` with ``runner`` (from :func:`choose_runner`), calling ``record(i, result)`` as each ends."""
    if runner == "serial":
        for i, it in enumerate(items):
            record(i, BakeResult.from_dict(bake_item(it, on_start)))
    elif runner == "processes":
        run_processes(items, workers, on_start, record)
    else:
        run_dask(items, scheduler, split_vertices, on_start, record, connect_timeout)


# What a worker needs, imported once in the fork server rather than in every worker.
_PRELOAD = ["falloff.engine.bake", "falloff.engine.rig", "falloff.engine.store", "falloff.engine.export"]


def _mp_context(multiprocessing: Any) -> Any:
    """The fork server where there is one (workers are forked from a clean process that has
    imported the engine once), else spawn. Never plain fork: forking this process, which may
    hold the fronts' threads or open3d's, can hang the child."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(_PRELOAD)
        return ctx
    return multiprocessing.get_context("spawn")  # pragma: no cover - Windows


def run_processes(
    items: list[BakeItem],
    workers: int | None,
    on_start: Callable[[str], Any] | None,
    record: Callable[[int, BakeResult], None],
) -> None:
    """Local worker processes, robust to a worker that dies (a crash, an out-of-memory kill).

    A dead worker breaks its whole pool, and every unfinished item with it; nothing says which
    item killed it. So the unfinished items go to a new pool once more (a one-off crash costs
    nothing); if that pool breaks too, the rest run one at a time in a single-worker pool, where
    the item that was running when the worker died is known: it alone is reported failed, and
    the others go on.
    """
    n = max(1, min(workers or os.cpu_count() or 1, len(items)))
    ctx = _mp_context(multiprocessing)
    todo = list(range(len(items)))
    breaks = 0
    while todo:
        alone = breaks >= 2
        broken: list[int] = []
        pool = ProcessPoolExecutor(max_workers=1 if alone else min(n, len(todo)), mp_context=ctx)
        try:
            futures = {pool.submit(bake_item, items[i].to_dict(), on_start): i for i in todo}
            for fut in futures_completed(futures):
                i = futures[fut]
                try:
                    record(i, BakeResult.from_dict(fut.result()))
                except BrokenProcessPool:
                    broken.append(i)
                except Exception as exc:  # e.g. a result that could not be sent back
                    record(i, failed_result(items[i], exc, time.perf_counter()))
        except BaseException:  # Ctrl-C: drop what has not started instead of waiting for it
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
        broken.sort()
        if broken:
            breaks += 1
            if alone:  # one worker runs the items in order: the first unfinished one was running
                culprit = broken.pop(0)
                died = FalloffError("the worker process died while baking this item (a crash, or out of memory)")
                record(culprit, failed_result(items[culprit], died, time.perf_counter()))
        todo = broken


def run_dask(
    items: list[BakeItem],
    scheduler: Any,
    split_vertices: int | None,
    on_start: Callable[[str], Any] | None,
    record: Callable[[int, BakeResult], None],
    timeout: float = CONNECT_TIMEOUT,
) -> None:
    """One task per item on a Dask distributed scheduler; large meshes fan out per deformer."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise FalloffError("baking on a Dask scheduler needs dask.distributed: pip install 'falloff[bake]'") from None

    own = not hasattr(scheduler, "submit")
    if own:
        address = check_scheduler_address(scheduler)
        probe_scheduler(address, timeout)
        try:
            client = Client(address, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise FalloffError(f"cannot connect to the Dask scheduler at {address}: {clip(str(exc))}") from None
    else:
        client = scheduler
    batch = uuid.uuid4().hex[:10]
    try:
        kinds: dict[str, tuple[int, str]] = {}
        held: dict[str, list[Any]] = {}  # finish task -> the per-deformer futures it reads
        queue = as_completed(loop=client.loop)  # this client, not whichever is the default
        for i, it in enumerate(items):
            fut = client.submit(bake_item, it.to_dict(), on_start, split_vertices, key=f"falloff-bake-{batch}-{i}")
            kinds[fut.key] = (i, "item")
            queue.add(fut)
        for fut in queue:
            i, kind = kinds[fut.key]
            it = items[i]
            try:
                out = fut.result()
            except Exception as exc:  # KilledWorker after too many deaths, or a lost scheduler
                record(i, failed_result(it, exc, time.perf_counter()))
                continue
            finally:
                # Let Dask forget a finished result: were its worker to die later, Dask would rerun
                # the task to rebuild it (harmless, since the rerun finds its outputs current).
                fut.release()
                for col in held.pop(fut.key, ()):
                    col.release()
            if kind == "item" and out.get("status") == "split":
                staging, k, key = out["staging"], int(out["n_deformers"]), out["key"]
                groups = deformer_groups(k, len(client.scheduler_info().get("workers", {})) or k)
                cols = [
                    client.submit(weigh_deformers, staging, g, key=f"falloff-weigh-{batch}-{i}-{j}")
                    for j, g in enumerate(groups)
                ]
                fin = client.submit(
                    finish_split,
                    it.to_dict(),
                    staging,
                    key,
                    {"seconds": float(out["seconds"]), "stages": out.get("stages") or {}},
                    groups,
                    *cols,
                    key=f"falloff-finish-{batch}-{i}",
                )
                kinds[fin.key] = (i, "finish")
                held[fin.key] = cols
                queue.add(fin)
                continue
            record(i, BakeResult.from_dict(out))
    except BaseException:  # Ctrl-C or a lost scheduler: take back what is still queued
        with contextlib.suppress(Exception):
            client.cancel(list(queue.futures))
        raise
    finally:
        if own:
            client.close()
