"""The distribution: a built wheel installs falloff.engine / falloff.widget and nothing bare."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import falloff.engine

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_installs_and_imports_in_a_fresh_venv(tmp_path):
    # Built from a copy of what the wheel is made of, so no build/ folder of an earlier build leaks in.
    src = tmp_path / "src"
    junk = shutil.ignore_patterns("__pycache__", "*.pyc")
    for folder in ("engine", "widget"):
        shutil.copytree(ROOT / folder, src / folder, ignore=junk)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(dist), str(src)],
        check=True, capture_output=True, text=True,
    )
    wheels = list(dist.glob("falloff-*.whl"))
    assert len(wheels) == 1
    # Every source module ships, and nothing else: a subpackage missing from pyproject's list fails.
    with zipfile.ZipFile(wheels[0]) as z:
        shipped = {n for n in z.namelist() if n.endswith(".py")}
    source = {
        f"falloff/{folder}/{p.relative_to(ROOT / folder).as_posix()}"
        for folder in ("engine", "widget")
        for p in (ROOT / folder).rglob("*.py")
    }
    assert shipped == source
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    # The wheel alone, without its dependencies: those come from this environment's site-packages,
    # appended after the fresh venv's own, so the import proves the wheel's packaging, not the work tree.
    subprocess.run([str(py), "-m", "pip", "install", "--no-deps", "-q", str(wheels[0])], check=True)
    deps = sysconfig.get_paths()["purelib"]
    probe = (
        f"import sys, importlib.util as u; sys.path.append({deps!r})\n"
        "import falloff.engine as e, falloff.widget as w\n"
        f"assert 'venv' in e.__file__ and {str(ROOT)!r} not in e.__file__, e.__file__\n"
        "assert u.find_spec('engine') is None and u.find_spec('widget') is None\n"
        "m = e.Mesh.example('spot'); print(m.n_vertices)\n"
        "import falloff.engine.io.html as h\n"  # the page's viewer ships as package data
        "assert 'function pick' in h.render_html(e.Rig(m).to_record())\n"
        "from importlib import resources\n"  # and the app's notebook, which Voila serves
        "assert 'FalloffApp' in resources.files('falloff.widget').joinpath('data', 'app.ipynb').read_text()\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([str(py), "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "2930"


def test_editable_install_imports_from_the_work_tree():
    assert Path(falloff.engine.__file__).resolve().parent == ROOT / "engine"
