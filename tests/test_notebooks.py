"""Every notebook in notebooks/ runs top to bottom without an error (CI keeps them from rotting).

Each notebook is copied to a fresh temporary folder and executed there with nbclient (that folder
is its working directory, so files it writes land there); the repository's copy is never written. The kernel is
this interpreter (the project venv) through a kernelspec written to a temporary folder, so no
user- or system-installed kernel is picked up. The widget cells run too: the editor is created,
displayed and driven from code, with no browser.

To refresh the committed outputs (the static pictures a repository viewer shows), run

    .venv/bin/python -m tests.test_notebooks --write [NAME ...]

which executes the notebooks the same way and saves them in place with their outputs.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
#: Per-cell limit (seconds); the slowest cell takes a few seconds on two shared cores.
CELL_TIMEOUT = 180
KERNEL_NAME = "falloff-venv"


def meshes_dir() -> Path:
    """The test meshes: ``FALLOFF_MESHES``, else the repository's own ``data/meshes``."""
    env = os.environ.get("FALLOFF_MESHES")
    return Path(env) if env else ROOT / "data" / "meshes"


def notebook_paths() -> list[Path]:
    return sorted(NOTEBOOKS.glob("*.ipynb"))


def execute(path: Path, workdir: Path, timeout: int = CELL_TIMEOUT):
    """Run a notebook (read from ``path``) with ``workdir`` as its working directory; return it."""
    import nbformat
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import KernelManager
    from nbclient import NotebookClient

    specs = workdir / "kernels"
    kdir = specs / KERNEL_NAME
    kdir.mkdir(parents=True, exist_ok=True)
    spec = {
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "falloff (project venv)",
        "language": "python",
        "env": {
            "FALLOFF_MESHES": str(meshes_dir()),
            "MPLBACKEND": "module://matplotlib_inline.backend_inline",
            "IPYTHONDIR": str(workdir / "ipython"),
            "PYDEVD_DISABLE_FILE_VALIDATION": "1",
            # open3d prints a banner when first imported in a Jupyter kernel; keep outputs clean
            "OPEN3D_DISABLE_WEB_VISUALIZER": "true",
        },
    }
    (kdir / "kernel.json").write_text(json.dumps(spec))
    run = workdir / "run"
    run.mkdir(exist_ok=True)
    copy = run / path.name  # the notebook runs as a temporary copy: the repository's file is only read
    shutil.copyfile(path, copy)
    nb = nbformat.read(copy, as_version=4)
    km = KernelManager(
        kernel_name=KERNEL_NAME,
        kernel_spec_manager=KernelSpecManager(kernel_dirs=[str(specs)]),
        connection_file=str(workdir / "connection.json"),  # not in the user's Jupyter runtime dir
    )
    client = NotebookClient(
        nb,
        km=km,
        timeout=timeout,
        allow_errors=False,
        record_timing=False,
        store_widget_state=False,
        resources={"metadata": {"path": str(run)}},
    )
    client.execute()
    return nb


def error_outputs(nb) -> list[str]:
    """Error outputs left in an executed notebook (there should be none)."""
    errs = []
    for i, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                errs.append(f"cell {i}: {out.get('ename')}: {out.get('evalue')}")
    return errs


def test_there_are_notebooks():
    names = [p.name for p in notebook_paths()]
    assert "01-quickstart.ipynb" in names, "make lab opens notebooks/01-quickstart.ipynb"
    assert len(names) >= 3


@pytest.mark.slow
@pytest.mark.parametrize("path", notebook_paths(), ids=lambda p: p.stem)
def test_notebook_runs_top_to_bottom(path, tmp_path):
    before = path.read_bytes()
    nb = execute(path, tmp_path)
    assert not error_outputs(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.get("execution_count") for c in code), "every code cell ran"
    assert path.read_bytes() == before, "the repository's notebook must not be rewritten"


def _drop_widget_outputs(nb) -> None:
    """Drop widget views from the saved outputs.

    A saved view without its live model shows "Error displaying widget: model not found" in
    JupyterLab until the cell is run again, and nothing at all on a repository viewer; the
    notebooks show a screenshot of the editor instead.
    """
    for cell in nb.cells:
        if "outputs" in cell:
            cell.outputs = [
                out for out in cell.outputs if "application/vnd.jupyter.widget-view+json" not in out.get("data", {})
            ]


def main(argv: list[str]) -> int:
    import nbformat

    if not argv or argv[0] != "--write":
        print(__doc__)
        return 2
    wanted = set(argv[1:])
    for path in notebook_paths():
        if wanted and path.stem not in wanted and path.name not in wanted:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            nb = execute(path, Path(tmp))
        _drop_widget_outputs(nb)
        nb.metadata.pop("widgets", None)
        nbformat.write(nb, str(path))
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
