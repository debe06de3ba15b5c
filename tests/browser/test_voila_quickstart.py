"""Notebooks in Voila: the quickstart renders, and an editor opened from a path leaves no widget error.

Voila used to answer the quickstart's ``../docs/editor.png`` with a 404 and its page never finished
loading. The notebook is served from a copy of notebooks/ alone (nothing beside it, as on a class
server), and the page must show the editor, the embedded screenshot and no widget errors.
"""

from __future__ import annotations

import io
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from .conftest import ROOT, copy_mesh, free_port, isolated_env, wait_for_port, write_cells

pytestmark = pytest.mark.browser

BACKGROUND = np.array([0xEE, 0xF0, 0xF3])  # widget.viewport.BACKGROUND


@pytest.fixture(scope="module")
def voila(tmp_path_factory):
    base = tmp_path_factory.mktemp("voila")
    root = base / "notebooks"
    root.mkdir()
    shutil.copy(ROOT / "notebooks" / "01-quickstart.ipynb", root)
    write_notebook(root / "editor_from_path.ipynb", copy_mesh({"root": root}, "homer.obj"))
    env = isolated_env(base)
    port = free_port()
    cmd = [sys.executable, "-m", "voila", "--no-browser", f"--port={port}", "--Voila.ip=127.0.0.1"]
    with open(base / "voila.log", "w") as log:
        proc = subprocess.Popen(cmd, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT)
    wait_for_port(port, 60)
    yield {"url": f"http://127.0.0.1:{port}/voila/render/", "log": base / "voila.log"}
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()


def test_quickstart_renders_in_voila(voila, browser, artifacts):
    page = browser.new_page(viewport={"width": 1440, "height": 1000})
    try:
        t0 = time.monotonic()
        page.goto(voila["url"] + "01-quickstart.ipynb", timeout=120_000)
        canvas = page.locator(".falloff-viewport canvas").first
        canvas.wait_for(timeout=120_000)
        seconds = time.monotonic() - t0
        print(f"quickstart editor shown in Voila after {seconds:.1f} s")
        assert "Error displaying widget" not in page.content()
        assert "outside root contents directory" not in Path(voila["log"]).read_text()
        shot = page.locator("img[alt='The falloff weight editor']")
        assert shot.count() == 1 and shot.evaluate("i => i.complete && i.naturalWidth") > 500
        page.wait_for_timeout(2000)
        canvas.scroll_into_view_if_needed()
        png = canvas.screenshot()
        (artifacts / "voila_quickstart.png").write_bytes(png)
        a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int32)[3:-3, 3:-3]  # not the border
        ys, xs = np.nonzero(np.abs(a - BACKGROUND).sum(axis=2) > 24)
        assert len(xs) > 20_000  # the cow is drawn
        centre = np.array([(xs.min() + xs.max()) / 2 / a.shape[1], (ys.min() + ys.max()) / 2 / a.shape[0]])
        np.testing.assert_allclose(centre, [0.5, 0.5], atol=0.12)  # framed (the posed head rises), not in a corner
        assert xs.min() > 0 and ys.min() > 0 and xs.max() < a.shape[1] - 1 and ys.max() < a.shape[0] - 1
    finally:
        page.close()


def write_notebook(path: Path, mesh: Path) -> None:
    """A notebook that hands the editor a file path (it shows a progress bar while reading it)."""
    write_cells(path, f"from falloff.widget import WeightEditor\nWeightEditor({mesh.name!r})")


def test_editor_from_a_path_shows_no_widget_error(voila, browser):
    """The reading bar closes before Voila draws the outputs: no "model not found" line is left."""
    page = browser.new_page(viewport={"width": 1440, "height": 1000})
    try:
        page.goto(voila["url"] + "editor_from_path.ipynb", timeout=120_000)
        page.locator(".falloff-viewport canvas").first.wait_for(timeout=120_000)
        page.wait_for_timeout(1000)
        assert "homer" in page.locator(".falloff-editor").first.inner_text()
        assert "Error displaying widget" not in page.content()
    finally:
        page.close()
