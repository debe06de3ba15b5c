"""Make docs/editor.png: the quickstart's weight editor in a real JupyterLab, headless Chromium.

    .venv/bin/python docs/editor_png.py

Starts JupyterLab on a copy of notebooks/01-quickstart.ipynb in a temporary folder (its own
Jupyter config, data, runtime and IPython dirs: nothing of the user's is read or written), runs
every cell in the browser (the quickstart's editor starts in front of the cow), shows the posed head
in Paint mode with symmetry on, and screenshots the editor widget. Browser helpers come from
tests/browser (``LabPage``, the Chromium flags).
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.browser.conftest import CHROMIUM_FLAGS, chromium_path  # noqa: E402
from tests.browser.conftest import start_lab as start_isolated_lab  # noqa: E402
from tests.browser.labpage import LabPage  # noqa: E402

NOTEBOOK = "01-quickstart.ipynb"
OUT = ROOT / "docs" / "editor.png"
HOVER = """
import numpy as _np
from falloff.engine import selection as _S
def _hover_px():
    vp = editor.viewport
    vpm = vp.view_projection()
    ndc, _ = _S.project(editor.mesh, vpm)
    w = rig.deformer_weights("head")
    ok = _S.visible(editor.mesh, vpm) & (w > 0.35) & (w < 0.65)
    i = int(_np.flatnonzero(ok)[_np.argmin(_np.abs(ndc[ok, 0]))])
    return vp.ndc_to_pixels(ndc[i, :2])[0].tolist()
"""


def start_lab(base: Path) -> tuple[subprocess.Popen, str]:
    """The tests' isolated JupyterLab, serving a copy of the quickstart laid out as in the repository."""
    root = base / "work"
    (root / "notebooks").mkdir(parents=True)
    (root / "docs").mkdir()
    shutil.copy(ROOT / "notebooks" / NOTEBOOK, root / "notebooks" / NOTEBOOK)
    if OUT.exists():
        shutil.copy(OUT, root / "docs" / OUT.name)
    env = dict(os.environ)
    env.update(
        OPEN3D_DISABLE_WEB_VISUALIZER="true",
        PATH=str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", ""),
    )
    return start_isolated_lab(base, root, cwd=root / "notebooks", env=env)


def main() -> int:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        proc, url = start_lab(Path(tmp))
        try:
            with sync_playwright() as p:
                kwargs = {"headless": True, "args": CHROMIUM_FLAGS}
                if chromium_path():
                    kwargs["executable_path"] = chromium_path()
                browser = p.chromium.launch(**kwargs)
                page = LabPage(browser, url, f"notebooks/{NOTEBOOK}", Path(tmp), {"width": 1280, "height": 1400})
                page.open_and_run(timeout=300)
                page.value("editor.last_error")  # waits until the editor has drawn
                # the head deformer posed, in Paint mode with symmetry on: the pose sliders and the new tools show
                page.run(
                    "editor.select_deformer('head'); editor.set_display('deformed'); editor.set_mode('paint')\n"
                    "editor.set_symmetry('x'); editor.wait()"
                )
                # hover over a visible neck vertex half-way down the falloff: the readout shows its numbers
                page.run(HOVER)
                px, py = page.value("_hover_px()")
                box = page.canvas_box()
                page.page.mouse.move(box["x"] + px, box["y"] + py, steps=5)
                page.page.wait_for_timeout(1500)
                editor = page.page.locator(".falloff-editor").first
                editor.scroll_into_view_if_needed()
                page.page.wait_for_timeout(500)
                editor.screenshot(path=str(OUT))
                page.close()
                browser.close()
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
    embed_in_quickstart(OUT)
    print(f"wrote {OUT.relative_to(ROOT)} and its copy inside notebooks/{NOTEBOOK}")
    return 0


def embed_in_quickstart(png: Path) -> None:
    """Put the screenshot into the quickstart as a cell attachment.

    A ``../docs/editor.png`` link points outside the notebook's folder: Voila answers it with a
    404 and its page never finished loading. An attachment travels inside the notebook.
    """
    path = ROOT / "notebooks" / NOTEBOOK
    nb = json.loads(path.read_text(encoding="utf-8"))
    data = base64.b64encode(png.read_bytes()).decode("ascii")
    for cell in nb["cells"]:
        if cell["cell_type"] == "markdown" and "attachment:editor.png" in "".join(cell["source"]):
            cell["attachments"] = {"editor.png": {"image/png": data}}
    path.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")


if __name__ == "__main__":
    raise SystemExit(main())
