"""Hostile inputs and faults outside files (issue 14): peers, disks, names, masks, messages.

Items 3 (colours for any number of deformers), 4 (unanswered network peers), 5 and 19 (bake
output names), 9 (masks and indices), 10 (full disk), 11 (temporary files), 12 (bad scheduler
addresses), 13 (USD joint names), 14 (message length), 17 (renames), 20 (symlinks, read-only
files), 21 (warp names, control positions).
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import textwrap
import unicodedata
from pathlib import Path

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, ProjectFileError, Rig, export, selection
from falloff.engine.bake import bake, check_scheduler_address, plan
from falloff.engine.blend import blend as blend_weights
from falloff.engine.cli import main
from falloff.engine.controls import MatrixControl
from falloff.engine.errors import (
    MAX_MESSAGE,
    BlendError,
    ControlError,
    ExportError,
    FalloffError,
    RegionError,
    RigError,
    WarpError,
)
from falloff.engine.palette import PALETTE, default_color

from . import hostile_corpus as C
from .test_hostile_files import deadline

REPO = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ 3. colours


def test_colours_for_thousands_of_deformers_terminate_and_stay_distinct():
    """Item 3: past ~2,760 deformers the golden-ratio hues repeat in 8 bits and the loop never ended."""
    v, f, _, _ = C.grid(3, 3)
    with deadline(120):
        rig = Rig(Mesh(v, f), [Deformer(f"d{k}") for k in range(3000)])
    assert len(set(rig.colors)) == 3000 and rig.colors[: len(PALETTE)] == list(PALETTE)
    # Every 8-bit golden hue taken: the next colour still comes, and is new.
    golden = [default_color(k, PALETTE) for k in range(8)]
    taken = set(rig.colors) | set(golden)
    c = default_color(3000, taken)
    assert c not in taken and len(c) == 7


def test_weights_json_with_thousands_of_columns_imports(tmp_path):
    """Item 3: a weights file of 2,800 columns imported with create=True hung the same way."""
    rig = C.base_rig()
    names = [f"j{k}" for k in range(2800)]
    export.write_json(tmp_path / "w.json", np.full((36, len(names)), 0.25), names)
    with deadline(120):
        rig.import_weights(tmp_path / "w.json", create=True)
    assert len(rig) == 2802 and len(set(rig.colors)) == 2802


# ------------------------------------------------------------------ 4, 12. network peers, addresses


@pytest.mark.parametrize(
    "kind, scheme", [("silent", "tcp"), ("http", "tcp"), ("junk", "tcp"), ("silent", "tls"), ("silent", "ws")]
)
def test_a_peer_that_is_not_a_scheduler_fails_within_the_timeout(tmp_path, kind, scheme, capsys):
    """Items 4 and 12: a silent peer hung for over 150 s; an HTTP server made numpy ask for 3 EiB."""
    project = C.base_project(tmp_path)
    with C.peer(kind) as address, deadline(60):
        address = address.replace("tcp://", f"{scheme}://")
        rc = main(["bake", str(project), "--out", str(tmp_path / "o"), "-q", "--scheduler", address,
                   "--connect-timeout", "1"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and "not a Dask scheduler" in err, err
    assert not (tmp_path / "o" / "base.npz").exists()


@pytest.mark.parametrize(
    "address",
    [
        "http://10.0.0.5:8786",
        "tcp://host:0",
        "tcp://host:99999",
        "tcp://host:port",
        "tcp://:8786",
        "a b:1",
        "tcp://h:1/x",
        "",
        "tcp://user@h:1",
        "x" * 5000,
    ],  # fmt: skip
)
def test_bad_scheduler_addresses_are_usage_errors(tmp_path, address, capsys, monkeypatch):
    """Item 12: a bad --scheduler gave a traceback and exit 1; now exit 2 with the reason."""
    project = C.base_project(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(["bake", str(project), "--out", str(tmp_path / "o"), "--scheduler", address])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and len(err) < 3000
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", address or "tcp://h:0")
    assert main(["bake", str(project), "--out", str(tmp_path / "o")]) == 2
    assert "DASK_SCHEDULER_ADDRESS" in capsys.readouterr().err


def test_good_scheduler_addresses_pass():
    for a in ("tcp://10.0.0.5:8786", "10.0.0.5:8786", "tls://sched.example:8786", "tcp://[::1]:8786", "tcp://h"):
        assert check_scheduler_address(a) == a


# ------------------------------------------------------------------ 5, 19. bake output names


def _outputs(item, formats) -> list[str]:
    return [item.output(f) for f in formats] + [item.manifest]


def test_bake_outputs_never_collide(tmp_path):
    """Item 5: ``a.bake.falloff`` and ``a.falloff`` shared ``a.bake.json`` (a's manifest won)."""
    for stem in ("a.bake", "a"):
        rig = C.base_rig()
        rig.blend = "none"  # exported as computed, so each file's limit shows
        rig.set_limits("a", 0.5 if stem == "a" else 0.9, 0.0)
        rig.save(tmp_path / f"{stem}.falloff")
    res = bake([tmp_path / "a.bake.falloff", tmp_path / "a.falloff"], tmp_path / "o", "json,npz", mode="serial")
    assert [r.status for r in res] == ["baked", "baked"]
    (w1, n1), (w2, n2) = (export.read_json(tmp_path / "o" / f"{s}.json") for s in ("a.bake", "a"))
    assert w1[:, 0].max() == 0.9 and w2[:, 0].max() == 0.5  # each item kept its own weights
    again = bake([tmp_path / "a.bake.falloff", tmp_path / "a.falloff"], tmp_path / "o", "json,npz", mode="serial")
    assert [r.status for r in again] == ["skipped", "skipped"]


def test_names_that_one_file_system_takes_for_one_file_get_apart(tmp_path):
    """Item 5: case and Unicode normal form (macOS, Windows), and a stem equal to a hashed name."""
    nfc, nfd = unicodedata.normalize("NFC", "é"), unicodedata.normalize("NFD", "é")
    paths = [f"/p/{s}.falloff" for s in ("A", "a", nfc, nfd, "x", "Straße", "STRASSE")] + ["/q/x.falloff"]
    items = plan(paths, tmp_path, "gltf,npz,maya,json,usd")
    first = [i for i in items if i.project == "/q/x.falloff"][0]
    items += plan([*paths, f"/r/{first.name}.falloff"], tmp_path, "gltf,npz,maya,json,usd")[-1:]
    every = [unicodedata.normalize("NFC", o).casefold() for it in items for o in _outputs(it, it.formats)]
    assert len(every) == len(set(every))


def test_a_literal_path_with_glob_characters_bakes(tmp_path, capsys):
    """Item 19: ``shot[v2].falloff`` could not be baked: there was no way to pass it literally."""
    for name in ("shot[v2].falloff", "take*.falloff", "what?.falloff"):
        C.base_rig().save(tmp_path / name)
    res = bake([tmp_path / "shot[v2].falloff"], tmp_path / "o", "npz", mode="serial")
    assert [(r.status, r.name) for r in res] == [("baked", "shot[v2]")]
    rc = main(["bake", str(tmp_path / "take*.falloff"), str(tmp_path / "what?.falloff"), "--out",
               str(tmp_path / "o"), "-q", "--format", "npz"])  # fmt: skip
    assert rc == 0 and "2 items: 2 baked" in capsys.readouterr().out
    assert (tmp_path / "o" / "take*.npz").exists() and (tmp_path / "o" / "what?.npz").exists()


# ------------------------------------------------------------------ 9. masks and indices


def _mesh() -> Mesh:
    return C.base_rig().mesh


@pytest.mark.parametrize("dtype", [float, int, np.uint8, np.float32])
def test_numeric_zero_one_masks_are_not_index_lists(dtype):
    """Item 9: ``focal=mask.astype(float)`` gave vertices {0, 1}."""
    m = _mesh()
    mask = (np.arange(36) % 7 == 0).astype(dtype)
    rig = C.base_rig()
    for call in (
        lambda: Deformer("x", focal=mask),
        lambda: rig.set_regions("a", focal=mask),
        lambda: selection.grow(m, mask),
        lambda: rig.set_weights("b", mask, 0.5),
        lambda: rig.add("y", falloff=mask),
    ):
        with pytest.raises(RegionError, match="mask given as numbers"):
            call()
    assert Deformer("x", focal=mask.astype(bool)).focal.tolist() == [0, 7, 14, 21, 28, 35]
    assert Deformer("x", focal=np.array([0, 1], dtype=dtype)).focal.tolist() == [0, 1]  # short lists are indices


def test_uint64_indices_never_wrap():
    """Item 9: a uint64 index of 2**64-1 wrapped to -1 and edited the last vertex."""
    big = np.array([2**64 - 1], dtype=np.uint64)
    rig = C.base_rig()
    m = rig.mesh
    before = rig.deformer_weights("b").copy()
    for call in (
        lambda: Deformer("x", focal=big),
        lambda: rig.set_weights("b", big, 1.0),
        lambda: rig.set_regions("a", falloff=big),
        lambda: selection.grow(m, big),
        lambda: rig.deformers[0].set_overrides(big, [0.5]),
    ):
        with pytest.raises(RegionError, match="out of range"):
            call()
    np.testing.assert_array_equal(rig.deformer_weights("b"), before)
    with pytest.raises(BlendError, match="out of range"):
        blend_weights(np.zeros((3, 2)), "normalize", locked=np.array([2**64 - 1], dtype=np.uint64))


# ------------------------------------------------------------------ 10. full disk


FULL_DISK = """
import json, os, resource, signal, sys
import numpy as np
from falloff.engine import Rig
from falloff.engine.errors import FalloffError
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead
rig = Rig.open(sys.argv[1])
rig.mesh  # everything computed before the disk "fills"
rig.weights()
out = {}
calls = (("save", lambda: rig.save(sys.argv[1]), 65536), ("npz", lambda: rig.export_npz(sys.argv[2]), 1024))
for what, call, limit in calls:
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
    try:
        call()
        out[what] = "written"
    except FalloffError as exc:
        out[what] = [type(exc).__name__, isinstance(exc, OSError), str(exc)]
    except Exception as exc:
        out[what] = ["raw " + type(exc).__name__, False, str(exc)]
print(json.dumps(out))
"""


def test_a_full_disk_during_a_save_is_a_clear_error(tmp_path):
    """Item 10: a full disk raised a raw sqlite3.OperationalError; the old file must survive."""
    v, f, _, _ = C.grid(60, 60)  # a project of ~600 KB
    big = Rig(Mesh(v, f, name="big"), [Deformer("a", focal=[0], falloff=range(1, 900), metric="space")])
    p = tmp_path / "big.falloff"
    big.save(p)
    before = p.read_bytes()
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-c", FULL_DISK, str(p), str(tmp_path / "w.npz")],
                         capture_output=True, text=True, timeout=120, env=env)  # fmt: skip
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["save"][:2] == ["ProjectFileError", True] and "old file is untouched" in res["save"][2]
    assert res["npz"][0] == "ExportError"
    assert p.read_bytes() == before and Rig.open(p).names == ["a"]
    assert not [q for q in tmp_path.iterdir() if q.name.endswith(".tmp")]


