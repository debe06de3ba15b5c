"""A real JupyterLab, a headless Chromium driven by Playwright, and helpers to drive the editor.

The server runs on a free localhost port with its own Jupyter config, data, runtime and IPython
dirs (nothing of the user's settings is read or written). The browser is the system Chromium
(``FALLOFF_CHROMIUM``, else ``/usr/bin/chromium``, else Playwright's own) with WebGL on SwiftShader.
Screenshots go to ``test-artifacts/browser/``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import nbformat
import pytest

from .labpage import LabPage

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "test-artifacts" / "browser"
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
]
VIEWPORT = {"width": 1440, "height": 1000}


def meshes_dir() -> Path:
    """The test meshes (``FALLOFF_MESHES``, else the repository's own ``data/meshes``)."""
    env = os.environ.get("FALLOFF_MESHES")
    return Path(env) if env else (ROOT / "data" / "meshes")


def chromium_path() -> str | None:
    env = os.environ.get("FALLOFF_CHROMIUM")
    if env:
        return env
    for p in ("/usr/bin/chromium", "/usr/bin/chromium-browser"):
        if os.path.exists(p):
            return p
    return None  # Playwright's own browser (`playwright install chromium`)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def write_cells(path: Path, *cells: str, markdown: str | None = None) -> None:
    """A notebook of code ``cells`` (after an optional ``markdown`` title), Python 3 kernel."""
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = ([nbformat.v4.new_markdown_cell(markdown)] if markdown else []) + [
        nbformat.v4.new_code_cell(c) for c in cells
    ]
    nbformat.write(nb, str(path))


def write_notebook(path: Path, mesh: Path, width: int = 640, height: int = 480) -> None:
    """The notebook a person would write: load a mesh into a Rig and show the editor."""
    write_cells(
        path,
        "from falloff.engine import Mesh, Rig\n"
        "from falloff.widget import WeightEditor\n\n"
        f"rig = Rig(Mesh.load({str(mesh)!r}))\n"
        f"editor = WeightEditor(rig, width={width}, height={height})\n"
        "editor",
        markdown=f"# Weight editor on `{mesh.name}`",
    )


def isolated_env(base: Path, env: dict | None = None) -> dict:
    """``env`` (default: this process's) with every Jupyter folder under ``base``, made if missing.

    Nothing of the user's Jupyter settings is read or written by a server started with it.
    """
    full = dict(os.environ if env is None else env)
    for name in ("config", "data", "runtime", "ipython"):
        (base / name).mkdir(exist_ok=True)
    full.update(
        JUPYTER_CONFIG_DIR=str(base / "config"),
        JUPYTER_DATA_DIR=str(base / "data"),
        JUPYTER_RUNTIME_DIR=str(base / "runtime"),
        IPYTHONDIR=str(base / "ipython"),
        JUPYTER_PLATFORM_DIRS="1",
        PYDEVD_DISABLE_FILE_VALIDATION="1",
    )
    return full


def wait_for_port(port: int, timeout: float = 60.0) -> bool:
    """Wait until something listens on localhost ``port``; False after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.3)
    return False


@contextlib.contextmanager
def opened(browser, lab: dict, notebook: str, artifacts: Path, *setup: str, timeout: float = 120.0):
    """A :class:`LabPage` with ``notebook`` (in the lab's root) open and run, then ``setup`` code run
    in its kernel; closed (console log kept) when the block ends."""
    page = LabPage(browser, lab["url"], notebook, artifacts, VIEWPORT)
    try:
        page.open_and_run(timeout=timeout)
        for code in setup:
            page.run(code)
        yield page
    finally:
        page.close()


def settle(page: LabPage) -> None:
    """Wait until the editor has drawn its pending redraws and the browser has shown them."""
    page.page.wait_for_timeout(150)
    page.value("editor.wait(60)")
    page.page.wait_for_timeout(400)  # the recolor message reaches the browser and is drawn


def start_lab(base: Path, root: Path, cwd: Path | None = None, env: dict | None = None) -> tuple[subprocess.Popen, str]:
    """Start JupyterLab on a free localhost port with every Jupyter folder isolated under ``base``.

    Serves ``root``; returns the process and its URL once ``/api/status`` answers. Also used by
    ``docs/editor_png.py`` for the README screenshot.
    """
    full = isolated_env(base, env)
    full.update(
        JUPYTERLAB_SETTINGS_DIR=str(base / "config" / "lab-user-settings"),
        JUPYTERLAB_WORKSPACES_DIR=str(base / "config" / "lab-workspaces"),
    )
    # silence the news popup: a default-settings override in the isolated config dir
    labconfig = base / "config" / "labconfig"
    labconfig.mkdir(parents=True, exist_ok=True)
    payload = {"@jupyterlab/apputils-extension:notification": {"fetchNews": "false", "checkForUpdates": False}}
    (labconfig / "default_setting_overrides.json").write_text(json.dumps(payload))
    port = free_port()
    cmd = [
        sys.executable,
        "-m",
        "jupyterlab",
        "--no-browser",
        "--ip=127.0.0.1",
        f"--port={port}",
        "--allow-root",
        "--ServerApp.token=",
        "--ServerApp.password=",
        "--ServerApp.disable_check_xsrf=True",
        "--LabApp.expose_app_in_browser=True",
        f"--ServerApp.root_dir={root}",
    ]
    with open(base / "lab.log", "w") as log:  # the server keeps its own copy of the file descriptor
        proc = subprocess.Popen(cmd, env=full, stdout=log, stderr=subprocess.STDOUT, cwd=cwd or root)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while True:
        try:
            with urllib.request.urlopen(url + "/api/status", timeout=2) as r:
                if r.status == 200:
                    return proc, url
        except OSError:
            pass
        if proc.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError("JupyterLab did not start:\n" + (base / "lab.log").read_text()[-4000:])
        time.sleep(0.3)


@pytest.fixture(scope="session")
def lab(tmp_path_factory):
    """A running JupyterLab server: yields ``{"url", "root"}``."""
    base = tmp_path_factory.mktemp("jupyter")
    root = base / "work"
    root.mkdir()
    proc, url = start_lab(base, root)
    yield {"url": url, "root": root, "log": base / "lab.log"}
    proc.terminate()
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        exe = chromium_path()
        kwargs = {"headless": True, "args": CHROMIUM_FLAGS}
        if exe:
            kwargs["executable_path"] = exe
        b = p.chromium.launch(**kwargs)
        yield b
        b.close()


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


def copy_mesh(lab: dict, name: str) -> Path:
    src = meshes_dir() / name
    if not src.exists():
        raise FileNotFoundError(f"test mesh {src} not found; it ships in data/meshes/ (or set FALLOFF_MESHES)")
    dst = Path(lab["root"]) / name
    if not dst.exists():
        shutil.copy(src, dst)
    return dst
