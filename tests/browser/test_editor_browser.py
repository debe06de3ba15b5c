"""The WeightEditor in a real JupyterLab, driven with the mouse in headless Chromium.

One notebook (homer.obj, a humanoid) is opened once per module; before each test its cells are
run again (Run All: a fresh Rig and editor in the same page), so every test starts from the
notebook's own state and makes what it needs itself, as a rigger would: paint a focal stroke,
paint a falloff stroke, drag a warp-curve point, switch display modes, add a second deformer,
undo. Each step checks the Rig in the kernel (masks, weights, history) and the canvas (colors
counted in a screenshot, kept in test-artifacts/).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from .conftest import copy_mesh, opened, settle, write_notebook
from .labpage import LabPage, changed_pixels, count_dark, count_foreground, count_hue

pytestmark = pytest.mark.browser

NOTEBOOK = "editor_homer.ipynb"
FOCAL_HUE, FALLOFF_HUE = 6.0, 40.0  # widget.colors.FOCAL_RGB / FALLOFF_RGB


@pytest.fixture(scope="module")
def module_page(lab, browser, artifacts):
    mesh = copy_mesh(lab, "homer.obj")
    write_notebook(lab["root"] / NOTEBOOK, mesh)
    with opened(browser, lab, NOTEBOOK, artifacts, HELPERS) as page:
        yield page


@pytest.fixture
def lab_page(module_page):
    """The module's page with its notebook run again: a fresh editor, whatever earlier tests did."""
    module_page.rerun(HELPERS)
    return module_page


# Test-side helpers run in the kernel: where on the canvas a visible vertex is.
HELPERS = """
import numpy as _np
from falloff.engine import selection as _S
def _visible_px(ndc_targets):
    vp = editor.viewport
    m = editor.mesh
    vpm = vp.view_projection()
    ndc, front = _S.project(m, vpm)
    vis = _S.visible(m, vpm)
    out = []
    for t in ndc_targets:
        d = _np.linalg.norm(ndc[:, :2] - _np.asarray(t), axis=1)
        d[~vis] = _np.inf
        for i in _np.argsort(d)[:200]:  # nearest visible vertex well inside the silhouette
            hit = _S.pick(m, vpm, ndc[i, :2])
            if hit is not None and _np.linalg.norm(hit[1] - m.vertices[i]) < 0.002 * m.scale:
                break
        out.append([int(i)] + vp.ndc_to_pixels(ndc[i, :2])[0].tolist())
    return out
"""


def visible_points(page: LabPage, ndc_targets) -> tuple[list[int], np.ndarray]:
    rows = page.value(f"_visible_px({[list(map(float, t)) for t in ndc_targets]})")
    return [r[0] for r in rows], np.array([r[1:] for r in rows])


def events(page: LabPage) -> str:
    """The editor's recent mouse / draw events, compacted (for failure messages)."""
    ev = page.value("[e[1] for e in editor.events]", settle=False)
    out = []
    for e in ev:
        if out and out[-1][0] == e:
            out[-1][1] += 1
        else:
            out.append([e, 1])
    return " ".join(f"{e}x{n}" if n > 1 else e for e, n in out)


FOCAL_STROKE = [(-0.02, 0.42), (0.0, 0.40), (0.02, 0.42), (0.04, 0.40)]  # NDC, across the chest
FALLOFF_STROKE = [(-0.12, 0.30), (-0.06, 0.28), (0.0, 0.27), (0.06, 0.28), (0.12, 0.30)]


def paint(page: LabPage, target: str, ndc_targets) -> tuple[list[int], np.ndarray]:
    """A brush stroke with the mouse in Paint mode on ``target`` ("Focal" / "Falloff") through the
    visible vertices nearest ``ndc_targets``; returns their ids and canvas pixels."""
    page.click_button("falloff-mode", "Paint")
    page.click_button("falloff-target", target)
    ids, px = visible_points(page, ndc_targets)
    page.stroke(px)
    settle(page)
    return ids, px


def paint_regions(page: LabPage) -> None:
    """The focal and falloff strokes of the tests below, painted with the mouse (two undo steps)."""
    paint(page, "Focal", FOCAL_STROKE)
    paint(page, "Falloff", FALLOFF_STROKE)
    st = page.value("[len(editor.rig[0].focal), len(editor.rig[0].falloff), editor.rig.history]")
    assert st[0] > 10 and st[1] > 10 and st[2] == ["brush stroke", "brush stroke"], (st, events(page))


