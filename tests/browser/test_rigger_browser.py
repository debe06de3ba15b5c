"""Issue 12 in a real JupyterLab: the editor as a rigger expects it, driven with the mouse and keys.

One notebook (homer, a symmetric character) is opened once per module and run again before each
test (Run All: a fresh Rig and editor in the same page), so each test sets up what it needs itself.
Each checks the Rig in the kernel and the canvas pixels (screenshots in test-artifacts/browser/,
prefix 2x-).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from .conftest import VIEWPORT, copy_mesh, opened, settle, write_notebook
from .labpage import LabPage, changed_pixels, count_foreground, count_hue
from .test_editor_browser import HELPERS, visible_points

pytestmark = pytest.mark.browser

NOTEBOOK = "rigger_homer.ipynb"
HOVER_HUE, LOCKED_HUE, CONTROL_HUE, CORRECTED_HUE, FOCAL_HUE = 210.0, 0.0, 359.0, 173.0, 6.0

# kernel-side helpers: screen positions of the surface *as displayed* (deformed or not)
SHOWN = """
from falloff.engine import paint as _P
from falloff.engine import Mesh as _Mesh
from falloff.engine import Warp as _Warp
def _shown_px(ids):
    vp = editor.viewport
    pos = _np.asarray(vp.position_attr.array, dtype=float)
    vpm = vp.view_projection()
    h = _np.c_[pos[ids], _np.ones(len(ids))] @ vpm.T
    return vp.ndc_to_pixels(h[:, :2] / h[:, 3:4]).tolist()
def _ndc(px):
    vp = editor.viewport
    return [2 * px[0] / vp.width - 1, 1 - 2 * px[1] / vp.height]
_v = editor.mesh.vertices
_top = _v[:, 1].max()
HEAD = _np.flatnonzero(_v[:, 1] > _top - 0.17)
NECK = _np.flatnonzero((_v[:, 1] <= _top - 0.17) & (_v[:, 1] > _top - 0.27))
"""


@pytest.fixture(scope="module")
def module_page(lab, browser, artifacts):
    mesh = copy_mesh(lab, "homer.obj")
    write_notebook(lab["root"] / NOTEBOOK, mesh, width=560, height=460)
    with opened(browser, lab, NOTEBOOK, artifacts, HELPERS, SHOWN) as p:
        yield p


@pytest.fixture
def page(module_page):
    """The module's page with its notebook run again: a fresh editor, whatever earlier tests did."""
    module_page.rerun(HELPERS, SHOWN)
    return module_page


def paint_focal_patch(p: LabPage, ndc) -> int:
    """Paint a focal patch with the mouse (Paint mode, Focal) on the visible vertex nearest ``ndc``;
    returns that vertex, which the stroke covers."""
    p.click_button("falloff-mode", "Paint")
    p.click_button("falloff-target", "Focal")
    ids, px = visible_points(p, [ndc])
    p.stroke(np.array([px[0], px[0] + [12, 0]]))
    settle(p)
    st = p.value("[editor.rig[0].focal.tolist(), editor.rig.history[-1]]")
    assert ids[0] in st[0] and len(st[0]) > 5 and st[1] == "brush stroke", st
    p.page.mouse.move(5, 5)
    return ids[0]


def box_of(p: LabPage, selector: str) -> dict:
    el = p.page.locator(selector).first
    el.scroll_into_view_if_needed()
    return el.bounding_box()


def status_offset(p: LabPage) -> float:
    """How far below the editor's top the status line sits (in CSS pixels; a page scroll cancels out)."""
    return p.page.evaluate(
        "() => { const ed = document.querySelector('.falloff-editor');"
        " return ed.querySelector('.falloff-status').getBoundingClientRect().top - ed.getBoundingClientRect().top; }"
    )


def hover(p: LabPage, canvas_px) -> None:
    ((x, y),) = p.to_page([canvas_px])
    p.page.mouse.move(x, y, steps=3)
    p.page.wait_for_timeout(300)


def crop(img, xy, half=28):
    x, y = int(xy[0]), int(xy[1])
    return img.crop((max(0, x - half), max(0, y - half), x + half, y + half))


