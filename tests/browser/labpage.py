"""Drive a notebook in JupyterLab the way a person does, and read the kernel's state back.

``LabPage`` opens a notebook, runs it, finds the editor's canvas, moves the real mouse over it,
runs code in the notebook's own kernel (through the Jupyter server, as the frontend does) and
takes screenshots.
"""

from __future__ import annotations

import io
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from playwright.sync_api import Error as PlaywrightError

_FIND_PANEL = """
(path) => Array.from(window.jupyterapp.shell.widgets('main'))
    .find(w => w.context && w.context.path.endsWith(path))
"""

_KERNEL_STATUS = f"""
(path) => {{
    const w = ({_FIND_PANEL})(path);
    const k = w && w.sessionContext.session && w.sessionContext.session.kernel;
    return k ? k.status : null;
}}
"""

_EXECUTE = f"""
async ([path, code]) => {{
    const w = ({_FIND_PANEL})(path);
    const kernel = w.sessionContext.session.kernel;
    const future = kernel.requestExecute({{code, silent: false, store_history: false}});
    let out = '';
    let err = null;
    future.onIOPub = (msg) => {{
        const t = msg.header.msg_type;
        if (t === 'stream') out += msg.content.text;
        else if (t === 'error') err = msg.content.ename + ': ' + msg.content.evalue;
    }};
    await future.done;
    return {{out, err}};
}}
"""


class KernelError(RuntimeError):
    pass


class ReplyLost(RuntimeError):
    """The page dropped a kernel request's reply: JupyterLab disposed its future (a websocket
    reconnect under load), and Chromium collected the promise that waited for it."""