def test_editor_shows_the_mesh(lab_page):
    img = lab_page.snap("01-initial")
    lab_page.snap_page("01-initial-editor")
    fg = count_foreground(img)
    assert fg > 0.08 * img.width * img.height, "the mesh is not drawn (blank canvas)"
    info = lab_page.value("[editor.mesh.n_vertices, editor.rig.names, editor.last_error]")
    assert info == [6002, ["deformer1"], None]


def test_orbit_drag_never_paints_and_reset_view(lab_page):
    p = lab_page
    p.click_button("falloff-mode", "Orbit")
    cam0 = p.value("list(editor.viewport.camera.position)")
    box = p.canvas_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    p.drag((cx, cy), (cx + 120, cy + 30), steps=12)
    settle(p)
    st = p.value(
        "dict(cam=list(editor.viewport.camera.position), focal=len(editor.rig[0].focal), h=editor.rig.history)"
    )
    assert st["focal"] == 0 and st["h"] == [], "an orbit drag painted"
    assert np.linalg.norm(np.subtract(st["cam"], cam0)) > 0.05, "the orbit drag did not turn the camera"
    p.snap("01-orbited")
    p.click(".falloff-reset")
    settle(p)
    np.testing.assert_allclose(p.value("list(editor.viewport.camera.position)"), cam0, atol=1e-9)
    p.page.locator(".falloff-editor .widget-checkbox", has_text="Wireframe").locator("input").check()
    settle(p)
    wire = p.snap("01-wireframe")
    assert p.value("editor.viewport.wireframe.visible") is True
    plain = p.snap("01-initial")
    p.page.locator(".falloff-editor .widget-checkbox", has_text="Wireframe").locator("input").uncheck()
    settle(p)
    assert changed_pixels(wire, p.snap("01-initial")) > 500 or changed_pixels(wire, plain) > 500


def test_paint_focal_stroke(lab_page):
    p = lab_page
    before = p.snap("02-before-focal")
    ids, _ = paint(p, "Focal", FOCAL_STROKE)
    st = p.value(
        "dict(focal=editor.rig[0].focal.tolist(), history=editor.rig.history, err=editor.last_error,"
        " w=editor.rig.deformer_weights(0).tolist())"
    )
    assert st["err"] is None
    assert st["history"] == ["brush stroke"], ("one stroke must be one undo step", events(p))
    focal = set(st["focal"])
    assert len(focal) > 10
    assert set(ids[:1]) <= focal and set(ids[-1:]) <= focal, "the stroke's ends were not painted"
    w = np.array(st["w"])
    assert np.all(w[list(focal)] == 1.0)
    after = p.snap_changed("02-after-focal", before)
    assert count_hue(after, FOCAL_HUE) > 200 > count_hue(before, FOCAL_HUE)
    assert changed_pixels(before, after) > 200


def test_paint_falloff_stroke(lab_page):
    p = lab_page
    paint(p, "Focal", FOCAL_STROKE)
    p.page.mouse.move(5, 5)
    before = p.snap("03-before-falloff")
    ids, px = paint(p, "Falloff", FALLOFF_STROKE)
    st = p.value(
        "dict(focal=len(editor.rig[0].focal), falloff=editor.rig[0].falloff.tolist(),"
        " history=editor.rig.history, w=editor.rig.deformer_weights(0).tolist())"
    )
    assert st["history"] == ["brush stroke", "brush stroke"], events(p)
    assert st["focal"] > 10
    fall = np.array(st["falloff"])
    assert len(fall) > 10 and set(ids) & set(fall.tolist())
    w = np.array(st["w"])
    inner = w[fall]
    assert np.all((inner >= 0) & (inner <= 1)) and inner.max() > inner.min()
    # the hover readout shows the numbers under the mouse
    ((x, y),) = p.to_page([px[2]])
    p.page.mouse.move(x, y)
    p.page.wait_for_timeout(300)
    settle(p)
    text = p.page.locator(".falloff-readout").first.inner_text()
    assert "D_focal" in text and "raw W" in text and "warped W" in text and f"vertex {ids[2]}" in text, text
    p.page.mouse.move(5, 5)
    after = p.snap_changed("03-after-falloff", before)
    assert count_hue(after, FALLOFF_HUE) > 200 > count_hue(before, FALLOFF_HUE)
    assert count_hue(after, FOCAL_HUE) > 100


