"""Make docs/app.png and docs/html.png, the README's "Teach with it" pictures, in headless Chromium.

    .venv/bin/python docs/teach_png.py

app.png: ``falloff app data/meshes/homer.obj`` in a temporary folder, a focal stroke over the
head and a falloff stroke over the chest, the Regions display. html.png: docs/fig5e.html opened
from disk with the network blocked, its joint lifted with the Move Z slider (keyboard) and tilted.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.browser.conftest import CHROMIUM_FLAGS, _free_port, chromium_path  # noqa: E402


def stroke(page, fractions) -> None:
    c = page.locator(".falloff-viewport canvas").first
    box = c.bounding_box()
    pts = [(box["x"] + fx * box["width"], box["y"] + fy * box["height"]) for fx, fy in fractions]
    page.mouse.move(*pts[0])
    page.mouse.down()
    for p in pts[1:]:
        page.mouse.move(*p, steps=6)
    page.mouse.up()
    page.wait_for_timeout(1500)


def app_png(browser, out: Path) -> None:
    port = _free_port()
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "falloff.engine.cli", "app", str(ROOT / "data/meshes/homer.obj"),
               "--no-browser", "--port", str(port)]
        proc = subprocess.Popen(cmd, cwd=tmp, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            url = re.search(r"http://\S+", proc.stdout.readline()).group(0)
            page = browser.new_page(viewport={"width": 1300, "height": 1000})
            page.goto(url, timeout=120_000)
            page.locator(".falloff-viewport canvas").first.wait_for(timeout=120_000)
            page.wait_for_timeout(1500)
            page.locator(".falloff-mode button", has_text="Paint").click()
            stroke(page, [(0.44, 0.2), (0.5, 0.18), (0.56, 0.2)])  # the head: focal
            page.locator(".falloff-editor button", has_text="Falloff").first.click()
            stroke(page, [(0.42, 0.38), (0.5, 0.36), (0.58, 0.38), (0.5, 0.42)])  # the chest: falloff
            page.locator(".falloff-mode button", has_text="Orbit").click()
            page.mouse.move(0, 0)
            page.wait_for_timeout(1000)
            page.locator(".falloff-app").first.screenshot(path=str(out))
            page.close()
        finally:
            proc.terminate()
            proc.wait(timeout=20)


def html_png(browser, out: Path) -> None:
    ctx = browser.new_context(viewport={"width": 1280, "height": 760})
    ctx.route("**/*", lambda r: r.continue_() if r.request.url.startswith("file:") else r.abort())
    page = ctx.new_page()
    page.goto((ROOT / "docs" / "fig5e.html").as_uri())
    page.wait_for_selector("body[data-ready='1']")
    move = page.get_by_role("slider", name="FIG. 5E: Move Z")
    move.focus()
    for _ in range(60):
        page.keyboard.press("ArrowRight")
    tilt = page.get_by_role("slider", name="FIG. 5E: Rotate X (degrees)")
    tilt.focus()
    for _ in range(20):
        page.keyboard.press("ArrowLeft")
    box = page.locator("#canvas").bounding_box()
    page.mouse.move(box["x"] + 0.5 * box["width"], box["y"] + 0.55 * box["height"])
    page.wait_for_timeout(800)
    page.screenshot(path=str(out))
    ctx.close()


def main() -> int:
    from playwright.sync_api import sync_playwright

    t0 = time.monotonic()
    with sync_playwright() as p:
        kwargs = {"headless": True, "args": CHROMIUM_FLAGS}
        if chromium_path():
            kwargs["executable_path"] = chromium_path()
        browser = p.chromium.launch(**kwargs)
        app_png(browser, ROOT / "docs" / "app.png")
        html_png(browser, ROOT / "docs" / "html.png")
        browser.close()
    print(f"wrote docs/app.png and docs/html.png in {time.monotonic() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