# ---------------------------------------------------------------------------------- defect 6
def test_layout_fits_a_laptop_beside_the_side_bar(page):
    p = page
    p.page.set_viewport_size({"width": 1280, "height": 900})
    p.page.evaluate(
        "() => { const s = window.jupyterapp.shell; if (s.leftCollapsed) "
        "window.jupyterapp.commands.execute('application:toggle-left-area'); }"
    )
    p.page.wait_for_timeout(800)
    try:
        geo = p.page.evaluate(
            """() => {
            const ed = document.querySelector('.falloff-editor');
            const out = ed.closest('.jp-OutputArea-output');
            const r = (e) => e.getBoundingClientRect();
            return {ed: r(ed).right, out: r(out).right, scroll: out.scrollWidth, client: out.clientWidth,
                    canvas: r(ed.querySelector('.falloff-viewport canvas')),
                    panel: r(ed.querySelector('.falloff-deformers')), left: !window.jupyterapp.shell.leftCollapsed};
        }"""
        )
        assert geo["left"], "the side bar is not open"
        assert geo["scroll"] <= geo["client"] + 1, f"the editor overflows the output area: {geo}"
        assert geo["ed"] <= geo["out"] + 1
        # too narrow for side by side: the deformer panel folds under the viewport
        out_width = p.page.evaluate(
            "() => document.querySelector('.falloff-editor').closest('.jp-OutputArea-output').clientWidth"
        )
        if out_width < geo["canvas"]["width"] + 18 + 320:
            assert geo["panel"]["top"] >= geo["canvas"]["bottom"] - 1, geo
        p.snap_page("20-laptop-1280")
        img = p.snap("20-laptop-canvas")
        assert count_foreground(img) > 0.05 * img.width * img.height
    finally:
        p.page.evaluate(
            "() => { const s = window.jupyterapp.shell; if (!s.leftCollapsed) "
            "window.jupyterapp.commands.execute('application:toggle-left-area'); }"
        )
        p.page.set_viewport_size(VIEWPORT)
        p.page.wait_for_timeout(600)
    # at 1440 without the side bar the panel sits beside the viewport
    canvas, panel = box_of(p, ".falloff-viewport canvas"), box_of(p, ".falloff-deformers")
    assert panel["x"] > canvas["x"] + canvas["width"] - 1


def test_viewport_resizes_with_the_grip(page):
    p = page
    before = p.snap("20-before-resize")
    # the grip in the middle of the window, as a person scrolls it: a drag from the window's bottom
    # edge leaves the page at once (mouseleave ends the resize)
    p.page.locator(".falloff-grip").first.evaluate("e => e.scrollIntoView({block: 'center'})")
    g = p.page.locator(".falloff-grip").first.bounding_box()
    start = (g["x"] + 10, g["y"] + g["height"] / 2)
    m = p.page.mouse
    m.move(*start)
    m.down()
    for k in range(1, 9):
        m.move(start[0] + 10 * k, start[1] + 10 * k)
        time.sleep(0.06)
    m.up()
    settle(p)
    size = p.value("[editor.viewport.renderer.width, editor.viewport.renderer.height]")
    assert size[0] > 560 + 40 and size[1] > 460 + 40, size
    after = p.snap("20-after-resize")
    assert after.size[1] > before.size[1] + 40 and count_foreground(after) > 0.05 * after.width * after.height
    p.run("editor.resize(560, 460)")
    settle(p)


def test_readout_does_not_reflow_and_the_curve_end_is_free(page):
    p = page
    y0 = status_offset(p)
    _, px = visible_points(p, [(0.0, 0.3)])
    hover(p, px[0])
    settle(p)
    assert "D_focal" in p.page.locator(".falloff-readout").first.inner_text()
    assert abs(status_offset(p) - y0) < 1, "the hover readout moved the page"
    p.page.mouse.move(5, 5)
    # every curve point is grabbable: the last one, (1, 1), is on top where it is drawn
    dots = p.page.locator(".falloff-curve path.dot")
    assert dots.count() == 5, "the default cubic shows no points"
    last = dots.nth(4)
    last.scroll_into_view_if_needed()
    b = last.bounding_box()
    on_top = p.page.evaluate(
        "([x, y]) => { const e = document.elementFromPoint(x, y); return e && e.classList.contains('dot'); }",
        [b["x"] + b["width"] / 2, b["y"] + b["height"] / 2],
    )
    assert on_top, "something covers the curve's (1, 1) point"
    panel = p.page.locator(".falloff-deformers").first.inner_text()
    shows = p.page.locator(".falloff-display").first.inner_text()
    assert "Combine" in panel and "Blend" not in panel.replace("Blend display", "") and "Blend" in shows