def test_the_cli_reports_a_full_disk(tmp_path):
    """Item 10: ``falloff bake`` onto a full disk: the item fails with its reason, exit 1, no traceback."""
    project = C.base_project(tmp_path)
    code = textwrap.dedent(
        """
        import resource, signal, sys
        from falloff.engine.cli import main
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (2048, resource.RLIM_INFINITY))
        sys.exit(main(["bake", sys.argv[1], "--out", sys.argv[2], "-q", "--format", "gltf,npz"]))
        """
    )
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-c", code, str(project), str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=120, env=env)  # fmt: skip
    assert out.returncode == 1, out.stdout + out.stderr
    assert "Traceback" not in out.stderr and "failed" in out.stdout and "File too large" in out.stdout


# ------------------------------------------------------------------ 11. temporary files


def test_a_save_removes_only_its_own_temporary_files(tmp_path):
    """Item 11: saving x.falloff deleted the temp file of a concurrent save of x.falloff.v2.falloff."""
    p = tmp_path / "x.falloff"
    mine = tmp_path / ".x.falloff.0123456789ab.tmp"  # left by a killed save of x.falloff
    theirs = [tmp_path / ".x.falloff.v2.falloff.0123456789ab.tmp", tmp_path / ".x.falloff.v2.falloff.k1ll3d.tmp",
              tmp_path / ".x.falloff.tmp", tmp_path / ".xx.falloff.0123456789ab.tmp"]  # fmt: skip
    for q in (mine, *theirs):
        q.write_bytes(b"partial")
    C.base_rig().save(p)
    assert not mine.exists() and all(q.exists() for q in theirs)


