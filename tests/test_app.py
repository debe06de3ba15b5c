"""FalloffApp (the Voila page behind ``falloff app``) without a browser, and the command's checks.

The page itself is driven in Chromium in tests/browser/test_app_browser.py.
"""

from __future__ import annotations

import base64
import re
import socket
import subprocess
import sys
from datetime import UTC, datetime

import numpy as np
import pytest
from falloff.engine import Mesh, Rig, cli
from falloff.widget import app as A
from falloff.widget import serve as S
from falloff.widget.serve import AppError, check_source

from .geometry import MESHES


def upload(app: A.FalloffApp, name: str, data: bytes) -> None:
    """Choose a file in the page's upload button (the value the browser sends)."""
    app.upload.value = ({"name": name, "type": "", "size": len(data), "content": memoryview(data),
                         "last_modified": datetime.now(UTC)},)  # fmt: skip


@pytest.fixture
def app(tmp_path):
    a = A.FalloffApp(save_dir=tmp_path)
    yield a
    a.editor.close()


def test_starts_on_spot_and_saves_next_to_the_user(app, tmp_path):
    assert app.editor.mesh.n_vertices == Mesh.example("spot").n_vertices
    assert app.save_path == tmp_path / "spot.falloff"
    (tmp_path / "spot.falloff").write_bytes(b"someone else's")  # never overwritten by a new project
    app.load(MESHES / "cow.obj")
    assert app.save_path == tmp_path / "cow.falloff"
    app.load(None)
    assert app.save_path == tmp_path / "spot-2.falloff"


def test_upload_a_mesh(app, tmp_path):
    upload(app, "My Homer.obj", (MESHES / "homer.obj").read_bytes())
    homer = Mesh.load(MESHES / "homer.obj")
    assert app.editor.mesh.n_vertices == homer.n_vertices
    np.testing.assert_allclose(app.editor.mesh.vertices, homer.vertices)
    assert app.editor.mesh.name == "My_Homer"  # named after the file, not a temp name
    assert app.save_path == tmp_path / "My_Homer.falloff"
    assert "Opened My Homer.obj" in app.message.value


@pytest.mark.parametrize(
    ("name", "data", "says"),
    [
        ("notes.txt", b"hello", "not a mesh falloff reads: choose a OBJ, PLY, STL, OFF, GLB file"),
        ("broken.obj", b"this is not\nf 7 8 9\n", "Could not open broken.obj"),
        ("empty.stl", b"", "Could not open empty.stl"),
        ("fake.falloff", b"SQLite format 3\x00 but not really", "Could not open fake.falloff"),
    ],
)
def test_bad_uploads_say_so_and_keep_the_mesh(app, name, data, says):
    before = app.editor
    upload(app, name, data)
    assert says in app.message.value and "falloff-app-error" in app.message.value
    assert app.editor is before


def test_an_uploaded_name_cannot_inject_html(app):
    upload(app, "<img src=x onerror=alert(1)>.txt", b"x")
    assert "<img src=x" not in app.message.value and "&lt;img" in app.message.value


def link_bytes(html: str) -> tuple[str, bytes]:
    m = re.search(r'download="([^"]+)" href="data:[^;]+;base64,([^"]+)"', html)
    assert m, html[:200]
    return m.group(1), base64.b64decode(m.group(2))


def test_downloads_open_again(app, tmp_path):
    rig = app.editor.rig
    y = rig.mesh.vertices[:, 1]
    rig.set_regions(0, focal=np.flatnonzero(y > np.quantile(y, 0.9)), falloff=np.flatnonzero(y > np.quantile(y, 0.6)))
    app.download(".falloff")
    name, data = link_bytes(app.link.value)
    assert name == "spot.falloff"
    (tmp_path / "got.falloff").write_bytes(data)
    back = Rig.open(tmp_path / "got.falloff")
    np.testing.assert_allclose(back.weights(), rig.weights())
    for suffix, magic in ((".glb", b"glTF"), (".npz", b"PK"), (".html", b"<!DOCTYPE html>")):
        app.download(suffix)
        name, data = link_bytes(app.link.value)
        assert name == "spot" + suffix and data.startswith(magic)


def test_save_writes_the_project(app, tmp_path):
    assert app.save() == tmp_path / "spot.falloff"
    assert Rig.open(tmp_path / "spot.falloff").mesh.n_vertices == app.editor.mesh.n_vertices
    app.save_path = tmp_path / "missing" / "x.falloff"
    assert app.save() is None and "Could not save" in app.message.value


def test_opens_a_project(tmp_path):
    rig = Rig(Mesh.load(MESHES / "cow.obj"))
    rig.add("all", focal=[0], falloff=np.arange(1, 200))
    rig.save(tmp_path / "cow.falloff")
    a = A.FalloffApp(tmp_path / "cow.falloff", save_dir=tmp_path / "elsewhere")
    try:
        assert a.editor.rig.names == ["all"] and a.save_path == tmp_path / "cow.falloff"  # saved in place
    finally:
        a.editor.close()


def test_a_bad_start_file_falls_back_to_spot(tmp_path):
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"ply\nnonsense")
    a = A.FalloffApp(bad, save_dir=tmp_path)
    try:
        assert "Could not open bad.ply" in a.message.value and a.editor.mesh.name == "spot"
    finally:
        a.editor.close()


def test_command_checks_its_file_before_serving(tmp_path, capsys):
    with pytest.raises(AppError, match="does not exist"):
        check_source(tmp_path / "nope.obj")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(AppError, match="neither a mesh"):
        check_source(tmp_path / "notes.txt")
    assert check_source(MESHES / "cow.obj") == (MESHES / "cow.obj").resolve()
    assert cli.main(["app", str(tmp_path / "nope.obj"), "--no-browser"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_warm_compiles_the_kernels():
    """In a fresh process, warm() leaves the engine's numba entry kernels compiled (or loaded from the cache).

    Kernels only called from other kernels are compiled inside their callers and keep no signature
    of their own, so the check counts: the march, Dijkstra and the intrinsic flips at least.
    """
    probe = (
        "import importlib, pathlib, falloff.engine as E\n"
        "from falloff.engine.warmup import warm\n"
        "files = pathlib.Path(E.__file__).parent.glob('*.py')\n"
        "mods = [importlib.import_module('falloff.engine.' + p.stem) for p in files if 'from numba' in p.read_text()]\n"
        "kernels = [v for m in mods for v in vars(m).values() if type(v).__name__ == 'CPUDispatcher']\n"
        "before = sum(bool(k.signatures) for k in kernels)\n"
        "warm()\n"
        "print(before, sum(bool(k.signatures) for k in kernels))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    before, after = (int(v) for v in out.stdout.split())
    assert before == 0 and after >= 3, out.stdout


def test_a_busy_port_is_refused_and_a_free_one_found():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        busy = s.getsockname()[1]
        with pytest.raises(AppError, match=f"port {busy} is in use"):
            S.pick_port(busy)
    assert S.pick_port(None) >= S.DEFAULT_PORT