# ---------------------------------------------------------------------------------- defect 7
def test_radius_units_hover_highlight_and_undo_note(page):
    p = page
    label = p.page.locator(".falloff-radius-label").first.inner_text()
    r, scale = p.value("[editor.radius.value, editor.mesh.scale]")
    assert f"{r:.3g} units" in label and f"{100 * r / scale:.1f} % of size" in label, label
    p.click_button("falloff-mode", "Paint")
    ids, px = visible_points(p, [(0.05, -0.05)])
    p.page.mouse.move(5, 5)
    settle(p)
    away = p.snap("21-no-hover")
    hover(p, px[0])
    settle(p)
    st = p.value("[editor.hovered_vertex, bool(editor.viewport.hover_marker.visible)]")
    assert st[1] and st[0] is not None
    near = crop(p.snap("21-hover"), px[0])
    assert count_hue(near, HOVER_HUE, 20, min_sat=0.5) > 8 > count_hue(crop(away, px[0]), HOVER_HUE, 20, min_sat=0.5)
    p.stroke(np.array([px[0], px[0] + [6, 0]]))
    settle(p)
    assert p.value("editor.rig.history[-1]") == "brush stroke"
    p.click(".falloff-undo")
    p.page.wait_for_timeout(1500)  # the redraw after the undo has come and gone
    assert "undid brush stroke" in p.page.locator(".falloff-status").first.inner_text()
    p.page.mouse.move(5, 5)


# ---------------------------------------------------------------------------------- defect 2
def test_locked_deformer_stroke_says_so(page):
    p = page
    p.click_button("falloff-mode", "Paint")  # a stroke, not an orbit drag
    ids, px = visible_points(p, [(-0.1, -0.1)])
    hover(p, px[0])
    settle(p)
    free = crop(p.snap("22-cursor-free"), px[0])
    p.page.locator(".falloff-deformer-list .widget-toggle-button").nth(1).click()  # the lock
    settle(p)
    assert p.value("editor.rig.is_locked(0)") is True
    p.stroke(np.array([px[0], px[0] + [8, 4]]))
    settle(p)
    status = p.page.locator(".falloff-status").first.inner_text()
    assert "locked" in status and "unlock" in status, status
    assert p.value("[len(editor.rig[0].focal), editor.rig.can_undo]")[0] == 0
    hover(p, px[0] + [1, 1])
    settle(p)
    locked = crop(p.snap("22-cursor-locked"), px[0])
    assert count_hue(locked, LOCKED_HUE, 8, min_sat=0.4) > count_hue(free, LOCKED_HUE, 8, min_sat=0.4) + 100
    p.page.mouse.move(5, 5)
    p.page.locator(".falloff-deformer-list .widget-toggle-button").nth(1).click()
    settle(p)
    assert p.value("editor.rig.is_locked(0)") is False


# ---------------------------------------------------------------------------------- defects 3, 4
def _field(p: LabPage, k: int):
    return p.page.locator(f".falloff-pose-field-{k} input").first


def _drag_handle(p: LabPage, k: int, dx: float, fine: bool = False) -> None:
    h = p.page.locator(f".falloff-pose-slider-{k} .noUi-handle").first
    h.scroll_into_view_if_needed()
    b = h.bounding_box()
    m = p.page.mouse
    m.move(b["x"] + b["width"] / 2, b["y"] + b["height"] / 2)
    if fine:
        p.page.keyboard.down("Shift")
        p.page.wait_for_timeout(900)  # the kernel narrows the slider round its value: the handle moves
        b = h.bounding_box()
    x, y = b["x"] + b["width"] / 2, b["y"] + b["height"] / 2
    m.move(x, y)
    m.down()
    for s in range(1, 7):
        m.move(x + dx * s / 6, y)
        time.sleep(0.05)
    m.up()
    if fine:
        p.page.keyboard.up("Shift")


