"""The ``falloff`` command line: ``falloff bake`` (batch export of project files), ``falloff app`` and ``falloff demo``.

::

    falloff bake assets/*.falloff --out baked/ --format gltf,npz,maya
    falloff bake 'lib/**/*.falloff' --out baked/ --scheduler tcp://10.0.0.5:8786
    falloff bake face.falloff --out baked/ --target-mesh face_1M.obj      # paint light, bake dense
    falloff bake 'proxy/*.falloff' --out baked/ --target-mesh 'dense/{stem}.obj'
    falloff app homer.obj                  # the editor as a web page (Voila), for a class

The exit status is 0 when every item was baked or already current, 1 when any failed, 2 for a
usage error. A progress bar (done / failed / remaining) goes to stderr, the summary table to
stdout. See :mod:`falloff.engine.bake` for what is written and how a rerun resumes.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from .bake import DEFAULT_SPLIT_VERTICES, FORMATS, bake, check_scheduler_address, expand_projects, summary_table
from .demo import main as demo
from .errors import FalloffError, clip
from .warmup import warm

__all__ = ["build_parser", "main"]


def _positive(s: str) -> int:
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {s[:40]!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1, got {v}")
    return v


def _scheduler(s: str) -> str:
    try:
        return check_scheduler_address(s)
    except FalloffError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _seconds(s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {s[:40]!r}") from None
    if not 0 < v <= 3600:
        raise argparse.ArgumentTypeError(f"expected 0 < seconds <= 3600, got {v:g}")
    return v


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``falloff`` command."""
    p = argparse.ArgumentParser(prog="falloff", description="Focal/falloff deformation weights.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    b = sub.add_parser(
        "bake",
        help="recompute and export the weights of project files",
        description="Recompute every deformer's weights and blend of each project file and write the exports "
        "(NAME.glb, .npz, .xml, .json, .usda and a NAME.bake.json manifest). Reruns skip items whose inputs "
        "have not changed.",
        epilog="examples:\n"
        "  falloff bake assets/*.falloff --out baked/\n"
        "  falloff bake 'lib/**/*.falloff' --out baked/ --scheduler tcp://10.0.0.5:8786\n"
        "  falloff bake 'proxy/*.falloff' --out baked/ --target-mesh 'dense/{stem}.ply'\n\n"
        "exit status: 0 all baked or current, 1 an item failed (see the summary), 2 usage error",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    b.add_argument(
        "projects",
        nargs="+",
        metavar="PROJECT",
        help="project files or globs (quote ** globs); a path that exists is taken literally, even with [ ] in it",
    )
    b.add_argument("--out", "-o", required=True, metavar="DIR", help="output folder (created if missing)")
    b.add_argument(
        "--format",
        "-f",
        default="gltf,npz,maya",
        metavar="LIST",
        help=f"comma-separated formats among {','.join(FORMATS)} (default: gltf,npz,maya)",
    )
    b.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        type=_scheduler,
        default=None,
        help="Dask distributed scheduler address (default: $DASK_SCHEDULER_ADDRESS, else local processes)",
    )
    b.add_argument(
        "--connect-timeout",
        type=_seconds,
        default=10.0,
        metavar="SECONDS",
        help="how long a Dask scheduler has to answer (default 10)",
    )
    b.add_argument("--local", action="store_true", help="ignore DASK_SCHEDULER_ADDRESS and bake on this machine")
    b.add_argument("--workers", "-j", type=_positive, default=None, metavar="N", help="local worker processes")
    b.add_argument(
        "--target-mesh",
        metavar="PATH",
        default=None,
        help="dense mesh to transfer the painted regions to before baking; {stem} is replaced by each project's stem",
    )
    b.add_argument("--force", action="store_true", help="bake every item even if its outputs are current")
    b.add_argument(
        "--split-vertices",
        type=_positive,
        default=DEFAULT_SPLIT_VERTICES,
        metavar="N",
        help=f"on Dask, one task per deformer for meshes of N+ vertices (default {DEFAULT_SPLIT_VERTICES})",
    )
    b.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    sub.add_parser("demo", help="print weights on the shipped cow")
    a = sub.add_parser(
        "app",
        help="the weight editor as a web page (Voila), for a class",
        description="Serve the weight editor on a mesh or project (spot, the cow, by default) as a local web page, "
        "with buttons to open your own mesh, save, and download the project, glTF, weights and an HTML page.",
    )
    a.add_argument("source", nargs="?", default=None, metavar="MESH | PROJECT",
                   help="OBJ, PLY, STL, OFF or GLB mesh, or a .falloff project (default: spot)")
    a.add_argument("--port", type=_positive, default=None, metavar="N",
                   help="localhost port (default: 8866 or the next free one)")
    a.add_argument("--no-browser", action="store_true", help="only print the address, do not open a browser")
    return p


def _app(args: argparse.Namespace) -> int:
    try:  # the widget and Voila are optional: the engine never imports Jupyter
        from falloff.widget.serve import serve
    except ImportError as exc:
        print(f"falloff app: needs the widget and Voila (pip install 'falloff[lab]'): {exc}", file=sys.stderr)
        return 2
    try:
        return serve(args.source, port=args.port, open_browser=not args.no_browser)
    except FalloffError as exc:
        print(f"falloff app: {exc}", file=sys.stderr)
        return 2


def _bake(args: argparse.Namespace) -> int:
    scheduler = None if args.local else (args.scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None)
    if scheduler and not args.scheduler:
        try:
            check_scheduler_address(scheduler)
        except FalloffError as exc:
            print(f"falloff bake: DASK_SCHEDULER_ADDRESS: {exc}", file=sys.stderr)
            return 2
    if scheduler:
        runner = "dask"
    else:  # one project, or one worker asked for: no pool to start
        one = args.workers == 1 or len(expand_projects(args.projects)[0]) <= 1
        runner = "serial" if one else "processes"
    try:
        results = bake(
            args.projects,
            args.out,
            args.format,
            target_mesh=args.target_mesh,
            force=args.force,
            runner=runner,
            workers=args.workers,
            scheduler=scheduler,
            split_vertices=args.split_vertices,
            progress=not args.quiet,
            connect_timeout=args.connect_timeout,
        )
    except FalloffError as exc:
        print(f"falloff bake: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. an unwritable output folder
        print(f"falloff bake: {type(exc).__name__}: {clip(str(exc))}", file=sys.stderr)
        return 2
    print(summary_table(results))
    return 1 if any(r.status == "failed" for r in results) else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``falloff`` console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    warm()  # numba's cache: compiled once here, loaded in a blink by every later command and worker
    if args.command == "app":
        return _app(args)
    if args.command == "demo":
        demo()
        return 0
    return _bake(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