def test_a_bake_removes_only_its_own_temporary_files(tmp_path):
    project = C.base_project(tmp_path)
    out = tmp_path / "o"
    out.mkdir()
    mine, theirs = out / ".base.npz.0123456789ab.tmp", out / ".base.npz.v2.npz.0123456789ab.tmp"
    for q in (mine, theirs):
        q.write_bytes(b"partial")
        os.utime(q, (0, 0))
    assert bake([project], out, "npz", mode="serial")[0].status == "baked"
    assert not mine.exists() and theirs.exists()


# ------------------------------------------------------------------ 13. USD names


def test_usd_joint_tokens_stay_distinct_for_any_names(tmp_path):
    """Item 13: "é" was written as \\u00e9, which USD reads as "u00e9": two deformers, one joint."""
    from pxr import Usd, UsdSkel

    rig = C.base_rig()
    names = ["é", "u00e9", "è", "日本", "_", "a b", "a_b", "1x"]
    for k, n in enumerate(names):
        rig.add(n, focal=[k], falloff=[k + 8])
    rig.export_usd(tmp_path / "r.usda")
    stage = Usd.Stage.Open(str(tmp_path / "r.usda"))  # kept: a prim dies with its stage
    prim = stage.GetPrimAtPath("/Rig/Skel")
    joints = list(UsdSkel.Skeleton(prim).GetJointsAttr().Get())
    assert len(joints) == len(set(joints)) == len(rig) + 1 and all(j.isascii() for j in joints)
    assert list(prim.GetAttribute("falloff:deformerNames").Get()) == rig.names


