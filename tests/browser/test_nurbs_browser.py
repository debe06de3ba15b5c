"""The WeightEditor on a NURBS surface in a real JupyterLab, driven with the mouse in headless Chromium.

A notebook builds a bumpy bicubic patch (10 x 10 control points) and shows the editor; it is run
again before each test (Run All: a fresh editor in the same page). The tests
paint control points with a brush stroke, select CVs with a marquee, hover a CV for its readout,
and pose the deformer in the Deformed display; each step checks the Rig in the kernel and the
canvas (screenshots in test-artifacts/).
"""

from __future__ import annotations

import numpy as np
import pytest

from .conftest import opened, settle, write_cells
from .labpage import LabPage, changed_pixels, count_dark, count_foreground, count_hue

pytestmark = pytest.mark.browser

NOTEBOOK = "editor_nurbs.ipynb"
FOCAL_HUE, FALLOFF_HUE = 6.0, 40.0  # widget.colors.FOCAL_RGB / FALLOFF_RGB

SETUP = """\
import numpy as np
from falloff.engine import NurbsSurface, Rig
from falloff.widget import WeightEditor

X, Y = np.meshgrid(np.linspace(-1, 1, 10), np.linspace(-1, 1, 10), indexing="ij")
srf = NurbsSurface(np.stack([X, Y, 0.25 * np.sin(2 * X) * np.cos(2 * Y)], axis=-1), degree=(3, 3), name="patch")
rig = Rig(srf, blend="anchor")
editor = WeightEditor(rig, width=640, height=480, view=(0.3, -0.5, 0.8))
editor
"""

HELPERS = """
import numpy as _np
def _cv_px(cvs, where="greville"):
    vp = editor.viewport
    pts = srf.greville_points() if where == "greville" else srf.points
    m = vp.view_projection()
    h = _np.c_[pts[cvs], _np.ones(len(cvs))] @ m.T
    return vp.ndc_to_pixels(h[:, :2] / h[:, 3:]).tolist()
"""


@pytest.fixture(scope="module")
def module_page(lab, browser, artifacts):
    write_cells(lab["root"] / NOTEBOOK, SETUP, markdown="# Weight editor on a NURBS patch")
    with opened(browser, lab, NOTEBOOK, artifacts, HELPERS) as page:
        yield page


@pytest.fixture
def lab_page(module_page):
    """The module's page with its notebook run again (a fresh patch, Rig and editor): each test makes
    the state it needs itself."""
    module_page.rerun(HELPERS)
    return module_page


def px(page: LabPage, cvs, where="greville") -> np.ndarray:
    return np.array(page.value(f"_cv_px({list(map(int, cvs))}, {where!r})"))


def test_shows_the_surface_and_its_control_net(lab_page):
    img = lab_page.snap("nurbs-01-initial")
    lab_page.snap_page("nurbs-01-editor")
    assert count_foreground(img) > 0.08 * img.width * img.height, "the surface is not drawn (blank canvas)"
    assert count_dark(img) > 800, "no hull lines or control points drawn"
    info = lab_page.value("[editor.mesh.n_vertices, editor.display_mesh.n_vertices, editor.last_error]")
    assert info == [100, 57 * 57, None]
    assert "10 x 10 control points" in lab_page.value("editor.title.value")


def test_brush_stroke_paints_control_points(lab_page):
    p = lab_page
    before = p.snap("nurbs-02-before")
    p.click_button("falloff-mode", "Paint")
    p.value("setattr(editor.radius, 'value', 0.12)")
    cvs = [4 * 10 + 4, 4 * 10 + 5, 4 * 10 + 6]  # along a row, in the middle
    # the stroke runs a little past both ends, so its first and last dabs cover the end CVs even
    # when a busy machine coalesces mouse moves
    ends = px(p, [4 * 10 + 3, 4 * 10 + 7])
    path = px(p, cvs)
    path = np.vstack([0.5 * (ends[0] + path[0]), path, 0.5 * (ends[1] + path[-1])])
    p.stroke(path, steps=6)
    settle(p)
    focal = p.value("editor.rig[editor.active].focal.tolist()")
    assert set(cvs) <= set(focal) <= set(range(43, 48)), focal
    after = p.snap_changed("nurbs-02-focal", before)
    assert count_hue(after, FOCAL_HUE) > count_hue(before, FOCAL_HUE) + 150, "the focal CVs / surface did not turn red"


def test_marquee_selects_control_points(lab_page):
    p = lab_page
    before = p.snap("nurbs-03-before")
    p.click_button("falloff-mode", "Paint")  # in Orbit mode a drag turns the camera
    p.click_button("falloff-tool", "Marquee")
    p.click_button("falloff-target", "Falloff")
    ring = [i * 10 + j for i in range(2, 9) for j in range(2, 9)]
    pts = px(p, ring, "cvs")
    lo, hi = pts.min(axis=0) - 6, pts.max(axis=0) + 6
    box = p.canvas_box()
    p.drag((box["x"] + lo[0], box["y"] + lo[1]), (box["x"] + hi[0], box["y"] + hi[1]), steps=10)
    settle(p)
    st = p.value("dict(fo=editor.rig[editor.active].falloff.tolist(), fc=editor.rig[editor.active].focal.tolist())")
    got = set(st["fo"]) | set(st["fc"])
    inside = set(p.value(
        "[int(i) for i in _np.flatnonzero(_np.all((_np.array(_cv_px(list(range(100)), 'cvs')) >= "
        f"{lo.tolist()}) & (_np.array(_cv_px(list(range(100)), 'cvs')) <= {hi.tolist()}), axis=1))]"
    ))
    assert got == inside | set(st["fc"]) and set(ring) <= got, (sorted(got), sorted(inside))
    after = p.snap_changed("nurbs-03-falloff", before)
    assert count_hue(after, FALLOFF_HUE) > count_hue(before, FALLOFF_HUE) + 150, "the falloff CVs are not amber"


def test_hover_reads_out_a_cv(lab_page):
    p = lab_page
    cv = 3 * 10 + 6
    x, y = px(p, [cv])[0]
    box = p.canvas_box()
    p.page.mouse.move(box["x"] + x, box["y"] + y, steps=4)
    settle(p)
    html = p.value("editor.readout.value")
    assert "CV (3, 6)" in html and "D_focal" in html, html


def test_deformed_display_shows_the_posed_surface(lab_page):
    p = lab_page
    p.run(  # a focal row of CVs inside a falloff ring, posed on a joint from code
        "editor.rig.set_regions(editor.active, focal=[43, 44, 45, 46, 47],"
        " falloff=[i * 10 + j for i in range(2, 9) for j in range(2, 9) if i != 4])\n"
        "from falloff.engine.controls import MatrixControl\n"
        "editor.rig.set_control(editor.active, MatrixControl(pivot=(0, 0, 0)).translate((0, 0, 0.5)))"
    )
    settle(p)
    before = p.snap("nurbs-04-before")
    p.click_button("falloff-display", "Deformed")
    settle(p)
    after = p.snap_changed("nurbs-04-deformed", before)
    assert changed_pixels(before, after) > 2000, "the Deformed display did not move the surface"
    err = p.value(
        "float(_np.abs(editor.viewport.position_attr.array - "
        "editor.rig.deformed_model().evaluate(editor.net_view.tess.u, editor.net_view.tess.v)).max())"
    )
    assert err < 1e-5
