"""Run every benchmark and print its tables: ``python bench/run.py [--smoke]``.

With ``--write`` the tables replace the "Latest results" section of bench/README.md.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_accuracy  # noqa: E402
import bench_distance  # noqa: E402
import bench_update  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--smoke", action="store_true", help="tiny meshes: checks that everything runs")
    ap.add_argument("--write", action="store_true", help="write the results into bench/README.md")
    args = ap.parse_args(argv)
    flags = ["--smoke"] if args.smoke else []
    text = "## Distance fields\n\n" + bench_distance.main(flags)
    text += "\n## Weights updates\n\n" + bench_update.main(flags)
    text += "\n## How true the surface metric is (issue 11)\n\n" + bench_accuracy.main(flags)
    nurbs = subprocess.run([sys.executable, str(HERE / "bench_nurbs.py"), *flags], capture_output=True, text=True)
    print(nurbs.stdout, nurbs.stderr, sep="\n")
    if nurbs.returncode:
        return nurbs.returncode
    rig = subprocess.run([sys.executable, str(HERE / "bench_rig.py"), *flags], capture_output=True, text=True)
    print(rig.stdout, rig.stderr, sep="\n")
    if rig.returncode:
        return rig.returncode
    bake = HERE / "bench_bake.py"
    if bake.exists():
        out = subprocess.run([sys.executable, str(bake), *flags], capture_output=True, text=True)
        print(out.stdout, out.stderr, sep="\n")
        if out.returncode:
            return out.returncode
    if args.write:
        readme = HERE / "README.md"
        body = readme.read_text() if readme.exists() else "# Benchmarks\n"
        begin, finish = "<!-- distance-and-update results -->", "<!-- end distance-and-update results -->"
        block = f"{begin}\n{text}\n{finish}"
        start, end = body.find(begin), body.find(finish)
        if start >= 0 and end >= 0:
            body = body[:start] + block + body[end + len(finish):]
        else:
            body = body + "\n" + block + "\n"
        readme.write_text(body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
