"""glTF checks independent of falloff: the Khronos validator, and accessors read by the spec.

- :func:`validate`: run the Khronos glTF validator (the npm package gltf-validator under Node.js;
  ``tests/setup_gltf_validator.sh`` installs it into tests/.node/, git-ignored). It never skips:
  without node or the package the test fails and says how to install them.
- :func:`read_accessor`: an accessor's array, read by the glTF 2.0 spec with pygltflib.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pygltflib
import pytest

HERE = Path(__file__).resolve().parent
VALIDATOR = HERE / ".node" / "node_modules" / "gltf-validator"
SETUP = HERE / "setup_gltf_validator.sh"

VALIDATE_JS = """
const fs = require('fs');
const validator = require(process.argv[1]);
const files = process.argv.slice(2);
(async () => {
  const out = {};
  for (const f of files) {
    const r = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)), {uri: f, maxIssues: 0});
    out[f] = {errors: r.issues.numErrors, warnings: r.issues.numWarnings,
              messages: r.issues.messages.map(m => m.severity + ' ' + m.code + ' ' + m.message + ' @' + m.pointer)};
  }
  console.log(JSON.stringify(out));
})().catch(e => { console.error(String(e)); process.exit(2); });
"""



def validate(*paths: Path) -> dict:
    """Run the Khronos glTF validator on files; returns {path: {errors, warnings, messages}}."""
    node = shutil.which("node")
    if node is None:
        pytest.fail(
            "Node.js is not installed, but the glTF export test runs the Khronos glTF validator under it: "
            "install node (>= 18) and npm, then run `sh tests/setup_gltf_validator.sh`"
        )
    if not VALIDATOR.is_dir():
        if shutil.which("npm") is None:
            pytest.fail(
                "the glTF validator is missing and npm is not installed; install npm and run "
                "`sh tests/setup_gltf_validator.sh`"
            )
        done = subprocess.run(["sh", str(SETUP)], capture_output=True, text=True, timeout=300)
        if done.returncode != 0 or not VALIDATOR.is_dir():
            pytest.fail(
                f"could not install gltf-validator with `sh tests/setup_gltf_validator.sh`:\n"
                f"{done.stdout}\n{done.stderr}"
            )
    run = subprocess.run(
        [node, "-e", VALIDATE_JS, str(VALIDATOR), *map(str, paths)], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, f"gltf-validator failed to run:\n{run.stderr}"
    return {Path(k): v for k, v in json.loads(run.stdout).items()}


def read_accessor(gltf: pygltflib.GLTF2, accessor: int, blob: bytes) -> np.ndarray:
    """Read an accessor by the glTF spec (independent of falloff's own reader)."""
    acc = gltf.accessors[accessor]
    view = gltf.bufferViews[acc.bufferView]
    comps = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc.type]
    dt = {5121: "<u1", 5123: "<u2", 5125: "<u4", 5126: "<f4"}[acc.componentType]
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    return np.frombuffer(blob, dtype=dt, count=acc.count * comps, offset=start).reshape(acc.count, comps)