def test_pose_sliders_follow_undo_redo_code_and_rest(page):
    p = page
    p.run("editor.rig.set_regions(0, focal=HEAD, falloff=NECK); editor.rig.blend = 'anchor'")
    p.click_button("falloff-display", "Deformed")
    p.page.locator(".falloff-deformers select").nth(1).select_option(label="Joint (matrix)")
    settle(p)
    rest = p.snap("23-rest")
    pivot = p.value("editor.rig[0].control.pivot.tolist()")
    ring = p.value(  # the head's vertices next to the neck (those a shrink takes off)
        "editor.mesh.vertices[_np.setdiff1d(HEAD, _np.flatnonzero(_P.S.shrink(editor.mesh, HEAD)))].mean(0).tolist()"
    )
    np.testing.assert_allclose(pivot, ring, atol=1e-9)  # the neck, not the head's middle
    _drag_handle(p, 5, 40)
    settle(p)
    rz = p.value("_P.control_pose(editor.rig[0].control)[1][2]")
    assert abs(rz) > 10
    posed = p.snap_changed("23-posed", rest)
    assert changed_pixels(rest, posed) > 300
    assert float(_field(p, 5).input_value()) == pytest.approx(rz, abs=0.01)
    p.click(".falloff-undo")
    settle(p)
    assert p.value("editor.rig[0].control.is_identity()") is True
    assert float(_field(p, 5).input_value()) == 0.0, "the slider lost sync after Undo"
    p.click(".falloff-redo")
    settle(p)
    assert float(_field(p, 5).input_value()) == pytest.approx(rz, abs=0.01), "the slider lost sync after Redo"
    shown0 = [float(_field(p, k).input_value()) for k in (3, 4, 5)]
    p.run("with editor.rig.edit_control(0) as j: j.rotate(20, (1, 0, 0))")  # a pose set from code
    settle(p)
    angles = p.value("_P.control_pose(editor.rig[0].control)[1].tolist()")
    shown = [float(_field(p, k).input_value()) for k in (3, 4, 5)]
    np.testing.assert_allclose(shown, angles, atol=0.01)
    assert np.abs(np.subtract(shown, shown0)).max() > 3, "the sliders did not follow the code"
    p.click(".falloff-rest")
    settle(p)
    assert p.value("editor.rig[0].control.is_identity()") is True
    back = p.snap("23-rest-again")
    inner = (4, 4, rest.width - 4, rest.height - 4)  # a scroll can shift the canvas shot by a row
    assert changed_pixels(rest.crop(inner), back.crop(inner)) < 100, "Rest pose did not put the head back"
    # numeric entry
    f = _field(p, 4)
    f.click()
    f.fill("12.5")
    f.press("Enter")
    settle(p)
    np.testing.assert_allclose(p.value("_P.control_pose(editor.rig[0].control)[1].tolist()"), [0, 12.5, 0], atol=1e-6)
    # a fine drag with Shift turns far less than a plain drag of the same length
    _drag_handle(p, 4, 30, fine=True)
    settle(p)
    ry_fine = p.value("_P.control_pose(editor.rig[0].control)[1][1]")
    _drag_handle(p, 4, 30)
    settle(p)
    ry_plain = p.value("_P.control_pose(editor.rig[0].control)[1][1]")
    assert 0.2 < abs(ry_fine - 12.5) < 6.0, ry_fine
    assert abs(ry_plain - ry_fine) > 15, (ry_fine, ry_plain)
    p.click(".falloff-rest")
    settle(p)