def test_weights_display(lab_page):
    p = lab_page
    paint_regions(p)
    p.page.mouse.move(5, 5)
    before = p.snap("04-before-weights")
    p.click_button("falloff-display", "Weights")
    settle(p)
    after = p.snap_changed("04-weights", before)
    assert p.value("editor.display") == "weights"
    # weights display: gray ramp, focal (W = 1) darkest, no region colors left
    assert count_hue(after, FOCAL_HUE) < 50 and count_hue(after, FALLOFF_HUE) < 50
    assert count_dark(after) > 100
    assert changed_pixels(before, after) > 200


def test_drag_warp_curve_point(lab_page):
    p = lab_page
    paint_regions(p)
    p.page.mouse.move(5, 5)
    p.click_button("falloff-display", "Weights")  # the weights show the warp's change
    p.click_button("falloff-warp-preset", "Custom")
    settle(p)
    before_w = np.array(p.value("editor.rig.deformer_weights(0).tolist()"))
    before = p.snap("05-before-curve")
    dots = p.page.locator(".falloff-curve path.dot")
    assert dots.count() == 5
    x, y = p.center_of(".falloff-curve path.dot", 2)
    m = p.page.mouse
    m.move(x, y)
    m.down()
    for k in range(1, 9):
        m.move(x, y + 9 * k)  # drag down: warped W at raw 0.5 drops
        time.sleep(0.05)
    m.up()
    settle(p)
    st = p.value("dict(kind=editor.rig[0].warp.kind, pts=editor.rig[0].warp.points.tolist(), h=editor.rig.history)")
    assert st["kind"] == "custom"
    assert st["pts"][2][1] < 0.4, st["pts"]
    assert st["h"][-2:] == ["warp deformer1", "warp curve"], st["h"]  # the preset, then one drag = one step
    after_w = np.array(p.value("editor.rig.deformer_weights(0).tolist()"))
    assert np.sum(after_w < before_w - 1e-6) > 10
    after = p.snap_changed("05-after-curve", before)
    assert changed_pixels(before, after) > 50
    p.page.locator(".falloff-curve").first.screenshot(path=str(p.artifacts / "05-curve-editor.png"))


def test_blend_and_second_deformer(lab_page):
    p = lab_page
    paint_regions(p)
    p.page.mouse.move(5, 5)
    p.click_button("falloff-display", "Blend")
    settle(p)
    one = p.snap("06-blend-one")
    c0, c1 = p.value("editor.rig.colors") + [None]
    p.click(".falloff-add-deformer")
    settle(p)
    st = p.value("[editor.rig.names, editor.active, editor.rig.colors]")
    assert st[0] == ["deformer1", "deformer2"] and st[1] == "deformer2"
    p.click_button("falloff-target", "Focal")
    ids, px = visible_points(p, [(0.05, -0.1), (0.08, -0.12), (0.11, -0.14)])
    p.stroke(px)
    settle(p)
    n2 = p.value("len(editor.rig['deformer2'].focal)")
    assert n2 > 5
    two = p.snap_changed("06-blend-two", one)
    hue0 = _hue(st[2][0])
    hue1 = _hue(st[2][1])
    assert count_hue(two, hue0, 12) > 100, "first deformer's color missing in blend view"
    assert count_hue(two, hue1, 12) > 50 > count_hue(one, hue1, 12), "second deformer's color missing"
    p.snap_page("06-editor-blend")
    # undo: the second deformer's stroke goes away, in the rig and on the canvas
    p.click(".falloff-undo")
    settle(p)
    assert p.value("len(editor.rig['deformer2'].focal)") == 0
    undone = p.snap_changed("07-after-undo", two)
    assert count_hue(undone, hue1, 12) < 50
    assert changed_pixels(two, undone) > 50


