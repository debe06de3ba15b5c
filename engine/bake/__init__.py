"""The bake: recompute and export the weights of many project files, resumably, in parallel.

One **item** is one project file (``.falloff``, see :mod:`falloff.engine.store`), optionally with
a dense **target mesh** its regions are transferred to (:mod:`falloff.engine.transfer`). Baking an
item opens the project, recomputes every deformer's weights and the blend from the regions (the
weights stored in the project are not trusted), and writes the chosen exports into the output
folder as ``NAME.glb`` (glTF skin), ``NAME.npz``, ``NAME.xml`` (Maya deformerWeights),
``NAME.json`` and ``NAME.usda`` (UsdSkel), then a manifest ``.falloff-manifests/NAME.bake.json``
(a folder of its own, so no output name can be a manifest's).

Resume
    The manifest holds the item's **content key**: a SHA-256 of the mesh arrays, the blend mode,
    each deformer's name, lock and :meth:`~falloff.engine.Deformer.fingerprint`, the target
    mesh file's bytes, the formats and the falloff version. A rerun skips an item whose key
    matches its manifest and whose outputs are all present at the recorded sizes, before any
    transfer or weight is computed; anything else is redone. The manifest is written last, so
    an interrupted item has none (or a stale one) and is redone. ``force=True`` redoes all.
Atomic outputs
    Every file is written to a temporary file in the output folder and moved into place with
    ``os.replace``: a reader never sees half a file, and a killed bake leaves the old one (and a
    temporary file, which the item's next bake removes once it is an hour old).
Failures
    An item that fails (unreadable project, broken mesh, an export refusing the data) is
    reported with its error and the batch goes on; :func:`bake` returns every item's result.
Where it runs
    ``runner="serial"`` in this process; ``"processes"`` (the default) in local worker processes
    (``concurrent.futures.ProcessPoolExecutor``, nothing to start); ``"dask"`` on a Dask
    distributed scheduler (``scheduler="tcp://host:8786"``, or a ``distributed.Client``). Dask
    gets one task per project, holding paths and plain data only, and reschedules the tasks of
    a worker that dies; a project whose mesh has at least ``split_vertices`` vertices gets one
    task per deformer (plus one to prepare and one to export; deformers share tasks when the
    cluster has fewer workers than deformers), so one huge asset spreads over the cluster. The
    workers read and write the paths they are given, so they need the same file system (a
    shared volume) as the machine that starts the bake. A task whose workers keep dying (an item
    that crashes its process) ends as ``KilledWorker`` after Dask's ``allowed-failures`` and
    fails alone; a scheduler with ``distributed.scheduler.worker-saturation: 1.0`` keeps tasks
    queued on that worker from sharing the blame. Dask is imported only by that runner.

>>> from falloff.engine.bake import bake
>>> results = bake(["assets/*.falloff"], "baked/", formats=("gltf", "npz", "maya"))
>>> [r.status for r in results]      # "baked", "skipped" or "failed"
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from typing import Any

from .batch import (
    BAKE_VERSION,
    DEFAULT_SPLIT_VERTICES,
    EXTENSIONS,
    FORMATS,
    MANIFESTS,
    BakeItem,
    expand_projects,
    overwrites_inputs,
    parse_formats,
    plan,
)
from .item import bake_item, deformer_groups, finish_split, weigh_deformers
from .manifest import content_key
from .report import BakeResult, Progress, summary_table
from .runners import RUNNERS, choose_runner, run
from .scheduler import CONNECT_TIMEOUT, check_scheduler_address, probe_scheduler

__all__ = [
    "BAKE_VERSION",
    "EXTENSIONS",
    "FORMATS",
    "MANIFESTS",
    "RUNNERS",
    "CONNECT_TIMEOUT",
    "DEFAULT_SPLIT_VERTICES",
    "BakeItem",
    "BakeResult",
    "Progress",
    "bake",
    "bake_item",
    "check_scheduler_address",
    "content_key",
    "deformer_groups",
    "expand_projects",
    "finish_split",
    "parse_formats",
    "plan",
    "probe_scheduler",
    "summary_table",
    "weigh_deformers",
]


def bake(
    projects: Iterable[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    formats: str | Iterable[str] = ("gltf", "npz", "maya"),
    *,
    target_mesh: str | os.PathLike[str] | None = None,
    force: bool = False,
    runner: str | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    split_vertices: int | None = DEFAULT_SPLIT_VERTICES,
    progress: bool | Progress = False,
    on_start: Callable[[str], Any] | None = None,
    connect_timeout: float = CONNECT_TIMEOUT,
) -> list[BakeResult]:
    """Bake every project (paths or globs) into ``out_dir``; returns one result per item, in order.

    Parameters
    ----------
    projects : iterable of path or glob
        A glob that matches nothing, or a missing file, becomes a failed item.
    out_dir : path
        Created if missing.
    formats : str or iterable of str
        Among ``gltf`` (.glb), ``npz``, ``maya`` (.xml), ``json``, ``usd`` (.usda).
    target_mesh : path, optional
        Dense mesh the regions are transferred to (may contain ``{stem}``; see :func:`plan`).
    force : bool
        Bake every item even if its outputs are current.
    runner : {"serial", "processes", "dask"}, optional
        Default: ``"dask"`` when a scheduler is given (or ``DASK_SCHEDULER_ADDRESS`` is set),
        else ``"processes"`` (``"serial"`` for a single item or ``workers=1``).
    workers : int, optional
        Local worker processes (default: the CPU count, at most one per item).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (``"tcp://10.0.0.5:8786"``) or a connected client.
    split_vertices : int or None
        With Dask: meshes with at least this many vertices get one task per deformer.
    progress : bool or Progress
        Show a progress bar on stderr.
    on_start : callable, optional
        See :func:`bake_item`; must be picklable for the parallel runners.
    connect_timeout : float
        Seconds a Dask scheduler has to answer (:func:`probe_scheduler`) before the bake fails.

    Returns
    -------
    list of BakeResult
    """
    paths, unmatched = expand_projects(projects)
    items = plan(paths, out_dir, formats, target_mesh=target_mesh, force=force)
    os.makedirs(items[0].out_dir if items else os.fspath(out_dir), exist_ok=True)
    runner, scheduler = choose_runner(runner, scheduler, len(items), workers)
    total = len(items) + len(unmatched)
    bar = progress if isinstance(progress, Progress) else Progress(total, enabled=bool(progress))
    bar.total = total
    results: dict[int, BakeResult] = {}
    extra = [BakeResult(p, p, "failed", error=f"FalloffError: no project file matches {p!r}") for p in unmatched]

    def record(i: int, r: BakeResult) -> None:
        results[i] = r
        bar.update(r)

    clobbers = overwrites_inputs(items)
    good = [i for i in range(len(items)) if i not in clobbers]
    todo = [items[i] for i in good]

    def record_todo(j: int, r: BakeResult) -> None:
        record(good[j], r)

    bar.start()
    try:
        for r in extra:
            bar.update(r)
        for i, why in clobbers.items():
            record(i, BakeResult(items[i].project, items[i].name, "failed", error=f"FalloffError: {why}"))
        if todo:
            run(runner, todo, record_todo, workers=workers, scheduler=scheduler, split_vertices=split_vertices,
                on_start=on_start, connect_timeout=connect_timeout)
    finally:
        bar.close()
    return [results[i] for i in range(len(items))] + extra