def test_pivot_tool_places_the_joint_in_the_limb(page):
    p = page
    p.click_button("falloff-display", "Weights")
    p.click_button("falloff-mode", "Paint")
    p.run("editor.rig.set_control(0, None)")  # no joint yet: the click makes one
    p.click_button("falloff-tool", "Pivot")
    settle(p)
    neck = p.value("int(NECK[_np.argmax(editor.mesh.vertices[NECK, 2])])")  # the front of the neck
    (xy,) = p.value(f"_shown_px([{neck}])")
    before = p.snap("24-before-pivot")
    ((x, y),) = p.to_page([xy])
    p.page.mouse.click(x, y)
    settle(p)
    st = p.value(
        f"dict(pivot=editor.rig[0].control.pivot.tolist(),"
        f" expect=(lambda h: (0.5 * (h[0][1] + h[-1][1])).tolist())(_P.limb_hits(editor.mesh,"
        f" editor.viewport.view_projection(), _ndc({list(map(float, xy))}))), h=editor.rig.history[-1],"
        f" front=editor.mesh.vertices[{neck}].tolist(), scale=editor.mesh.scale)"
    )
    assert st["h"] == "control deformer1"
    np.testing.assert_allclose(st["pivot"], st["expect"], atol=0.01 * st["scale"])
    assert st["pivot"][2] < st["front"][2] - 0.02, "the pivot is on the surface, not inside the neck"
    after = p.snap("24-pivot")
    (at,) = p.value("_shown_px([0])") and [
        p.value("(lambda q: editor.viewport.ndc_to_pixels(q[:2] / q[3])[0].tolist())"
                "(editor.viewport.view_projection() @ _np.r_[editor.rig[0].control.pivot, 1.0])")
    ]  # fmt: skip
    assert count_hue(crop(after, at, 12), CONTROL_HUE, 10, min_sat=0.5) > 10 > count_hue(
        crop(before, at, 12), CONTROL_HUE, 10, min_sat=0.5
    ), "the joint is not drawn where it was placed"
    p.click_button("falloff-tool", "Brush")


# ---------------------------------------------------------------------------------- defect 5
def test_warp_handles_monotone_custom_and_readout_refresh(page):
    p = page
    p.run("editor.rig.set_regions(0, focal=HEAD, falloff=NECK); editor.rig.set_warp(0, _Warp.cubic())")
    p.click_button("falloff-mode", "Orbit")
    p.click_button("falloff-display", "Weights")
    settle(p)
    w = np.array(p.value("editor.rig.deformer_weights(0).tolist()"))
    mid = p.value("int(NECK[_np.argmin(_np.abs(editor.rig.deformer_weights(0)[NECK] - 0.5))])")
    (xy,) = p.value(f"_shown_px([{mid}])")
    hover(p, xy)
    settle(p)
    text0 = p.page.locator(".falloff-readout").first.inner_text()
    before = p.snap("25-before-curve")
    dots = p.page.locator(".falloff-curve path.dot")
    assert dots.count() == 5
    x, y = p.center_of(".falloff-curve path.dot", 3)  # the cubic's point at raw 0.75, dragged far down
    m = p.page.mouse
    m.move(x, y)
    m.down()
    for k in range(1, 9):
        m.move(x, y + 16 * k)
        time.sleep(0.05)
    m.up()
    settle(p)
    st = p.value("dict(kind=editor.rig[0].warp.kind, pts=editor.rig[0].warp.points.tolist())")
    assert st["kind"] == "custom"
    ys = np.array(st["pts"])[:, 1]
    assert ys[3] < 0.5 and np.all(np.diff(ys) >= 0), st["pts"]
    after_w = np.array(p.value("editor.rig.deformer_weights(0).tolist()"))
    assert np.sum(after_w < w - 1e-6) > 10
    after = p.snap_changed("25-after-curve", before)
    assert changed_pixels(before, after) > 50
    # the readout of the vertex last hovered shows the new warp without a new hover
    text1 = p.page.locator(".falloff-readout").first.inner_text()
    same_vertex = text0.split("(")[0] == text1.split("(")[0]
    warped = [float(t.split("warped W")[1].split()[0]) for t in (text0, text1)]
    assert same_vertex and warped[1] < warped[0] - 1e-3, (text0, text1)


