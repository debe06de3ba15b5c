"""Serve :class:`~falloff.widget.app.FalloffApp` with Voila: what ``falloff app`` runs.

The app's notebook (``data/app.ipynb``) is copied to a temporary folder and Voila serves it on
localhost only; the kernel reads what to open from the environment the server passes down. The
numba kernels are warmed first (:mod:`falloff.engine.warmup`), so the page's first stroke loads
them from the cache instead of compiling.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import webbrowser
from collections.abc import Callable
from importlib import resources
from pathlib import Path

from falloff.engine import FalloffError
from falloff.engine.warmup import warm

from .app import MESH_SUFFIXES, PROJECT_SUFFIX

__all__ = ["AppError", "DEFAULT_PORT", "check_source", "serve"]

#: Voila's own default port; the next free one is taken when it is busy.
DEFAULT_PORT = 8866
#: Uploads travel to the kernel in one websocket message: room for a 250 MB mesh file.
MAX_MESSAGE_BYTES = 256 * 1024 * 1024


class AppError(FalloffError, ValueError):
    """``falloff app`` cannot start: a missing file, a busy port, no Voila."""


def check_source(source: str | os.PathLike[str] | None) -> Path | None:
    """The absolute path of a mesh or project to open, checked before any server starts."""
    if source is None:
        return None
    path = Path(source).expanduser()
    if not path.is_file():
        raise AppError(f"{path} does not exist (or is not a file); give a mesh or a .falloff project")
    if path.suffix.lower() not in (*MESH_SUFFIXES, PROJECT_SUFFIX):
        formats = ", ".join(s.strip(".").upper() for s in MESH_SUFFIXES)
        raise AppError(f"{path.name} is neither a mesh ({formats}) nor a .falloff project")
    return path.resolve()


def _port_free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def pick_port(port: int | None) -> int:
    """The port to serve on: ``port`` if it is free, else the first free one from ``DEFAULT_PORT``.

    Raises :class:`AppError` when ``port`` is in use or none of the 100 ports from
    ``DEFAULT_PORT`` is free.
    """
    if port is not None:
        if not _port_free(port):
            raise AppError(f"port {port} is in use; pass another with --port, or leave it out to take a free one")
        return port
    for p in range(DEFAULT_PORT, DEFAULT_PORT + 100):
        if _port_free(p):
            return p
    raise AppError(f"no free port in {DEFAULT_PORT}..{DEFAULT_PORT + 99}; pass one with --port")


def _wait_listening(port: int, proc: subprocess.Popen, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return False
        with socket.socket() as s:
            s.settimeout(0.5)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.2)
    return False


def _stop_on_signals() -> Callable[[], None]:
    """Turn SIGTERM and SIGHUP into SystemExit, so the server is stopped on the way out.

    Returns the function that puts the previous handlers back. Off the main thread (where Python
    cannot set handlers) it does nothing.
    """

    def stop(_signum: int, _frame: object) -> None:
        raise SystemExit(0)

    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    names = [s for s in ("SIGTERM", "SIGHUP") if hasattr(signal, s)]
    previous = {name: signal.signal(getattr(signal, name), stop) for name in names}

    def restore() -> None:
        for name, handler in previous.items():
            signal.signal(getattr(signal, name), handler)

    return restore


def serve(
    source: str | os.PathLike[str] | None = None,
    *,
    port: int | None = None,
    open_browser: bool = True,
    save_dir: str | os.PathLike[str] | None = None,
    announce: Callable[[str], object] = print,
) -> int:
    """Run the app until Ctrl-C (or the server stops); returns the exit status.

    Parameters
    ----------
    source : path, optional
        Mesh or ``.falloff`` project to open; spot when None.
    port : int, optional
        Localhost port; :data:`DEFAULT_PORT` or the next free one when None.
    open_browser : bool
        Open the page in the default browser.
    save_dir : path, optional
        Where Save writes new projects (default: the current folder).
    announce : callable
        Gets the line with the page's address.

    Raises
    ------
    AppError
        Voila is missing, the file does not exist, or the port is busy.
    """
    if importlib.util.find_spec("voila") is None:
        raise AppError("falloff app needs Voila: pip install 'falloff[lab]' (or pip install voila)")
    path = check_source(source)
    port = pick_port(port)
    warm()
    with tempfile.TemporaryDirectory(prefix="falloff-app-") as tmp:
        folder = Path(tmp)
        notebook = folder / "falloff.ipynb"
        with resources.as_file(resources.files("falloff.widget").joinpath("data", "app.ipynb")) as src:
            shutil.copy(src, notebook)
        # Voila reads voila.json from the folder it starts in (its cwd), before the user's config dirs
        settings = {"Voila": {"tornado_settings": {"websocket_max_message_size": MAX_MESSAGE_BYTES}}}
        (folder / "voila.json").write_text(json.dumps(settings))
        env = dict(os.environ)
        env.update(
            FALLOFF_APP_SOURCE="" if path is None else str(path),
            FALLOFF_APP_SAVE_DIR=str(Path(save_dir or os.getcwd()).resolve()),
        )
        cmd = [
            sys.executable, "-m", "voila", str(notebook), "--no-browser", f"--port={port}",
            "--Voila.ip=127.0.0.1", "--theme=light",
        ]
        log_path = folder / "voila.log"
        with open(log_path, "w") as log:
            proc = subprocess.Popen(cmd, env=env, cwd=tmp, stdout=log, stderr=subprocess.STDOUT)
        stopped = _stop_on_signals()  # a plain `kill` must not leave Voila and its kernel running
        try:
            if not _wait_listening(port, proc, timeout=90):
                proc.terminate()
                tail = log_path.read_text(errors="replace")[-3000:]
                raise AppError(f"Voila did not start on port {port}:\n{tail}")
            url = f"http://127.0.0.1:{port}/"
            announce(f"falloff app: {url}  (Ctrl-C stops it)")
            if open_browser:
                webbrowser.open(url)
            return proc.wait()
        except KeyboardInterrupt:
            return 0
        except SystemExit:
            return 0
        finally:
            stopped()
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