# ------------------------------------------------------------------ 14. message length


def test_error_messages_cut_long_values(tmp_path, capsys):
    """Item 14: a 50 MB field gave a 200 MB message; ``falloff bake`` printed 100 MB."""
    huge = "x" * 50_000_000
    with pytest.raises(FalloffError) as info:
        Deformer("a", metric=huge)
    assert len(str(info.value)) <= MAX_MESSAGE + 10
    rig = C.base_rig()
    for call in (lambda: rig.set_color("a", huge), lambda: rig.rename("a", "b"), lambda: rig.index(huge)):
        with pytest.raises(FalloffError) as info:
            call()
        assert len(str(info.value)) <= MAX_MESSAGE + 10
    p = C.base_project(tmp_path)
    import sqlite3

    con = sqlite3.connect(p)
    con.execute("UPDATE deformers SET spec = json_set(spec, '$.metric', ?) WHERE ord = 0", ("m" * 5_000_000,))
    con.commit()
    con.close()
    with pytest.raises(ProjectFileError) as info:
        Rig.open(p)
    assert len(str(info.value)) <= MAX_MESSAGE + 10 and "characters]" in str(info.value)
    assert main(["bake", str(p), "--out", str(tmp_path / "o"), "-q"]) == 1
    cap = capsys.readouterr()
    assert len(cap.out) + len(cap.err) < 5000


# ------------------------------------------------------------------ 17. renames


