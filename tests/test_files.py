"""``_files.py``: the one atomic write, file modes, bounded reads of regular files, globbing.

``_files`` is private to the engine; its functions without an underscore are its interface to the
other engine modules, tested here through the module.
"""

from __future__ import annotations

import os
import stat


def test_written_files_get_ordinary_permissions(sheet_rig, tmp_path):
    mask = os.umask(0o022)
    os.umask(mask)
    expect = 0o666 & ~mask
    for name in ("a.glb", "a.npz", "a.json", "a.xml", "a.falloff"):
        p = tmp_path / name
        if name.endswith(".glb"):
            sheet_rig.export_gltf(p)
        elif name.endswith(".falloff"):
            sheet_rig.save(p)
        else:
            sheet_rig.export_weights(p)
        assert stat.S_IMODE(p.stat().st_mode) == expect, name
    os.chmod(tmp_path / "a.json", 0o640)  # replacing a file keeps its permissions
    sheet_rig.export_weights(tmp_path / "a.json", "json")
    assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o640


