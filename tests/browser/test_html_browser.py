"""rig.export_html in headless Chromium, opened from file:// with every network request aborted.

One page (FIG. 5C on a 41 x 41 grid, one joint) is opened once; the tests then use it as a student
would: the regions display in the editor's colours, orbit with the mouse, hover a vertex for its
distances, move a pose slider with the keyboard and with the mouse (the vertices must move as
``Rig.deform`` moves them), hide the deformer from the blend display.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, Rig, Warp
from falloff.engine.controls import MatrixControl
from falloff.widget import colors as C
from PIL import Image

from .labpage import changed_pixels

pytestmark = pytest.mark.browser

N = 41


def strip_rig() -> Rig:
    X, Y = np.meshgrid(np.linspace(0, 1, N), np.linspace(0, 1, N), indexing="ij")
    V = np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]
    i = np.arange(N * N).reshape(N, N)
    a, b, c, d = i[:-1, :-1].ravel(), i[1:, :-1].ravel(), i[1:, 1:].ravel(), i[:-1, 1:].ravel()
    mesh = Mesh(V, np.r_[np.c_[a, b, c], np.c_[a, c, d]], name="strip")
    y = mesh.vertices[:, 1]
    focal, unaffected = y >= 0.8 - 1e-9, y <= 0.2 + 1e-9
    dfm = Deformer("lift", focal=focal, falloff=~focal & ~unaffected, warp=Warp.linear(),
                   control=MatrixControl(pivot=(0.5, 0.9, 0.0)))
    return Rig(mesh, [dfm], blend="anchor")


def near_color(img: Image.Image, rgb, shade=(0.3, 1.02), angle_deg: float = 3.0) -> int:
    """Pixels that are ``rgb`` times a light level in ``shade`` (the page shades by lighting)."""
    a = np.asarray(img.convert("RGB"), dtype=np.float64).reshape(-1, 3) / 255.0
    c = np.asarray(rgb, dtype=np.float64)
    norm = np.linalg.norm(a, axis=1) + 1e-9
    cos = (a @ c) / (norm * np.linalg.norm(c))
    level = norm / np.linalg.norm(c)
    return int(np.sum((cos >= np.cos(np.radians(angle_deg))) & (level >= shade[0]) & (level <= shade[1])))


@pytest.fixture(scope="module")
def page(browser, tmp_path_factory, artifacts):
    rig = strip_rig()
    path = tmp_path_factory.mktemp("html") / "strip.html"
    rig.export_html(path)
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    requests: list[str] = []

    def route(r):
        requests.append(r.request.url)
        if r.request.url.startswith("file:"):
            r.continue_()
        else:
            r.abort()  # no internet: the page must not need any

    context.route("**/*", route)
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(path.as_uri())
    pg.wait_for_selector("body[data-ready='1']", timeout=30_000)
    pg.wait_for_function("Number(document.body.dataset.frames || 0) >= 1", timeout=30_000)
    pg.rig, pg.requests, pg.errors, pg.artifacts = rig, requests, errors, artifacts
    yield pg
    context.close()


def shot(page, name: str) -> Image.Image:
    page.wait_for_timeout(150)  # one animation frame to draw
    png = page.locator("#canvas").screenshot()
    (page.artifacts / f"html_{name}.png").write_bytes(png)
    return Image.open(io.BytesIO(png)).convert("RGB")


def test_opens_offline_with_nothing_fetched(page):
    assert page.errors == []
    assert all(u.startswith("file:") for u in page.requests), page.requests
    assert page.locator("#summary").inner_text().startswith(f"strip: {N * N} vertices")


def test_regions_in_the_editor_colours(page):
    page.get_by_label("Regions", exact=True).check()
    img = shot(page, "regions")
    total = img.size[0] * img.size[1]
    focal, falloff, unaffected = (near_color(img, c) for c in (C.FOCAL_RGB, C.FALLOFF_RGB, C.UNAFFECTED_RGB))
    # the three bands are 0.2, 0.6 and 0.2 of the square: each covers a good share of the canvas
    assert focal > 0.01 * total and unaffected > 0.01 * total, (focal, unaffected)
    assert falloff > 1.5 * max(focal, unaffected), (focal, falloff, unaffected)


def test_weights_and_gradations(page):
    page.get_by_label("Weights", exact=True).check()
    img = shot(page, "weights")
    dark = near_color(img, C.DARK, shade=(0.0, 2.0), angle_deg=8)
    assert dark > 500  # the focal band at weight 1
    page.get_by_label("Blend", exact=True).check()
    smooth = shot(page, "blend")
    page.get_by_label("Gradations", exact=True).uncheck()
    flat = shot(page, "blend_flat")
    assert changed_pixels(smooth, flat) > 1000  # the falloff ramp becomes one flat colour
    page.get_by_label("Gradations", exact=True).check()


def test_hover_shows_the_vertex_distances(page):
    box = page.locator("#canvas").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.wait_for_function("document.getElementById('readout').dataset.vertex !== undefined", timeout=5000)
    text = page.locator("#readout").inner_text()
    i = int(page.locator("#readout").get_attribute("data-vertex"))
    ev = page.rig["lift"].evaluate(page.rig.mesh)
    assert f"vertex {i}" in text
    for label, value in (("D_focal", ev.d_focal[i]), ("D_falloff", ev.d_falloff[i])):
        assert (f"{label} {value:.4f}" if np.isfinite(value) else f"{label} —") in text, text
    assert f"W {ev.weights[i]:.3f}" in text


def test_orbit_with_the_mouse(page):
    before = shot(page, "before_orbit")
    box = page.locator("#canvas").bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(x + 12 * k, y + 4 * k)
    page.mouse.up()
    after = shot(page, "after_orbit")
    assert changed_pixels(before, after) > 2000
    page.get_by_role("button", name="Reset view").click()


def rig_positions(rig: Rig, move=(0.0, 0.0, 0.0), rotate=(0.0, 0.0, 0.0)) -> np.ndarray:
    """What Rig.deform gives for the same pose (the engine, not the page, is the reference)."""
    ctl = MatrixControl(pivot=(0.5, 0.9, 0.0))
    for axis, angle in zip(np.eye(3), rotate, strict=True):
        if angle:
            ctl.rotate(angle, axis)
    ctl.translate(move)
    posed = Rig(rig.mesh, [rig["lift"].copy()], blend=rig.blend)
    posed.set_control("lift", ctl)
    return posed.deform()


def page_positions(page) -> np.ndarray:
    return np.asarray(page.evaluate("window.falloffPage.positions()"), dtype=np.float64).reshape(-1, 3)


def test_pose_slider_with_the_keyboard(page):
    rest = page_positions(page)
    np.testing.assert_allclose(rest, page.rig.mesh.vertices, atol=1e-6)
    before = shot(page, "before_pose")
    slider = page.get_by_role("slider", name="lift: Move Z")
    slider.focus()
    for _ in range(40):
        page.keyboard.press("ArrowRight")
    value = float(slider.input_value())
    assert value > 0
    got = page_positions(page)
    want = rig_positions(page.rig, move=(0.0, 0.0, value))
    np.testing.assert_allclose(got, want, atol=1e-5)
    y = page.rig.mesh.vertices[:, 1]
    assert np.allclose(got[y >= 0.8 - 1e-9, 2], value, atol=1e-6)  # the focal band follows fully
    assert np.allclose(got[y <= 0.2 + 1e-9, 2], 0.0)  # the unaffected band stays
    after = shot(page, "after_pose")
    assert changed_pixels(before, after) > 1000


def test_pose_slider_with_the_mouse(page):
    slider = page.get_by_role("slider", name="lift: Rotate X (degrees)")
    box = slider.bounding_box()
    page.mouse.click(box["x"] + 0.75 * box["width"], box["y"] + box["height"] / 2)
    angle = float(slider.input_value())
    assert 60 <= angle <= 120  # three quarters of -180..180
    move_z = float(page.get_by_role("slider", name="lift: Move Z").input_value())
    got = page_positions(page)
    np.testing.assert_allclose(got, rig_positions(page.rig, (0.0, 0.0, move_z), (angle, 0.0, 0.0)), atol=1e-5)
    page.get_by_role("button", name="Rest pose").click()
    np.testing.assert_allclose(page_positions(page), page.rig.mesh.vertices, atol=1e-6)


def test_hide_a_deformer_from_the_blend(page):
    page.get_by_label("Blend", exact=True).check()
    shown = shot(page, "blend_shown")
    colour = C.hex_to_rgb(page.rig.color("lift"))
    assert near_color(shown, colour) > 1000
    page.get_by_label("Show lift in the Blend display").uncheck()
    hidden = shot(page, "blend_hidden")
    assert near_color(hidden, colour) < 50
    page.get_by_label("Show lift in the Blend display").check()
