"""``falloff app`` in headless Chromium: the Voila page a teacher hands a class.

The command is started as a user starts it (``falloff app --no-browser --port N`` in an empty
folder); the tests read the address it prints, open the page, and then, in order: the cow is
framed in the middle of the view, a first brush stroke right after the page shows paints it,
a mesh file is uploaded and replaces the cow, a bad file gives a clear message, a stroke paints
the new mesh, and the Project / glTF / npz downloads and Save give files that open again.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from falloff.engine import Mesh, Rig
from falloff.engine.export import read_gltf_weights, read_npz

from .conftest import free_port, isolated_env, meshes_dir
from .labpage import changed_pixels, count_foreground, count_hue

pytestmark = pytest.mark.browser

FOCAL_HUE = 6.0  # widget.colors.FOCAL_RGB
BACKGROUND = (0xEE, 0xF0, 0xF3)  # widget.viewport.BACKGROUND


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    """``falloff app`` running in an empty folder: yields its URL and folder."""
    base = tmp_path_factory.mktemp("app")
    work = base / "work"
    work.mkdir()
    env = isolated_env(base)
    port = free_port()
    cmd = [sys.executable, "-m", "falloff.engine.cli", "app", "--no-browser", "--port", str(port)]
    proc = subprocess.Popen(cmd, cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert m and int(m.group(1)) == port, f"falloff app printed {line!r}"
        yield {"url": m.group(0), "work": work}
        servers = children(proc.pid)
        assert servers, "falloff app runs Voila as its child"
        proc.terminate()  # what `kill PID` does: Voila and its kernel must go with it
        proc.wait(timeout=60)
        deadline = time.monotonic() + 30
        while any(alive(p) for p in servers) and time.monotonic() < deadline:
            time.sleep(0.3)
        assert not any(alive(p) for p in servers), "Voila outlived falloff app"
    finally:
        if proc.poll() is None:
            proc.kill()


def children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture(scope="module")
def page(app, browser, artifacts):
    context = browser.new_context(viewport={"width": 1440, "height": 1100}, accept_downloads=True)
    pg = context.new_page()
    console: list[str] = []
    pg.on("console", lambda m: console.append(m.text))
    pg.goto(app["url"], timeout=120_000)
    pg.locator(".falloff-viewport canvas").first.wait_for(timeout=120_000)
    pg.shown_at = time.monotonic()
    pg.app, pg.artifacts, pg.console = app, artifacts, console
    yield pg
    (artifacts / "console-app.txt").write_text("\n".join(console))
    context.close()


def canvas(page):
    return page.locator(".falloff-viewport canvas").first


def snap(page, name: str):
    import io

    from PIL import Image

    c = canvas(page)
    c.scroll_into_view_if_needed()
    png = c.screenshot()
    (page.artifacts / f"app_{name}.png").write_bytes(png)
    return Image.open(io.BytesIO(png)).convert("RGB")


def stroke(page, fractions) -> None:
    """Press, drag through points given as fractions of the canvas, release."""
    box = canvas(page).bounding_box()
    pts = [(box["x"] + fx * box["width"], box["y"] + fy * box["height"]) for fx, fy in fractions]
    m = page.mouse
    m.move(*pts[0])
    m.down()
    for p in pts[1:]:
        m.move(*p, steps=4)
    m.up()


def wait_red(page, name: str, more_than: int, timeout: float = 30.0) -> int:
    deadline = time.monotonic() + timeout
    while True:
        red = count_hue(snap(page, name), FOCAL_HUE)
        if red > more_than or time.monotonic() > deadline:
            return red
        page.wait_for_timeout(100)


def test_the_page_has_no_widget_errors(page):
    assert "Error displaying widget" not in page.content()
    assert page.locator(".falloff-app-message").inner_text().startswith("Opened spot")


def test_first_stroke_right_after_the_page_shows(page):
    page.locator(".falloff-mode button", has_text="Paint").click()
    stroke(page, [(0.3, 0.5), (0.4, 0.5), (0.5, 0.5), (0.6, 0.5), (0.7, 0.5)])
    red = wait_red(page, "first_stroke", 200)
    seconds = time.monotonic() - page.shown_at
    (page.artifacts / "app_first_stroke.json").write_text(json.dumps({"page_shown_to_focal_drawn_s": seconds}))
    print(f"first stroke drawn {seconds:.2f} s after the page showed")
    assert red > 200  # the stroke painted the cow in the focal colour


def framing(img) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(img, dtype=np.int32)
    fg = np.abs(a - np.array(BACKGROUND)).sum(axis=2) > 24
    ys, xs = np.nonzero(fg)
    lo, hi = np.array([xs.min(), ys.min()]), np.array([xs.max(), ys.max()])
    return (lo + hi) / 2 / np.array([a.shape[1], a.shape[0]]), (hi - lo) / np.array([a.shape[1], a.shape[0]])


def upload(page, path: Path) -> None:
    """Click "Open mesh or project" and pick the file in the browser's file chooser."""
    with page.expect_file_chooser(timeout=30_000) as chooser:
        page.locator(".falloff-upload").first.click()
    chooser.value.set_files(str(path))