def test_renaming_a_deformer_directly_keeps_names_unique(tmp_path):
    """Item 17: ``rig["b"].name = "a"`` bypassed the check and save raised sqlite3.IntegrityError."""
    rig = C.base_rig()
    with pytest.raises(RigError, match="already has a deformer named 'a'"):
        rig["b"].name = "a"
    assert rig.names == ["a", "b"]
    rig["b"].name = "c"  # a free name is fine
    rig.rename("a", "t")
    rig.rename("c", "a")
    rig.rename("t", "c")
    assert rig.names == ["c", "a"]
    rig.undo()
    rig.undo()
    rig.undo()  # undoing the swap passes through names that clash for a moment
    assert rig.names == ["a", "c"]
    rig.save(tmp_path / "r.falloff")
    assert Rig.open(tmp_path / "r.falloff").names == ["a", "c"]
    object.__setattr__(rig["c"], "name", "a")  # past every check: the save still refuses, clearly
    with pytest.raises(ProjectFileError, match="two deformers share a name"):
        rig.save(tmp_path / "r.falloff")
    object.__setattr__(rig["a"], "name", "c")  # rig["a"] is the first of the two: back to distinct names
    removed = rig.remove("a")
    removed.name = "c"  # outside the rig it may take any name
    other = Rig(rig.mesh, [Deformer("c")])
    with pytest.raises(RigError):
        other.add(removed)


# ------------------------------------------------------------------ 20. symlinks, read-only files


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
    rig.export_npz(tmp_path / "w.npz")
    os.symlink(tmp_path / "w.npz", tmp_path / "wl.npz")
    rig.export_npz(tmp_path / "wl.npz")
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
    rig.export_json(w)
    os.chmod(w, 0o444)
    with pytest.raises(ExportError, match="read-only"):
        rig.export_json(w)


# ------------------------------------------------------------------ 21. warp names, control positions


def test_warp_by_name_and_bad_control_positions():
    """Item 21: ``Deformer(warp="cubic")`` raised TypeError; a control at "abc" a bare ValueError."""
    m = _mesh()
    d = Deformer("x", focal=[0], falloff=[1, 2, 6], warp="linear")
    assert d.warp.kind == "linear" and np.isfinite(d.weights(m)).all()
    with pytest.raises(WarpError):
        Deformer("x", warp="cubicc")

    class Odd:
        position = "abc"

    d = Deformer("x", falloff=range(36), control=Odd())
    with pytest.raises(ControlError, match="'abc'"):
        d.weights(m)
    with pytest.raises(ControlError, match="pivot"):
        MatrixControl().pivot = "abc"
    with pytest.raises(ControlError):
        Deformer("x", position="abc")


def test_no_output_replaces_an_input(tmp_path):
    """Item 5: a project (or target mesh) whose path is an output of the batch is never overwritten."""
    C.base_rig().save(tmp_path / "a.npz")  # a project file that happens to end in .npz
    before = (tmp_path / "a.npz").read_bytes()
    C.base_rig().save(tmp_path / "b.falloff")
    res = bake([tmp_path / "a.npz", tmp_path / "b.falloff"], tmp_path, "npz", mode="serial")
    assert [r.status for r in res] == ["failed", "baked"] and "would replace the input" in res[0].error
    assert (tmp_path / "a.npz").read_bytes() == before and Rig.open(tmp_path / "a.npz").names == ["a", "b"]


def test_corrections_use_the_same_index_check():
    """Item 9: offsets and overrides go through the one check (0/1 masks, uint64, negative)."""
    d = Deformer("x")
    for idx, words in (([0, 1, 1, 0], "mask given as numbers"), ([-1], "negative"), ([2**64 - 1], "out of range")):
        with pytest.raises(RegionError, match=words):
            d.set_offsets(np.array(idx, dtype=np.uint64 if idx == [2**64 - 1] else np.int64), 0.1)
    d.set_overrides([3, 1], [0.5, 0.25])
    assert d.overrides[0].tolist() == [1, 3] and d.overrides[1].tolist() == [0.25, 0.5]
