"""Brush latency on a large mesh (ogre.obj, 62k vertices), measured in the browser, not asserted.

For a few single dabs, the time from the mouse press to the first screenshot whose pixels differ
is recorded (screenshot polling, so the figure includes up to one screenshot's duration); then
more dabs are timed inside the page from wrapped WebGL calls (press -> colours uploaded -> the
next frame after the draw), next to the kernel-side times from the editor's event log (press
received -> recolor sent). The numbers are printed and written to
test-artifacts/browser/latency-ogre.json. What the canvas shows is asserted (it changed, ogre is
drawn); no time is.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

from .conftest import copy_mesh, opened, settle, write_cells, write_notebook
from .labpage import changed_pixels, count_foreground, count_hue
from .test_editor_browser import HELPERS, visible_points

pytestmark = pytest.mark.browser

NOTEBOOK = "editor_ogre.ipynb"

# In-page timing without screenshots: WebGL calls are wrapped to time-stamp the press, the first
# large buffer upload after it (the new colours) and the first animation frame after the next
# draw call (the recoloured canvas is on screen). Screenshot polling slows SwiftShader down and
# has a resolution of one screenshot (~130-160 ms here); this has the resolution of a frame.
HOOK_JS = """(big) => {
  if (window.__falloffLatency) return;
  const rec = {down: [], upload: [], draw: [], frame: []};
  const size = (d) => (d && d.byteLength) || 0;
  let pending = false;
  const onDraw = () => {
    rec.draw.push(performance.now());
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => { pending = false; rec.frame.push(performance.now()); });
  };
  for (const C of [window.WebGLRenderingContext, window.WebGL2RenderingContext]) {
    if (!C) continue;
    const P = C.prototype, bd = P.bufferData, bsd = P.bufferSubData, de = P.drawElements, da = P.drawArrays;
    const mark = (d) => { if (size(d) >= big) rec.upload.push(performance.now()); };
    P.bufferData = function (t, d) { mark(d); return bd.apply(this, arguments); };
    P.bufferSubData = function (t, o, d) { mark(d); return bsd.apply(this, arguments); };
    P.drawElements = function () { onDraw(); return de.apply(this, arguments); };
    P.drawArrays = function () { onDraw(); return da.apply(this, arguments); };
  }
  document.addEventListener("mousedown", () => rec.down.push(performance.now()), true);
  rec.take = () => { const out = JSON.parse(JSON.stringify({down: rec.down, upload: rec.upload, frame: rec.frame}));
                     rec.down = []; rec.upload = []; rec.draw = []; rec.frame = []; return out; };
  window.__falloffLatency = rec;
}"""


def _frame_latency(rec: dict) -> dict | None:
    """Press -> colours uploaded -> frame on screen, from one take() of the in-page record."""
    if not rec["down"]:
        return None
    t0 = rec["down"][0]
    up = [t for t in rec["upload"] if t >= t0]
    if not up:
        return None
    fr = [t for t in rec["frame"] if t >= up[0]]
    if not fr:
        return None
    return {"press_to_upload_ms": up[0] - t0, "press_to_frame_ms": fr[0] - t0}


def test_brush_latency_on_ogre(lab, browser, artifacts):
    mesh = copy_mesh(lab, "ogre.obj")
    write_notebook(lab["root"] / NOTEBOOK, mesh)
    t0 = time.monotonic()
    with opened(browser, lab, NOTEBOOK, artifacts, HELPERS, timeout=240) as p:
        settle(p)
        opened_s = time.monotonic() - t0
        img = p.snap("11-ogre-initial")
        assert count_foreground(img) > 0.05 * img.width * img.height, "ogre is not drawn"
        p.click_button("falloff-mode", "Paint")
        targets = [(-0.05, 0.35), (0.05, 0.1), (-0.1, -0.2), (0.1, -0.4), (0.0, 0.5)]
        _, px = visible_points(p, targets)
        p.page.mouse.move(5, 5)  # away from the canvas: no brush marker in the reference shots
        browser_ms, kernel_ms = [], []
        for k, xy in enumerate(px):
            before = p.snap(f"11-ogre-before-{k}")
            ((x, y),) = p.to_page([xy])
            p.page.mouse.move(x, y)
            p.page.wait_for_timeout(300)
            before = p.snap(f"11-ogre-before-{k}")
            start = time.perf_counter()
            p.page.mouse.down()
            changed_at = None
            while time.perf_counter() - start < 10:
                shot = p.snap(f"11-ogre-after-{k}")
                if changed_pixels(before, shot) > 30:
                    changed_at = time.perf_counter()
                    break
            p.page.mouse.up()
            settle(p)
            if changed_at is not None:
                browser_ms.append((changed_at - start) * 1000)
            ev = p.value("[(t, e) for t, e in editor.events]")
            downs = [t for t, e in ev if e == "down"]
            draws = [t for t, e in ev if e.startswith("draw") and downs and t > downs[-1]]
            if downs and draws:
                kernel_ms.append((draws[0] - downs[-1]) * 1000)
        assert browser_ms, "no dab ever changed the canvas"
        # the same dabs timed inside the page (no screenshots while they run)
        p.page.evaluate(HOOK_JS, p.value("len(editor.viewport.lod.vertices)") * 3)  # 3 bytes per drawn vertex
        frame_ms, upload_ms = [], []
        _, px2 = visible_points(p, [(0.0, 0.2), (-0.08, 0.0), (0.08, -0.3), (0.0, -0.1), (-0.05, 0.45)])
        for xy in px2:
            ((x, y),) = p.to_page([xy])
            p.page.mouse.move(x, y)
            p.page.wait_for_timeout(400)
            p.page.evaluate("window.__falloffLatency.take()")  # forget the hover redraws
            p.page.mouse.down()
            p.page.wait_for_timeout(2500)
            p.page.mouse.up()
            settle(p)
            lat = _frame_latency(p.page.evaluate("window.__falloffLatency.take()"))
            if lat is not None:
                frame_ms.append(lat["press_to_frame_ms"])
                upload_ms.append(lat["press_to_upload_ms"])
        # the parts: one screenshot, and a recolor started in the kernel until the canvas shows it
        shots = []
        for _ in range(3):
            t = time.perf_counter()
            base = p.snap("11-ogre-probe")
            shots.append((time.perf_counter() - t) * 1000)
        draw_ms = []
        for k in range(3):
            base = p.snap("11-ogre-probe")
            color = ["[0.2, 0.3, 0.9]", "[0.9, 0.9, 0.2]", "[0.8, 0.8, 0.78]"][k]
            t = time.perf_counter()
            p.run(f"editor.viewport.set_colors(_np.tile({color}, (editor.mesh.n_vertices, 1)))")
            while time.perf_counter() - t < 10:
                if changed_pixels(base, p.snap("11-ogre-probe")) > 30:
                    draw_ms.append((time.perf_counter() - t) * 1000)
                    break
        p.run("editor.request_recompute()")
        focal = p.value("len(editor.rig[0].focal)")
        assert focal > 0
        report = {
            "mesh": "ogre.obj",
            "vertices": p.value("editor.mesh.n_vertices"),
            "open_and_first_draw_s": round(opened_s, 2),
            "press_to_changed_canvas_ms": [round(v) for v in browser_ms],
            "press_to_changed_canvas_ms_median": round(float(np.median(browser_ms))),
            "in_page_press_to_colours_uploaded_ms": [round(v) for v in upload_ms],
            "in_page_press_to_frame_on_screen_ms": [round(v) for v in frame_ms],
            "in_page_press_to_frame_on_screen_ms_median": round(float(np.median(frame_ms))) if frame_ms else None,
            "kernel_press_to_recolor_sent_ms": [round(v, 1) for v in kernel_ms],
            "last_recompute_ms": p.value("editor.last_recompute_ms"),
            "one_screenshot_ms": [round(v) for v in shots],
            "kernel_recolor_to_changed_canvas_ms": [round(v) for v in draw_ms],
            "note": "press_to_changed_canvas is screenshot polling (includes up to one screenshot, ~130-160 ms, "
            "and the polling slows SwiftShader); in_page_* are timed inside the page from WebGL calls: "
            "press -> new colours uploaded -> the next animation frame after the draw",
        }
        (artifacts / "latency-ogre.json").write_text(json.dumps(report, indent=2))
        print("\nbrush latency on ogre:", json.dumps(report, indent=2))
        p.snap_page("11-ogre-editor")


# Every action the issue times, from the input event to the next frame after the new colours (or
# positions) were uploaded, timed inside the page: a dab, Undo, Redo, a display switch, a step of a
# warp-curve drag. Written to test-artifacts/browser/latency-ogre-editor.json; no time is asserted.
HOOK_UP_JS = """() => {
  const rec = window.__falloffLatency;
  if (rec.up) return;
  rec.up = []; rec.move = [];
  // on window, capture phase: d3's drag (bqplot) stops moves there, before they reach the document
  window.addEventListener("mouseup", () => rec.up.push(performance.now()), true);
  window.addEventListener("mousemove", () => rec.move.push(performance.now()), true);
  const take = rec.take;
  rec.take = () => { const out = take(); out.up = rec.up; out.move = rec.move; rec.up = []; rec.move = [];
                     return out; };
}"""


def _median(values: list) -> int | None:
    got = [v for v in values if v is not None]
    return round(float(np.median(got))) if got else None


def _from(rec: dict, start: str) -> float | None:
    """Time from the first ``start`` event ("down" or "up") to the frame after the next upload."""
    if not rec.get(start):
        return None
    t0 = rec[start][0]
    up = [t for t in rec["upload"] if t >= t0]
    fr = [t for t in rec["frame"] if up and t >= up[0]]
    return fr[0] - t0 if fr else None


def test_editor_latency_on_ogre(lab, browser, artifacts):
    mesh = copy_mesh(lab, "ogre.obj")
    write_notebook(lab["root"] / "editor_ogre2.ipynb", mesh)
    with opened(browser, lab, "editor_ogre2.ipynb", artifacts, HELPERS, timeout=240) as p:
        settle(p)
        n = p.value("editor.mesh.n_vertices")
        drawn = p.value("len(editor.viewport.lod.vertices)")
        p.page.evaluate(HOOK_JS, drawn * 3)  # a colour buffer: 3 bytes per drawn vertex
        p.page.evaluate(HOOK_UP_JS)
        take = lambda: p.page.evaluate("window.__falloffLatency.take()")  # noqa: E731
        p.click_button("falloff-mode", "Paint")
        _, px = visible_points(p, [(0.0, 0.2), (-0.08, 0.0), (0.08, -0.3), (0.0, -0.1), (-0.05, 0.45)])
        out: dict[str, list] = {"dab": [], "undo": [], "redo": [], "display": [], "curve_drag": []}
        for xy in px:
            ((x, y),) = p.to_page([xy])
            p.page.mouse.move(x, y)
            p.page.wait_for_timeout(400)
            take()
            p.page.mouse.down()
            p.page.wait_for_timeout(1500)
            p.page.mouse.up()
            settle(p)
            out["dab"].append(_from(take(), "down"))
        p.page.mouse.move(5, 5)
        for what in ("undo", "undo", "undo", "redo", "redo", "redo"):
            settle(p)
            take()
            p.click(f".falloff-{what}")
            p.page.wait_for_timeout(2000)
            out[what].append(_from(take(), "down"))
        for label in ("Weights", "Regions", "Weights", "Regions"):
            settle(p)
            take()
            p.click_button("falloff-display", label)
            p.page.wait_for_timeout(2000)
            out["display"].append(_from(take(), "down"))
        # a falloff round the dabs, so that the warp changes the weights
        p.run(
            "_f = _np.zeros(editor.mesh.n_vertices, bool); _f[editor.rig[0].focal] = True\n"
            "editor.rig.set_regions(0, falloff=_S.grow(editor.mesh, _f, 10) & ~_f)"
        )
        p.click_button("falloff-display", "Weights")
        p.click_button("falloff-warp-preset", "Custom")
        settle(p)
        for k in range(3):
            x, y = p.center_of(".falloff-curve path.dot", 2)
            m = p.page.mouse
            m.move(x, y)
            settle(p)
            take()
            m.down()
            m.move(x, y + (24 if k % 2 == 0 else -24), steps=2)  # the drag's first step
            p.page.wait_for_timeout(2500)
            out["curve_drag"].append(_from(take(), "move"))
            m.up()
            settle(p)
        sent = p.value("getattr(editor.viewport, 'colors_sent', None)")
        report = {
            "mesh": "ogre.obj",
            "vertices": n,
            "ms": {k: [None if v is None else round(v) for v in vs] for k, vs in out.items()},
            "median_ms": {k: _median(vs) for k, vs in out.items()},
            "colour_bytes_per_upload": 3 * drawn,
            "colour_uploads": sent,
            "note": "in-page: input event (press; for the curve one drag step) -> first colour/position upload "
            "after it -> next animation frame; None: nothing was uploaded (nothing changed on screen)",
        }
        (artifacts / "latency-ogre-editor.json").write_text(json.dumps(report, indent=2))
        print("\neditor latency on ogre:", json.dumps(report, indent=2))
        assert any(v is not None for v in out["dab"]), "no dab ever reached the canvas"
        assert any(v is not None for v in out["undo"]), "no undo ever reached the canvas"


def test_dab_latency_on_a_655k_sphere(lab, browser, artifacts):
    """A dab on the 655,362-vertex icosphere, press -> frame, timed in the page (reported, not asserted)."""
    write_cells(
        lab["root"] / "sphere655k.ipynb",
        "import trimesh\nfrom falloff.engine import Mesh, Rig\nfrom falloff.widget import WeightEditor\n"
        "mesh = Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=8))\n"
        "editor = WeightEditor(Rig(mesh), width=640, height=480)\neditor",
    )
    t0 = time.monotonic()
    with opened(browser, lab, "sphere655k.ipynb", artifacts, HELPERS, timeout=400) as p:
        settle(p)
        opened_s = time.monotonic() - t0
        n = p.value("editor.mesh.n_vertices")
        drawn = p.value("len(editor.viewport.lod.vertices)")
        p.page.evaluate(HOOK_JS, drawn * 3)  # a colour buffer: 3 bytes per drawn vertex
        p.click_button("falloff-mode", "Paint")
        _, px = visible_points(p, [(0.0, 0.2), (-0.2, 0.0), (0.2, -0.2)])
        p.page.mouse.move(5, 5)
        p.page.wait_for_timeout(500)
        before = p.snap("12-sphere-before")
        # the level of detail is drawn: the sphere fills the view's middle, not a blank canvas
        assert count_foreground(before) > 0.15 * before.width * before.height, "the sphere is not drawn"
        frame_ms, kernel_ms, upload_ms = [], [], []
        for xy in px:
            ((x, y),) = p.to_page([xy])
            p.page.mouse.move(x, y)
            p.page.wait_for_timeout(1500)
            p.page.evaluate("window.__falloffLatency.take()")
            p.page.mouse.down()
            p.page.wait_for_timeout(6000)
            p.page.mouse.up()
            settle(p)
            lat = _frame_latency(p.page.evaluate("window.__falloffLatency.take()"))
            frame_ms.append(None if lat is None else round(lat["press_to_frame_ms"]))
            upload_ms.append(None if lat is None else round(lat["press_to_upload_ms"]))
            ev = p.value("[(t, e) for t, e in editor.events]")
            downs = [t for t, e in ev if e == "down"]
            draws = [t for t, e in ev if e.startswith("draw") and downs and t > downs[-1]]
            if downs and draws:
                kernel_ms.append(round((draws[0] - downs[-1]) * 1000, 1))
        report = {
            "mesh": "icosphere(8)",
            "vertices": n,
            "drawn_vertices": drawn,
            "drawn_faces": p.value("len(editor.viewport.lod.faces)"),
            "open_and_first_draw_s": round(opened_s, 1),
            "in_page_press_to_colours_uploaded_ms": upload_ms,
            "in_page_press_to_frame_ms": frame_ms,
            "kernel_press_to_recolor_sent_ms": kernel_ms,
        }
        (artifacts / "latency-sphere655k.json").write_text(json.dumps(report, indent=2))
        print("\ndab latency on the 655k sphere:", json.dumps(report, indent=2))
        assert p.value("len(editor.rig[0].focal)") > 0
        p.page.mouse.move(5, 5)
        p.page.wait_for_timeout(500)
        after = p.snap("12-sphere-after")
        assert count_hue(after, 6.0) > 300, "the dabs' focal red is not on the drawn sphere"  # colors.FOCAL_RGB
        assert changed_pixels(before, after) > 300
        assert "drawn with" in p.value("editor.status.value")  # the status says the view is reduced
        p.snap_page("12-sphere-editor")


# The software frame itself, timed in the page (gl.readPixels waits until the frame is drawn) and in CPU
# time of this test's Chromium processes: the editor's scene as drawn (with the brush cursor and the
# hover mark) and without the cursor, against the same canvas drawing only ogre's mesh (one draw call,
# the editor's lights and material, then unlit: MeshBasicMaterial), and an empty scene.
VIEW_JS = """async (mid) => {
  const find = (w) => {
    if (!w) return null;
    if (w._manager && w._manager.promise) return w;
    let kids = [];
    try { kids = w.children ? Array.from(w.children()) : []; } catch (e) { kids = []; }
    for (const c of kids) { const r = find(c); if (r) return r; }
    return null;
  };
  let wr = null;
  for (const w of window.jupyterapp.shell.widgets('main')) { wr = find(w); if (wr) break; }
  const model = await (await wr._manager.promise).get_model(mid);
  const view = (await Promise.all(Object.values(model.views)))[0];
  const scene = view.scene, gl = view.renderer.getContext(), px = new Uint8Array(4);
  let surface = null, basicCtor = null;
  const cursor = [];
  scene.traverse((o) => {
    if (o.name === 'surface') surface = o;
    if (o.material && o.material.type === 'MeshBasicMaterial') basicCtor = o.material.constructor;
    if (o.isMesh && o.visible && o.material && o.material.transparent) cursor.push(o);  // brush and hover marks
  });
  const alone = (material) => {
    const s = new scene.constructor(); s.background = scene.background;
    const m = surface.clone(); m.matrixAutoUpdate = false; m.matrix.copy(surface.matrixWorld); m.material = material;
    s.add(m);
    scene.traverse((o) => {
      if (!o.isLight) return;
      const l = o.clone(); l.matrixAutoUpdate = false; l.matrix.copy(o.matrixWorld); s.add(l);
    });
    return s;
  };
  const unlit = new basicCtor({vertexColors: surface.material.vertexColors, side: surface.material.side});
  const empty = new scene.constructor(); empty.background = scene.background;
  const scenes = {editor: scene, editor_without_cursor: scene, mesh_only: alone(surface.material),
                  mesh_only_unlit: alone(unlit), empty: empty};
  window.__frame = (name, n) => {
    for (const o of cursor) o.visible = name !== 'editor_without_cursor';
    const draw = () => {
      view.renderer.render(scenes[name], view.camera);
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    };
    draw();
    const out = [];
    for (let i = 0; i < n; i++) { const t = performance.now(); draw(); out.push(performance.now() - t); }
    for (const o of cursor) o.visible = true;
    return out;
  };
  window.__frameDone = () => view.renderScene();
  return Object.keys(scenes);
}"""


def _descendants_cpu_s() -> float | None:
    """CPU seconds (user + system) of this process's descendants (the browser's), from /proc; None elsewhere."""
    proc = Path("/proc")
    if not (proc / "self" / "stat").exists():
        return None
    stats = {}
    for d in proc.iterdir():
        if d.name.isdigit():
            try:
                stats[int(d.name)] = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
    children: dict[int, list[int]] = {}
    for pid, f in stats.items():
        children.setdefault(int(f[1]), []).append(pid)
    todo, total = list(children.get(os.getpid(), [])), 0.0
    while todo:
        pid = todo.pop()
        todo.extend(children.get(pid, []))
        total += (int(stats[pid][11]) + int(stats[pid][12])) / os.sysconf("SC_CLK_TCK")
    return total


def test_frame_floor_on_ogre(lab, browser, artifacts):
    """What one software frame of ogre costs: the editor's scene against ogre's mesh alone (reported)."""
    mesh = copy_mesh(lab, "ogre.obj")
    write_notebook(lab["root"] / "editor_ogre3.ipynb", mesh)
    with opened(browser, lab, "editor_ogre3.ipynb", artifacts, HELPERS, timeout=240) as p:
        settle(p)
        p.click_button("falloff-mode", "Paint")
        _, px = visible_points(p, [(0.0, 0.2)])
        ((x, y),) = p.to_page([px[0]])
        p.page.mouse.move(x, y)  # the brush cursor and the hover mark are drawn, as after a dab
        p.page.wait_for_timeout(400)
        p.page.mouse.down()
        p.page.wait_for_timeout(1000)
        p.page.mouse.up()
        settle(p)
        before = p.snap("13-ogre-frame-before")
        names = p.page.evaluate(VIEW_JS, p.value("editor.viewport.renderer.model_id"))
        wall: dict[str, list] = {k: [] for k in names}
        cpu: dict[str, list] = {k: [] for k in names}
        load = [os.getloadavg()[0]]
        for _ in range(6):  # interleaved, so that the machine's load falls on every scene alike
            for k in names:
                c0 = _descendants_cpu_s()
                w = p.page.evaluate("([k, n]) => window.__frame(k, n)", [k, 5])
                c1 = _descendants_cpu_s()
                wall[k].extend(w)
                if c0 is not None:
                    cpu[k].append((c1 - c0) * 1000 / 6)  # 5 timed frames and one untimed first draw
        load.append(os.getloadavg()[0])
        p.page.evaluate("window.__frameDone()")
        p.page.wait_for_timeout(500)
        after = p.snap("13-ogre-frame-after")
        triangles = p.value("len(editor.viewport.lod.faces)")
        spread = {k: [round(float(np.median(v)), 1), round(min(v), 1), round(max(v), 1)] for k, v in wall.items()}
        report = {
            "mesh": "ogre.obj",
            "drawn_triangles": triangles,
            "canvas": [p.value("editor.viewport.width"), p.value("editor.viewport.height")],
            "wall_ms_median_min_max": spread,
            "cpu_ms_per_frame_median": {k: round(float(np.median(v)), 1) if v else None for k, v in cpu.items()},
            "loadavg_1min": load,
            "note": "frames drawn back to back in the page, each waited for with gl.readPixels; cpu: this test's "
            "Chromium processes (the renderer and SwiftShader's GPU process), per frame",
        }
        (artifacts / "frame-ogre.json").write_text(json.dumps(report, indent=2))
        print("\nframe cost on ogre:", json.dumps(report, indent=2))
        # the measure drew what the editor draws: the view is back as it was, ogre on it
        assert changed_pixels(before, after) < 30
        assert count_foreground(after) > 0.05 * after.width * after.height, "ogre is not drawn"
        assert all(len(v) == 30 for v in wall.values())