def test_a_bad_file_gives_a_clear_message(page, tmp_path):
    bad = tmp_path / "broken.obj"
    bad.write_text("this is not a mesh\nv 1 2\nf 9 9 9\n")
    before = page.locator(".falloff-editor").first.inner_text()[:120]
    upload(page, bad)
    msg = page.locator(".falloff-app-error")
    msg.wait_for(timeout=30_000)
    assert "Could not open broken.obj" in msg.inner_text()
    assert page.locator(".falloff-editor").first.inner_text()[:120] == before  # still the cow
    assert "spot" in before
    notes = tmp_path / "notes.txt"
    notes.write_text("hello")
    upload(page, notes)
    page.wait_for_function(
        "document.querySelector('.falloff-app-error') && "
        "document.querySelector('.falloff-app-error').innerText.includes('notes.txt')", timeout=30_000
    )
    assert "OBJ, PLY, STL, OFF, GLB" in page.locator(".falloff-app-error").inner_text()


def test_upload_a_mesh_framed_in_the_middle(page):
    upload(page, meshes_dir() / "homer.obj")
    page.locator(".falloff-app-message", has_text="Opened homer.obj").wait_for(timeout=60_000)
    assert "homer — 6,002 vertices" in page.locator(".falloff-editor").first.inner_text()
    page.wait_for_timeout(1500)  # the first frame of the new viewport
    img = snap(page, "homer_uploaded")
    assert count_foreground(img, BACKGROUND) > 20_000  # drawn, not blank
    centre, size = framing(img)
    np.testing.assert_allclose(centre, [0.5, 0.5], atol=0.06)  # homer in the middle, not cut off
    assert size.max() > 0.6 and size.max() < 0.99


def test_paint_the_uploaded_mesh(page):
    page.locator(".falloff-mode button", has_text="Paint").click()
    before = snap(page, "homer_before_paint")
    stroke(page, [(0.45, 0.45), (0.5, 0.45), (0.55, 0.45)])  # across the belly
    red = wait_red(page, "homer_painted", 200)
    assert red > 200 and changed_pixels(before, snap(page, "homer_painted")) > 200


def download(page, label: str, tmp_path: Path) -> Path:
    """Click the Download button labelled ``label`` and keep the file the browser receives."""
    button = page.locator(".falloff-app button", has_text=label).filter(has_not_text="Open")
    assert button.count() == 1, button.all_inner_texts()
    with page.expect_download(timeout=60_000) as info:
        button.click()
    d = info.value
    path = tmp_path / d.suggested_filename
    d.save_as(path)
    return path


def test_download_the_project_and_open_it(page, tmp_path):
    path = download(page, "Project", tmp_path)
    assert path.name == "homer.falloff"
    rig = Rig.open(path)
    homer = Mesh.load(meshes_dir() / "homer.obj")
    assert rig.mesh.n_vertices == homer.n_vertices
    np.testing.assert_allclose(rig.mesh.vertices, homer.vertices)
    (d,) = rig.deformers
    assert len(d.focal) > 0  # the stroke is in the file
    assert rig.weights()[d.focal, 0].min() == pytest.approx(1.0)


def test_download_gltf_and_weights(page, tmp_path):
    glb = download(page, "glTF", tmp_path)
    joints, w, names = read_gltf_weights(glb)
    npz = download(page, "Weights (npz)", tmp_path)
    w_npz, names_npz = read_npz(npz)
    assert names_npz == ["deformer1"] and "deformer1" in names
    assert w_npz.shape == (6002, 1) and (w_npz[:, 0] > 0.999).sum() > 0
    j = names.index("deformer1")
    in_gltf = np.where(joints == j, w, 0.0).sum(axis=1)  # the skin's weight of that joint per vertex
    np.testing.assert_allclose(in_gltf, w_npz[:, 0], atol=2e-3)


def test_save_writes_the_project_in_the_folder(page):
    page.locator(".falloff-save").click()
    target = page.app["work"] / "homer.falloff"
    page.locator(".falloff-app-message", has_text="Saved").wait_for(timeout=30_000)
    rig = Rig.open(target)
    assert len(rig[0].focal) > 0


def test_the_command_opens_the_browser_on_its_address(tmp_path):
    """Without --no-browser the page opens in the browser ($BROWSER here: a script noting the address)."""
    seen = tmp_path / "opened.txt"
    fake = tmp_path / "fake-browser"
    fake.write_text(f"#!/bin/sh\necho \"$1\" >> {seen}\n")
    fake.chmod(0o755)
    port = free_port()
    env = dict(os.environ, BROWSER=str(fake))
    cmd = [sys.executable, "-m", "falloff.engine.cli", "app", str(meshes_dir() / "cow.obj"), "--port", str(port)]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = proc.stdout.readline()
        url = f"http://127.0.0.1:{port}/"
        assert url in line
        deadline = time.monotonic() + 20
        while not (seen.exists() and seen.read_text().strip()) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert seen.read_text().split() == [url]
    finally:
        proc.terminate()
        proc.wait(timeout=60)