def test_deformed_display_moves_the_mesh(lab_page):
    p = lab_page
    paint_regions(p)
    p.page.mouse.move(5, 5)
    p.click(".falloff-add-deformer")  # a second deformer, then back to the painted one by its name
    settle(p)
    p.page.locator(".falloff-deformer-name", has_text="deformer1").first.click()
    settle(p)
    assert p.value("editor.active") == "deformer1"
    p.click_button("falloff-display", "Deformed")
    selects = p.page.locator(".falloff-deformers select")
    selects.nth(1).select_option(label="Joint (matrix)")
    selects.nth(2).select_option(label="Anchor to rest")  # the falloff blends into the rest pose
    settle(p)
    assert p.value("[editor.rig.blend, editor.rig[0].control.kind]") == ["anchor", "matrix"]
    before = p.snap("08-before-deform")
    handle = p.page.locator(".falloff-editor .widget-slider", has_text="Move Y").locator(".noUi-handle").first
    handle.scroll_into_view_if_needed()
    hb = handle.bounding_box()
    p.drag(
        (hb["x"] + hb["width"] / 2, hb["y"] + hb["height"] / 2),
        (hb["x"] + hb["width"] / 2 + 25, hb["y"] + hb["height"] / 2),
    )
    settle(p)
    moved = p.value(
        "[float(_np.abs(editor.viewport.position_attr.array - editor.mesh.vertices).max()),"
        " float(_np.abs(editor.rig.deform() - editor.mesh.vertices).max())]"
    )
    assert moved[0] > 0.01 and moved[1] > 0.01
    after = p.snap_changed("08-deformed", before)
    p.snap_page("08-editor-deformed")
    assert changed_pixels(before, after) > 100


def _hue(hex_color: str) -> float:
    import colorsys

    r, g, b = (int(hex_color.lstrip("#")[i : i + 2], 16) / 255 for i in (0, 2, 4))
    return colorsys.rgb_to_hsv(r, g, b)[0] * 360.0


def test_marquee_and_lasso_select_visible_vertices(lab_page):
    p = lab_page
    p.click_button("falloff-display", "Regions")
    p.click(".falloff-add-deformer")
    settle(p)
    p.page.locator(".falloff-deformer-name", has_text="deformer2").first.click()
    p.click_button("falloff-mode", "Paint")  # in Orbit mode a drag turns the camera
    p.click_button("falloff-tool", "Marquee")
    p.click_button("falloff-target", "Focal")
    p.click_button("falloff-op", "Add")
    settle(p)
    box = p.canvas_box()
    w, h = box["width"], box["height"]
    a, b = (box["x"] + 0.40 * w, box["y"] + 0.50 * h), (box["x"] + 0.60 * w, box["y"] + 0.62 * h)
    p.drag(a, b, steps=10)
    settle(p)
    # expected: the vertices the camera sees inside that rectangle (the back of the body is not)
    ndc_a = [2 * 0.40 - 1, 1 - 2 * 0.50]
    ndc_b = [2 * 0.60 - 1, 1 - 2 * 0.62]
    vpm = "editor.viewport.view_projection()"
    st = p.value(
        f"dict(got=editor.rig['deformer2'].focal.tolist(), h=editor.rig.history[-1],"
        f" front=_np.flatnonzero(_S.marquee(editor.mesh, {vpm}, {ndc_a}, {ndc_b})).tolist(),"
        f" all=_np.flatnonzero(_S.marquee(editor.mesh, {vpm}, {ndc_a}, {ndc_b}, visible_only=False)).tolist())"
    )
    got, front, every = set(st["got"]), set(st["front"]), set(st["all"])
    assert st["h"] == "marquee selection"
    assert len(front) > 50 and len(every) > len(front) + 50  # the body's back is hidden
    # the mouse lands within a pixel of the asked corners: compare with a small tolerance
    assert len(got ^ front) <= 0.05 * len(front), (len(got), len(front))
    assert not got & (every - front) - front
    after = p.snap("09-marquee")
    assert count_hue(after, FOCAL_HUE) > 500
    # lasso: subtract a triangle from the marquee selection
    p.click_button("falloff-tool", "Lasso")
    p.click_button("falloff-op", "Subtract")
    pts = p.to_page([(0.40 * w, 0.50 * h), (0.60 * w, 0.50 * h), (0.60 * w, 0.62 * h)])
    m = p.page.mouse
    m.move(*pts[0])
    m.down()
    for q in pts[1:] + pts[:1]:
        m.move(*q, steps=6)
    m.up()
    settle(p)
    left = set(p.value("editor.rig['deformer2'].focal.tolist()"))
    assert 0 < len(left) < len(got) and left <= got
    p.snap("10-lasso")
    p.snap_page("10-editor-lasso")
