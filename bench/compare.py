"""Run a benchmark script on an older checkout and on this one, alternated, and print both.

    git archive REV engine | tar -x -C /tmp/old && mkdir -p /tmp/old/falloff && mv /tmp/old/engine /tmp/old/falloff/
    python bench/compare.py /tmp/old bench/bench_rig.py --rounds 8

The older engine is imported through ``PYTHONPATH`` (its ``falloff/engine`` folder); the script
must print one JSON object of timings. Runs alternate (before, after, after, before, ...) so a
change of machine load falls on both; each row prints the median of the runs and their range.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys


def run(script: str, extra: list[str], pythonpath: str | None) -> dict:
    """One run of ``script``: its JSON output."""
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    out = subprocess.run(
        [sys.executable, script, *extra], capture_output=True, text=True, env=env, check=True, timeout=900
    ).stdout
    return json.loads(out[out.index("{") :])


def main(argv: list[str] | None = None) -> None:
    """Print ``row  before median (range)  after median (range)`` for every timing."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("before", help="a folder holding falloff/engine of the older checkout")
    ap.add_argument("script")
    ap.add_argument("--rounds", type=int, default=6)
    args, extra = ap.parse_known_args(argv)
    script = os.path.abspath(args.script)
    res: dict[str, list[dict]] = {"before": [], "after": []}
    for i in range(args.rounds):
        for tag in ("before", "after") if i % 2 == 0 else ("after", "before"):
            res[tag].append(run(script, extra, os.path.abspath(args.before) if tag == "before" else None))
    for key in res["before"][0]:
        b = [r[key] for r in res["before"]]
        a = [r[key] for r in res["after"]]
        print(
            f"{key:28s} before {statistics.median(b):9.1f} ({min(b):.1f} - {max(b):.1f})"
            f"   after {statistics.median(a):9.1f} ({min(a):.1f} - {max(a):.1f})"
        )
    print("load average", os.getloadavg())


if __name__ == "__main__":
    main()