class LabPage:
    """One browser page with one notebook open in JupyterLab."""

    def __init__(self, browser: Any, url: str, notebook: str, artifacts: Path, viewport: dict) -> None:
        self.context = browser.new_context(viewport=viewport)
        self.page = self.context.new_page()
        self.console: list[str] = []
        self.page.on("console", lambda m: self.console.append(f"{m.type}: {m.text}"))
        self.page.on("pageerror", lambda e: self.console.append(f"pageerror: {e}"))
        self.url = url
        self.notebook = notebook
        self.artifacts = artifacts

    # ------------------------------------------------------------------ notebook
    def open_and_run(self, timeout: float = 120.0) -> None:
        p = self.page
        p.goto(f"{self.url}/lab/tree/{self.notebook}?reset", wait_until="domcontentloaded")
        p.wait_for_selector(".jp-Notebook", timeout=timeout * 1000)
        p.wait_for_function("() => window.jupyterapp !== undefined", timeout=timeout * 1000)
        self.wait_idle(timeout)
        # a wide notebook: close the file browser
        p.evaluate(
            "() => { const s = window.jupyterapp.shell; if (!s.leftCollapsed) "
            "window.jupyterapp.commands.execute('application:toggle-left-area'); }"
        )
        self._run_all(timeout)

    def rerun(self, *setup: str, timeout: float = 120.0) -> None:
        """Run every cell again, as a person does with Run All: a fresh Rig and editor, in the same page.

        Then run ``setup`` in the kernel and wait until the new editor has drawn.
        """
        self.page.mouse.move(5, 5)  # no hover or half-made gesture carries over
        self.run("editor.close()")  # the old editor's worker stops; its view goes with the output
        self._run_all(timeout, after=self._prompts())
        for code in setup:
            self.run(code)
        self.value("editor.wait(60)", settle=False)
        self.page.wait_for_timeout(400)  # the first frame of the new viewport is drawn

    def _prompts(self) -> list[str]:
        return self.page.eval_on_selector_all(
            ".jp-CodeCell .jp-InputPrompt", "els => els.map(e => e.textContent.trim())"
        )

    def _run_all(self, timeout: float, after: list[str] | None = None) -> None:
        """Run all cells; wait until every prompt shows a new execution count (not ``after``'s)."""
        p = self.page
        p.evaluate("() => window.jupyterapp.commands.execute('notebook:run-all-cells')")
        deadline = time.monotonic() + timeout
        while True:
            prompts = self._prompts()
            done = prompts and all(t.startswith("[") and t[1:-2].strip().isdigit() for t in prompts)
            if done and (after is None or all(a != b for a, b in zip(prompts, after, strict=True))):
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f"cells did not finish: {prompts}")
            time.sleep(0.2)
        errors = p.eval_on_selector_all(".jp-OutputArea-output[data-mime-type*='error']", "e => e.length")
        if errors:
            text = p.inner_text(".jp-OutputArea-output[data-mime-type*='error']")
            raise KernelError(f"the notebook raised:\n{text[-3000:]}")
        try:
            p.wait_for_selector(".falloff-viewport canvas", timeout=timeout * 1000)
        except Exception:
            p.screenshot(path=str(self.artifacts / f"failed-open-{Path(self.notebook).stem}.png"), full_page=True)
            raise

    def wait_idle(self, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while self.page.evaluate(_KERNEL_STATUS, self.notebook) != "idle":
            if time.monotonic() > deadline:
                raise TimeoutError("kernel never became idle")
            time.sleep(0.2)

    def run(self, code: str) -> str:
        """Run ``code`` in the notebook's kernel; return its printed output."""
        try:
            r = self.page.evaluate(_EXECUTE, [self.notebook, code])
        except PlaywrightError as e:
            if "garbage collected" in str(e):
                raise ReplyLost(str(e)) from e
            raise
        if r["err"]:
            raise KernelError(f"{r['err']}\n--- code ---\n{code}")
        return r["out"]

    def value(self, expr: str, settle: bool = True) -> Any:
        """Evaluate a Python expression in the kernel (after the editor has drawn) and return it."""
        pre = "editor.wait(60)\n" if settle else ""
        code = f"{pre}import json as _j\nprint(_j.dumps({expr}))"
        try:
            out = self.run(code)
        except ReplyLost:
            # a read changes nothing, so it is asked again (seen once in CI, on ogre after a burst
            # of 62k-vertex recolours: "Page.evaluate: Resulting promise was garbage collected")
            self.page.wait_for_timeout(1000)
            out = self.run(code)
        return json.loads(out.strip().splitlines()[-1])

    # ------------------------------------------------------------------ viewport
    @property
    def canvas(self) -> Any:
        return self.page.locator(".falloff-viewport canvas").first

    def canvas_box(self) -> dict:
        c = self.canvas
        c.scroll_into_view_if_needed()
        return c.bounding_box()

    def to_page(self, px: Any) -> list[tuple[float, float]]:
        """Canvas pixel coordinates -> page coordinates."""
        box = self.canvas_box()
        return [(box["x"] + float(x), box["y"] + float(y)) for x, y in np.asarray(px).reshape(-1, 2)]

    def stroke(self, canvas_px: Any, steps: int = 3, pause: float = 0.03) -> None:
        """Press, drag through the points, release: a brush stroke as a hand makes it."""
        pts = self.to_page(canvas_px)
        m = self.page.mouse
        m.move(*pts[0])
        time.sleep(pause)
        m.down()
        for p in pts[1:]:
            m.move(*p, steps=steps)
            time.sleep(pause)
        m.up()

    def drag(self, start: tuple[float, float], end: tuple[float, float], steps: int = 8) -> None:
        """Drag in page coordinates."""
        m = self.page.mouse
        m.move(*start)
        m.down()
        m.move(*end, steps=steps)
        m.up()

    def click_button(self, container_class: str, label: str) -> None:
        """Click the button labelled ``label`` inside the widget with ``container_class``."""
        b = self.page.locator(f".{container_class} button", has_text=label).first
        b.scroll_into_view_if_needed()
        b.click()

    def center_of(self, selector: str, nth: int = 0) -> tuple[float, float]:
        """Page coordinates of the middle of the ``nth`` element matching ``selector`` (scrolled into view)."""
        el = self.page.locator(selector).nth(nth)
        el.scroll_into_view_if_needed()
        b = el.bounding_box()
        return b["x"] + b["width"] / 2, b["y"] + b["height"] / 2

    def click(self, selector: str) -> None:
        """Click the first element matching ``selector``."""
        b = self.page.locator(selector).first
        b.scroll_into_view_if_needed()
        b.click()

    def snap(self, name: str) -> Image.Image:
        """Screenshot the viewport canvas (kept as ``<name>.png``) and return it."""
        self.canvas.scroll_into_view_if_needed()
        png = self.canvas.screenshot()
        (self.artifacts / f"{name}.png").write_bytes(png)
        return Image.open(io.BytesIO(png)).convert("RGB")

    def snap_changed(self, name: str, before: Image.Image, timeout: float = 8.0, pixels: int = 50) -> Image.Image:
        """Screenshot until the canvas differs from ``before`` (the redraw has landed), then once more."""
        deadline = time.monotonic() + timeout
        img = self.snap(name)
        while changed_pixels(before, img) <= pixels and time.monotonic() < deadline:
            self.page.wait_for_timeout(150)
            img = self.snap(name)
        self.page.wait_for_timeout(250)  # a frame or two more: the whole recolor is drawn
        return self.snap(name)

    def snap_page(self, name: str) -> None:
        """Screenshot the whole editor widget (kept as ``<name>.png``)."""
        ed = self.page.locator(".falloff-editor").first
        ed.scroll_into_view_if_needed()
        ed.screenshot(path=str(self.artifacts / f"{name}.png"))

    def close(self) -> None:
        (self.artifacts / f"console-{Path(self.notebook).stem}.txt").write_text("\n".join(self.console))
        self.context.close()


# ---------------------------------------------------------------------- pixel analysis
def hsv(img: Image.Image) -> np.ndarray:
    """(h, w, 3) HSV in [0, 1] (hue in turns)."""
    return np.asarray(img.convert("HSV"), dtype=np.float64) / 255.0


def count_hue(img: Image.Image, hue_deg: float, tol_deg: float = 15.0, min_sat: float = 0.35) -> int:
    """Pixels of a saturated color within ``tol_deg`` of a hue."""
    a = hsv(img)
    h = a[..., 0] * 360.0
    dh = np.abs((h - hue_deg + 180.0) % 360.0 - 180.0)
    return int(np.sum((dh <= tol_deg) & (a[..., 1] >= min_sat) & (a[..., 2] >= 0.15)))


def count_dark(img: Image.Image, max_value: float = 0.3) -> int:
    """Near-black pixels (high weights in the weights display)."""
    a = hsv(img)
    return int(np.sum(a[..., 2] <= max_value))


def count_foreground(img: Image.Image, background: tuple[int, int, int] = (0xEE, 0xF0, 0xF3)) -> int:
    """Pixels that differ from the viewport background: the drawn mesh."""
    a = np.asarray(img, dtype=np.int32)
    return int(np.sum(np.abs(a - np.array(background)).sum(axis=2) > 24))


def changed_pixels(a: Image.Image, b: Image.Image, threshold: int = 24) -> int:
    x = np.asarray(a, dtype=np.int32)
    y = np.asarray(b, dtype=np.int32)
    if x.shape != y.shape:
        return x.size
    return int(np.sum(np.abs(x - y).sum(axis=2) > threshold))
