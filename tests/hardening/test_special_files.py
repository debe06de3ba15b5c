"""Paths that are not plain files (issue 14 items 4, 20): FIFOs, devices, sockets, symlinks.

A FIFO, device or socket in place of any file falloff reads or writes fails at once, naming what
it is; a symlink loop is an error, not a hang; globs through links back up the tree find each
project once; saves write through links; read-only files are kept unless ``overwrite=True``.
"""

from __future__ import annotations

import json
import os
import socket
import stat
from pathlib import Path

import pytest
from falloff.engine import GltfFileError, Mesh, MeshFileError, ProjectFileError, Rig, WeightsFileError, export
from falloff.engine.bake import bake, expand_projects
from falloff.engine.cli import main
from falloff.engine.errors import ExportError

from ..processes import deadline
from . import corpus as C

# ------------------------------------------------------------- FIFOs, devices, sockets (item 4)


def _weights_files(tmp_path: Path) -> list[Path]:
    return [C.fifo(tmp_path, f"w.{e}") for e in ("npz", "json", "xml")]


def test_fifos_fail_fast_everywhere(tmp_path):
    """Item 4: a FIFO as a project, a mesh, a weights file, a glTF or a --target-mesh never blocks."""
    rig = C.base_rig()
    with deadline():
        with pytest.raises(ProjectFileError, match="FIFO"):
            Rig.open(C.fifo(tmp_path, "p.falloff"))
        for ext in ("obj", "ply", "glb"):
            with pytest.raises(MeshFileError, match="FIFO"):
                Mesh.load(C.fifo(tmp_path, f"m.{ext}"))
        for w in _weights_files(tmp_path):
            with pytest.raises(WeightsFileError, match="FIFO"):
                rig.import_weights(w)
        with pytest.raises(GltfFileError, match="FIFO"):
            export.read_gltf_weights(C.fifo(tmp_path, "g.glb"))
        with pytest.raises(ProjectFileError, match="FIFO"):
            rig.save(C.fifo(tmp_path, "out.falloff"))
        with pytest.raises(ExportError, match="FIFO"):
            rig.export_weights(C.fifo(tmp_path, "out.npz"), "npz")
        project = C.base_project(tmp_path)
        (r,) = bake([project], tmp_path / "o", "npz", target_mesh=C.fifo(tmp_path, "dense.obj"), runner="serial")
    assert r.status == "failed" and "FIFO" in r.error


def test_cli_target_mesh_fifo(tmp_path, capsys):
    """Item 4: ``falloff bake --target-mesh FIFO`` reports the item and exits 1, at once."""
    project = C.base_project(tmp_path)
    with deadline():
        rc = main(["bake", str(project), "--out", str(tmp_path / "o"), "-q", "--target-mesh",
                   str(C.fifo(tmp_path, "dense.ply"))])  # fmt: skip
    assert rc == 1 and "FIFO" in capsys.readouterr().out


def test_a_gltf_naming_a_fifo_fails_fast(tmp_path):
    """Item 4: a .gltf whose buffer is a FIFO (trimesh would open and block on it)."""
    C.fifo(tmp_path, "buf.bin")
    doc = {"asset": {"version": "2.0"}, "buffers": [{"uri": "buf.bin", "byteLength": 36}]}
    (tmp_path / "m.gltf").write_text(json.dumps(doc))
    with deadline(), pytest.raises(MeshFileError, match="FIFO"):
        Mesh.load(tmp_path / "m.gltf")


def test_devices_and_sockets_fail_fast(tmp_path):
    """Item 4: a character device (through a link with a mesh's name) and a socket file."""
    os.symlink("/dev/zero", tmp_path / "z.obj")
    os.symlink("/dev/zero", tmp_path / "z.falloff")
    os.symlink("/dev/zero", tmp_path / "z.npz")
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(tmp_path / "s.falloff"))
    try:
        with deadline():
            with pytest.raises(MeshFileError, match="character device"):
                Mesh.load(tmp_path / "z.obj")
            with pytest.raises(ProjectFileError, match="character device"):
                Rig.open(tmp_path / "z.falloff")
            with pytest.raises(WeightsFileError, match="character device"):
                export.read_npz(tmp_path / "z.npz")
            with pytest.raises(ProjectFileError):
                Rig.open(tmp_path / "s.falloff")
            with pytest.raises(ProjectFileError, match="socket"):
                C.base_rig().save(tmp_path / "s.falloff")
    finally:
        s.close()


# ----------------------------------------------------------------------- symlink loops (item 4)


@pytest.mark.parametrize("loops", [1, 2, 3])
def test_globs_through_symlink_loops_find_each_project_once(tmp_path, loops):
    """Item 4: ``d/**/*.falloff`` with links back up the tree: one item, and the walk ends."""
    d = C.symlink_loop_tree(tmp_path, loops)
    with deadline():
        paths, unmatched = expand_projects([str(d / "**" / "*.falloff")])
        assert [os.path.realpath(p) for p in paths] == [os.path.realpath(d / "p.falloff")] and not unmatched
        rel = os.path.relpath(d, Path.cwd())
        assert len(expand_projects([os.path.join(rel, "**", "*.falloff")])[0]) == 1  # relative patterns too
        res = bake([str(d / "**" / "*.falloff"), str(d / "l0" / "p.falloff")], tmp_path / "o", "npz", runner="serial")
    assert [r.status for r in res] == ["baked"]  # the same file by another path is one item


def test_a_symlink_loop_as_a_path(tmp_path):
    """Item 4: a link to itself is an error, not a hang, for reading and for saving."""
    p = tmp_path / "self.falloff"
    os.symlink(p.name, p)
    with deadline():
        with pytest.raises(ProjectFileError):
            Rig.open(p)
        with pytest.raises(ProjectFileError, match="loop"):
            C.base_rig().save(p)


# ---------------------------------------------------------- symlinks, read-only files (item 20)


def test_save_writes_through_symlinks(tmp_path):
    """Item 20: saving through a link replaced the link with a file and left the target stale."""
    real = tmp_path / "store" / "real.falloff"
    real.parent.mkdir()
    C.base_rig().save(real)
    link = tmp_path / "link.falloff"
    os.symlink(real, link)
    rig = C.base_rig("changed")
    rig.save(link)
    assert link.is_symlink() and Rig.open(real).mesh.name == "changed"
    dangling = tmp_path / "new.falloff"
    os.symlink(tmp_path / "store" / "made.falloff", dangling)
    rig.save(dangling)
    assert dangling.is_symlink() and Rig.open(tmp_path / "store" / "made.falloff").mesh.name == "changed"
    rig.export_weights(tmp_path / "w.npz", "npz")
    os.symlink(tmp_path / "w.npz", tmp_path / "wl.npz")
    rig.export_weights(tmp_path / "wl.npz", "npz")
    assert (tmp_path / "wl.npz").is_symlink()


def test_read_only_files_are_respected_unless_forced(tmp_path):
    """Item 20: ``save`` replaced a 0444 file."""
    p = tmp_path / "ro.falloff"
    C.base_rig().save(p)
    os.chmod(p, 0o444)
    before = p.read_bytes()
    rig = C.base_rig("changed")
    with pytest.raises(ProjectFileError, match="read-only"):
        rig.save(p)
    assert p.read_bytes() == before
    rig.save(p, overwrite=True)
    assert Rig.open(p).mesh.name == "changed" and stat.S_IMODE(p.stat().st_mode) == 0o444
    w = tmp_path / "w.json"
    rig.export_weights(w, "json")
    os.chmod(w, 0o444)
    with pytest.raises(ExportError, match="read-only"):
        rig.export_weights(w, "json")
