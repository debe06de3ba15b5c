"""Hostile batch-bake inputs (issue 14 items 4, 5, 12, 18, 19): peers, addresses, names, manifests.

A peer that is not a Dask scheduler fails within the timeout; a bad address is a usage error
(exit 2); outputs never collide, even on case-insensitive or normalizing file systems, and never
replace an input; glob characters can be passed literally; a damaged manifest means bake again.
"""

from __future__ import annotations

import unicodedata

import pytest
from falloff.engine import Rig, export
from falloff.engine.bake import bake, plan
from falloff.engine.cli import main

from ..processes import deadline
from . import corpus as C

# --------------------------------------------- network peers, scheduler addresses (items 4, 12)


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


# ------------------------------------------------------------------- output names (items 5, 19)


def _outputs(item, formats) -> list[str]:
    return [item.output(f) for f in formats] + [item.manifest]


def test_bake_outputs_never_collide(tmp_path):
    """Item 5: ``a.bake.falloff`` and ``a.falloff`` shared ``a.bake.json`` (a's manifest won)."""
    for stem in ("a.bake", "a"):
        rig = C.base_rig()
        rig.blend = "none"  # exported as computed, so each file's limit shows
        rig.set_limits("a", 0.5 if stem == "a" else 0.9, 0.0)
        rig.save(tmp_path / f"{stem}.falloff")
    res = bake([tmp_path / "a.bake.falloff", tmp_path / "a.falloff"], tmp_path / "o", "json,npz", runner="serial")
    assert [r.status for r in res] == ["baked", "baked"]
    (w1, n1), (w2, n2) = (export.read_json(tmp_path / "o" / f"{s}.json") for s in ("a.bake", "a"))
    assert w1[:, 0].max() == 0.9 and w2[:, 0].max() == 0.5  # each item kept its own weights
    again = bake([tmp_path / "a.bake.falloff", tmp_path / "a.falloff"], tmp_path / "o", "json,npz", runner="serial")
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
    res = bake([tmp_path / "shot[v2].falloff"], tmp_path / "o", "npz", runner="serial")
    assert [(r.status, r.name) for r in res] == [("baked", "shot[v2]")]
    rc = main(["bake", str(tmp_path / "take*.falloff"), str(tmp_path / "what?.falloff"), "--out",
               str(tmp_path / "o"), "-q", "--format", "npz"])  # fmt: skip
    assert rc == 0 and "2 items: 2 baked" in capsys.readouterr().out
    assert (tmp_path / "o" / "take*.npz").exists() and (tmp_path / "o" / "what?.npz").exists()


def test_no_output_replaces_an_input(tmp_path):
    """Item 5: a project (or target mesh) whose path is an output of the batch is never overwritten."""
    C.base_rig().save(tmp_path / "a.npz")  # a project file that happens to end in .npz
    before = (tmp_path / "a.npz").read_bytes()
    C.base_rig().save(tmp_path / "b.falloff")
    res = bake([tmp_path / "a.npz", tmp_path / "b.falloff"], tmp_path, "npz", runner="serial")
    assert [r.status for r in res] == ["failed", "baked"] and "would replace the input" in res[0].error
    assert (tmp_path / "a.npz").read_bytes() == before and Rig.open(tmp_path / "a.npz").names == ["a", "b"]


# ------------------------------------------------------------------ damaged manifests (item 18)


@pytest.mark.parametrize("content", [b"[" * 100_000, b"{" * 50_000, b"\xff\xfe", b'{"key": 1' * 1000])
def test_a_damaged_manifest_means_bake_again(tmp_path, content):
    """Item 18: ``[`` x 100,000 failed its item with RecursionError on every run until --force."""
    project = C.base_project(tmp_path)
    out = tmp_path / "o"
    (first,) = bake([project], out, "npz", runner="serial")
    manifest = out / ".falloff-manifests" / "base.bake.json"
    manifest.write_bytes(content)
    (again,) = bake([project], out, "npz", runner="serial")
    assert (first.status, again.status) == ("baked", "baked")
    (third,) = bake([project], out, "npz", runner="serial")
    assert third.status == "skipped"  # the manifest was rewritten whole
