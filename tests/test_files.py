"""``_files.py``: the one atomic write, file modes, bounded reads of regular files, globbing.

``_files`` is private to the engine; its functions without an underscore are its interface to the
other engine modules, tested here through the module.
"""

from __future__ import annotations

import glob
import os
import stat
import tomllib
from pathlib import Path

from falloff.engine import ProjectFileError, WeightsFileError
from falloff.engine import _files as F

from .processes import deadline

ROOT = Path(__file__).resolve().parents[1]


def test_package_version_is_the_one_in_pyproject():
    with open(ROOT / "pyproject.toml", "rb") as f:
        assert F.package_version() == tomllib.load(f)["project"]["version"]


def test_file_mode_keeps_an_old_files_permissions_else_0666_less_the_umask(tmp_path):
    mask = os.umask(0o022)
    os.umask(mask)
    assert F.file_mode(tmp_path / "new.bin") == 0o666 & ~mask
    old = tmp_path / "old.bin"
    old.write_bytes(b"x")
    os.chmod(old, 0o604)
    assert F.file_mode(old) == 0o604


def test_file_kind_names_special_files(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert F.file_kind(os.stat(fifo).st_mode) == "a FIFO (named pipe)"
    assert F.file_kind(os.stat(tmp_path).st_mode) == "a folder"
    assert F.file_kind(os.stat("/dev/null").st_mode) == "a character device"
    assert F.file_kind(stat.S_IFSOCK) == "a socket"
    assert F.file_kind(stat.S_IFBLK) == "a block device"


def test_temp_files_finds_one_targets_temporaries_only(tmp_path):
    names = [
        ".x.falloff.0123456789ab.tmp",  # x.falloff's
        ".x.falloff.v2.falloff.0123456789ab.tmp",  # x.falloff.v2.falloff's, not x.falloff's
        ".x.falloff.tmp",  # no random part
        "x.falloff.0123456789ab.tmp",  # not hidden
        ".y.falloff.0123456789ab.tmp",
    ]
    for n in names:
        (tmp_path / n).write_bytes(b"")
    assert F.temp_files(tmp_path / "x.falloff") == [str(tmp_path / names[0])]
    assert F.temp_files(tmp_path / "x.falloff.v2.falloff") == [str(tmp_path / names[1])]
    assert F.temp_files(tmp_path / "missing" / "x.falloff") == []


def test_write_target_goes_through_links_and_refuses_what_it_must_not_replace(tmp_path, raises):
    real = tmp_path / "real.bin"
    real.write_bytes(b"old")
    link = tmp_path / "link.bin"
    link.symlink_to(real)
    assert F.write_target(link, ProjectFileError) == str(real)
    dangling = tmp_path / "dangling.bin"
    dangling.symlink_to(tmp_path / "made.bin")
    assert F.write_target(dangling, ProjectFileError) == str(tmp_path / "made.bin")
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    with raises(ProjectFileError, "symlink loop"):
        F.write_target(loop, ProjectFileError)
    with raises(ProjectFileError, "does not exist"):
        F.write_target(tmp_path / "nowhere" / "a.bin", ProjectFileError)
    with raises(ProjectFileError, "a folder, not a file"):
        F.write_target(tmp_path, ProjectFileError)
    os.mkfifo(tmp_path / "pipe")
    with raises(ProjectFileError, "FIFO"):
        F.write_target(tmp_path / "pipe", ProjectFileError)
    os.chmod(real, 0o444)
    with raises(ProjectFileError, "read-only", "force"):
        F.write_target(real, ProjectFileError)
    assert F.write_target(real, ProjectFileError, force=True) == str(real)


def test_atomic_write_replaces_the_file_whole_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "a.bin"
    assert F.atomic_write(path, b"first", ProjectFileError) == str(path)
    assert path.read_bytes() == b"first"

    def fill(tmp: str) -> None:
        assert Path(tmp).parent == tmp_path and F.temp_files(path) == [tmp]  # beside the target
        assert path.read_bytes() == b"first"  # the old file is whole while the new one is written
        Path(tmp).write_bytes(b"second")

    F.atomic_write(path, fill, ProjectFileError)
    assert path.read_bytes() == b"second" and F.temp_files(path) == []


def test_atomic_write_writes_through_a_link_and_keeps_the_permissions(tmp_path):
    real = tmp_path / "real.bin"
    real.write_bytes(b"old")
    os.chmod(real, 0o640)
    link = tmp_path / "link.bin"
    link.symlink_to(real)
    assert F.atomic_write(link, b"new", ProjectFileError) == str(real)
    assert link.is_symlink() and real.read_bytes() == b"new"
    assert stat.S_IMODE(real.stat().st_mode) == 0o640


def test_a_failed_atomic_write_leaves_the_old_file_and_no_temporary(tmp_path, raises):
    path = tmp_path / "a.bin"
    path.write_bytes(b"old")

    def full_disk(tmp: str) -> None:
        Path(tmp).write_bytes(b"half")
        raise OSError(28, "No space left on device")  # errno.ENOSPC

    with raises(ProjectFileError, "a.bin", "free some disk space"):
        F.atomic_write(path, full_disk, ProjectFileError)
    assert path.read_bytes() == b"old" and F.temp_files(path) == []

    def refuses(tmp: str) -> None:
        raise ProjectFileError("not today")

    with raises(ProjectFileError, "not today"):  # the caller's own error passes through unchanged
        F.atomic_write(path, refuses, ProjectFileError)
    assert path.read_bytes() == b"old" and F.temp_files(path) == []


def test_atomic_write_removes_the_old_contents_sidecars(tmp_path):
    path = tmp_path / "p.falloff"
    path.write_bytes(b"old")
    (tmp_path / "p.falloff-wal").write_bytes(b"old log")
    (tmp_path / "p.falloff-keep").write_bytes(b"not ours")
    F.atomic_write(path, b"new", ProjectFileError, sidecars=("-wal", "-shm"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.falloff", "p.falloff-keep"]


def test_remove_sidecars_deletes_only_the_named_suffixes(tmp_path):
    target = tmp_path / "p.falloff"
    for s in ("", "-wal", "-journal", "-other"):
        Path(f"{target}{s}").write_bytes(b"")
    F.remove_sidecars(str(target), ("-wal", "-shm", "-journal"))  # -shm is absent: no error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.falloff", "p.falloff-other"]


def test_open_regular_never_blocks_on_a_fifo(tmp_path, raises):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with deadline(), raises(WeightsFileError, "FIFO", "regular file"):  # a blocking open would hang
        F.check_regular(fifo, "weights file", WeightsFileError)


def test_open_regular_names_what_is_wrong(tmp_path, raises):
    with raises(WeightsFileError, "no such weights file"):
        F.check_regular(tmp_path / "missing.json", "weights file", WeightsFileError)
    with raises(WeightsFileError, "is a folder"):
        F.check_regular(tmp_path, "weights file", WeightsFileError)
    ok = tmp_path / "ok.json"
    ok.write_bytes(b"{}")
    with F.open_regular(ok, "weights file", WeightsFileError) as f:
        assert f.read() == b"{}"


def test_read_regular_refuses_files_over_the_limit_unread(tmp_path, raises):
    p = tmp_path / "w.json"
    p.write_bytes(b"0123456789")
    assert F.read_regular(p, "weights file", WeightsFileError, limit=10) == b"0123456789"
    with raises(WeightsFileError, "10 bytes", "refusing"):
        F.read_regular(p, "weights file", WeightsFileError, limit=9)


def _tree(root: Path) -> None:
    for rel in ("a.obj", "b.txt", "s/c.obj", "s/t/d.obj", "s/.hidden.obj", ".h/e.obj"):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_bytes(b"")


def test_glob_files_matches_pythons_glob_on_a_tree_without_links(tmp_path):
    _tree(tmp_path)
    (tmp_path / "s" / "dir.obj").mkdir()  # a folder that matches is not a file
    for pattern in ("*.obj", "**/*.obj", "s/**/*.obj", "s/*/*.obj", "**/d.obj", "s/**"):
        p = str(tmp_path / pattern)
        expect = sorted(h for h in glob.glob(p, recursive=True) if os.path.isfile(h))
        assert F.glob_files(p) == expect, pattern


def test_glob_files_follows_a_link_loop_once_and_keeps_each_file_once(tmp_path):
    _tree(tmp_path)
    (tmp_path / "s" / "up").symlink_to(tmp_path)  # s/up -> the root: a loop
    assert len(F.glob_files(str(tmp_path / "**" / "*.obj"), limit=2)) == 2
    (tmp_path / "alias.obj").symlink_to(tmp_path / "a.obj")  # the same file by another name
    got = F.glob_files(str(tmp_path / "**" / "*.obj"))
    real = [os.path.realpath(h) for h in got]
    assert len(real) == len(set(real))
    assert set(real) == {str(tmp_path / r) for r in ("a.obj", "s/c.obj", "s/t/d.obj")}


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


def test_glob_files_limit_counts_distinct_files_not_aliases(tmp_path):
    # the top folder holds only five links to one file and is listed before the folder below it,
    # so a walk that counts raw hits is full before it ever reaches the three other files
    sub = tmp_path / "sub"
    sub.mkdir()
    for name in ("real.obj", "x.obj", "y.obj", "z.obj"):
        (sub / name).write_bytes(b"")
    for k in range(5):
        (tmp_path / f"alias{k}.obj").symlink_to(sub / "real.obj")
    pattern = str(tmp_path / "**" / "*.obj")
    distinct = {str(sub / n) for n in ("real.obj", "x.obj", "y.obj", "z.obj")}
    for limit in (2, 3, 4):
        got = F.glob_files(pattern, limit=limit)
        real = [os.path.realpath(h) for h in got]
        assert len(got) == limit, limit
        assert len(set(real)) == limit and set(real) <= distinct, limit
    assert {os.path.realpath(h) for h in F.glob_files(pattern, limit=10)} == distinct