# ---------------------------------------------------------------------------------- defect 1
def test_deformed_display_paints_what_is_shown(page):
    p = page
    p.click_button("falloff-display", "Deformed")
    p.run(  # the head moves aside on its joint
        "editor.rig.set_regions(0, focal=HEAD, falloff=NECK); editor.rig.blend = 'anchor'\n"
        "editor.rig.set_control(0, _P.default_control(editor.rig, 0, 'matrix').translate([0.12, 0.0, 0.0]))"
    )
    p.click(".falloff-add-deformer")
    settle(p)
    assert p.value("editor.active") == "deformer2"
    # a head vertex where it is drawn now, far from where it rests
    st = p.value(
        "(lambda vis: dict(ids=[int(i) for i in HEAD if vis[i]][::40]))"
        "(_P.S.visible(_Mesh(_np.asarray(editor.viewport.position_attr.array, float), editor.mesh.faces),"
        " editor.viewport.view_projection()))"
    )
    target = st["ids"][len(st["ids"]) // 2]
    (xy,) = p.value(f"_shown_px([{target}])")
    rest_hit = p.value(
        f"(lambda h: None if h is None else int(_S.nearest_vertex(editor.mesh, h[1], h[0])))"
        f"(_S.pick(editor.mesh, editor.viewport.view_projection(), _ndc({list(map(float, xy))})))"
    )
    before = p.snap("26-before-deformed-paint")
    p.click_button("falloff-mode", "Paint")
    p.run("editor.radius.value = 0.02")
    p.stroke(np.array([xy, np.asarray(xy) + [3, 0]]))
    settle(p)
    focal = set(p.value("editor.rig['deformer2'].focal.tolist()"))
    assert target in focal, "the stroke did not land where the head is drawn"
    if rest_hit is not None:
        assert rest_hit not in focal, "the stroke landed on the rest-pose surface under the mouse"
    p.page.mouse.move(5, 5)
    after = p.snap_changed("26-after-deformed-paint", before)
    # the new colour is drawn where the stroke went, and nowhere else
    here = changed_pixels(crop(before, xy, 25), crop(after, xy, 25))
    assert here > 30, "the canvas did not change under the stroke"
    assert changed_pixels(before, after) - here < here, "the stroke coloured somewhere else"


# ---------------------------------------------------------------------------------- symmetry, weight brushes
def test_symmetry_stroke_paints_both_sides(page):
    p = page
    assert p.value("[editor.rig.names, len(editor.rig[0].focal), editor.rig.history]") == [["deformer1"], 0, []]
    p.click_button("falloff-mode", "Paint")
    p.click_button("falloff-target", "Focal")
    p.click_button("falloff-display", "Regions")
    p.click(".falloff-symmetry")
    settle(p)
    assert p.value("editor.symmetry") == "x"
    # two visible vertices on one side whose mirror vertices are visible too
    ids = p.value(
        "(lambda m, vis: [int(i) for i in _np.flatnonzero(vis & m.matched & (_v[:, 0] < m.center - 0.12)"
        " & (_v[:, 1] > _v[:, 1].min() + 0.4)) if vis[m.index[i]]][100:101])"
        "(editor.rig.mirror('x'), _S.visible(editor.mesh, editor.viewport.view_projection()))"
    )
    (xy,) = p.value(f"_shown_px({ids})")
    px = np.array([xy, np.asarray(xy) + [4, 0]])
    before = p.snap("27-before-symmetry")
    p.stroke(px)
    settle(p)
    st = p.value(
        f"dict(focal=editor.rig[0].focal.tolist(), m=editor.rig.mirror('x').index[{ids}].tolist(),"
        f" c=editor.rig.mirror('x').center, x=editor.mesh.vertices[editor.rig[0].focal, 0].tolist(),"
        f" h=editor.rig.history)"
    )
    assert st["h"] == ["brush stroke"]
    assert set(st["m"]) <= set(st["focal"]), "the mirror image was not painted"
    xs = np.array(st["x"])
    assert (xs < st["c"]).sum() > 5 and (xs > st["c"]).sum() > 5
    after = p.snap_changed("27-symmetry", before)
    w = after.width
    left = count_hue(after.crop((0, 0, w // 2, after.height)), FOCAL_HUE)
    right = count_hue(after.crop((w // 2, 0, w, after.height)), FOCAL_HUE)
    assert left > 30 and right > 30, (left, right)


def test_weight_brush_stroke_corrects_and_marks(page):
    p = page
    target = paint_focal_patch(p, (-0.15, 0.1))
    p.run(
        "_f = _P.region_mask(editor.rig, 0, 'focal')\n"
        "editor.rig.set_regions(0, falloff=_P.S.grow(editor.mesh, _f, 6) & ~_f)"
    )
    p.click_button("falloff-display", "Weights")
    p.click_button("falloff-brush", "Value")
    settle(p)
    p.run("editor.brush_value = 0.0; editor.brush_strength = 1.0; editor.radius.value = 0.03")
    assert p.value(f"float(editor.rig.deformer_weights(0)[{target}])") == 1.0  # focal: W = 1 before
    (xy,) = p.value(f"_shown_px([{target}])")
    before = p.snap("28-before-weight-brush")
    p.stroke(np.array([xy, np.asarray(xy) + [4, 2]]))
    settle(p)
    st = p.value(
        "dict(h=editor.rig.history[-1], n=int(_P.corrected_mask(editor.rig[0], editor.mesh.n_vertices).sum()),"
        f" w=float(editor.rig.deformer_weights(0)[{target}]))"
    )
    assert st["h"] == "brush stroke" and st["n"] > 4 and st["w"] < 0.5, st
    p.page.mouse.move(5, 5)
    after = p.snap_changed("28-weight-brush", before)
    assert count_hue(after, CORRECTED_HUE, 15, min_sat=0.3) > 30 > count_hue(before, CORRECTED_HUE, 15, min_sat=0.3)
    p.click(".falloff-clear-corrections")
    settle(p)
    assert p.value("int(_P.corrected_mask(editor.rig[0], editor.mesh.n_vertices).sum())") == 0
    p.click_button("falloff-brush", "Regions")


# ---------------------------------------------------------------------------------- keys
def test_keys_over_the_viewport_never_reach_command_mode(page):
    p = page
    pg = p.page
    paint_focal_patch(p, (0.0, 0.3))  # a region to see and an undo step to take
    p.click(".falloff-symmetry")
    settle(p)
    assert p.value("editor.symmetry") == "x"
    p.click_button("falloff-display", "Weights")  # the "1" key below must bring the regions back
    settle(p)
    # command mode: click the notebook beside the cells, then point at the viewport (no click)
    pg.locator(".jp-Cell").first.locator(".jp-InputPrompt").first.click()
    pg.keyboard.press("Escape")
    pg.wait_for_timeout(300)
    assert pg.evaluate("() => !!document.querySelector('.jp-Notebook.jp-mod-commandMode')")
    cells = pg.locator(".jp-Cell").count()
    box = p.canvas_box()
    pg.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    pg.wait_for_timeout(400)
    before = p.snap("29-before-keys")
    pg.keyboard.press("1")
    pg.keyboard.press("d")
    pg.keyboard.press("d")
    pg.keyboard.press("x")  # symmetry off (it was on); in command mode it would cut the cell
    mode0 = p.value("editor.mode")
    pg.keyboard.press("Tab")
    pg.keyboard.press("m")
    r0 = p.value("editor.radius.value")
    pg.keyboard.press("]")
    settle(p)
    st = p.value("dict(d=editor.display, s=editor.symmetry, mode=editor.mode, tool=editor.tool, r=editor.radius.value)")
    assert pg.locator(".jp-Cell").count() == cells, "a key reached JupyterLab: a cell was deleted or cut"
    assert st["d"] == "regions" and st["s"] is None and st["tool"] == "marquee"
    assert st["mode"] != mode0
    assert st["r"] > r0
    after = p.snap_changed("29-keys-regions", before)
    assert changed_pixels(before, after) > 100 and count_hue(after, FOCAL_HUE) > 50
    pg.keyboard.press("2")
    settle(p)
    assert p.value("editor.display") == "weights"
    n = p.value("len(editor.rig.history)")
    pg.keyboard.press("Control+z")
    settle(p)
    assert p.value("len(editor.rig.history)") == n - 1
    pg.keyboard.press("Control+Shift+z")
    settle(p)
    assert p.value("len(editor.rig.history)") == n
    assert pg.locator(".jp-Cell").count() == cells
    p.snap_page("29-editor-after-keys")
