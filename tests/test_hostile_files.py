"""Hostile files (issue 14): every class of the outside adversarial pass, with a generated corpus.

Classes: SQL in the schema (items 1), sidecar files (2), special files and symlink loops (4),
truncation (6, 24), declared-size bombs (7), encoding (8, 16, 17), hostile GLB (15), damaged
manifests (18), cached weights and masks in projects (22, 23). Every file here is built by
``tests/hostile_corpus.py``; nothing is a committed blob. A blocking call runs under
:func:`deadline`, so a regression fails the test instead of hanging CI.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from falloff.engine import Deformer, Mesh, ProjectFileError, Rig, export
from falloff.engine.bake import bake, expand_projects
from falloff.engine.cli import main
from falloff.engine.errors import ExportError, FalloffError, MeshError, MeshFileError

from . import hostile_corpus as C

REPO = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def deadline(seconds: float = 20.0):
    """Fail (TimeoutError) instead of hanging: SIGALRM interrupts a blocked open() or read()."""

    def expire(signum, frame):
        raise TimeoutError(f"still blocked after {seconds} s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def child(code: str, *args: str, timeout: float = 120.0) -> dict:
    """Run ``code`` in a fresh interpreter; it prints one JSON line.

    The code may call ``_reset_peak()`` once its baseline is in memory (imports, a sound file
    opened). The result gains ``base_mb`` (resident memory at that call), ``peak_mb`` (the
    highest resident memory after it, Linux's VmHWM reset through ``/proc/self/clear_refs``) and
    ``grew_mb``, their difference: what the hostile part alone allocated. Measuring growth, not
    the whole process, keeps the bound independent of how large the baseline happens to be.
    """
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    head = (
        "def _status_mb(field):\n"
        "    for line in open('/proc/self/status'):\n"
        "        if line.startswith(field + ':'):\n"
        "            return int(line.split()[1]) / 1024\n"
        "def _reset_peak():\n"
        "    global _base_mb\n"
        "    with open('/proc/self/clear_refs', 'w') as fh:\n"
        "        fh.write('5')\n"
        "    _base_mb = _status_mb('VmRSS')\n"
        "_base_mb = 0.0\n"
    )
    tail = (
        "\n_out['peak_mb'] = _status_mb('VmHWM')\n_out['base_mb'] = _base_mb\n"
        "_out['grew_mb'] = _out['peak_mb'] - _base_mb\nprint(json.dumps(_out))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", head + textwrap.dedent(code) + tail, *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------------ 1. SQL in the schema


@pytest.mark.parametrize("case", list(C.SQL_CASES))
def test_schema_must_be_exactly_the_writers(tmp_path, case):
    """Item 1: any schema object falloff did not write is refused before a row is read."""
    p = C.SQL_CASES[case](tmp_path)
    with deadline(), pytest.raises(ProjectFileError) as info:
        Rig.open(p)
    msg = str(info.value)
    assert str(p) in msg and ("falloff writes" in msg or "falloff never writes" in msg or "lacks" in msg), msg
    with pytest.raises(ProjectFileError, match="refusing to overwrite"):
        C.base_rig().save(p)  # a save does not blindly replace a file that is not ours


def test_schema_bombs_allocate_nothing(tmp_path):
    """Item 1: the generated-column and unkeyed-zeroblob files fail at once, in bounded memory.

    Before the fix the first made Rig.open use 2.1 GB, the second took 77 s and a MemoryError.
    Measured in a fresh interpreter (its peak resident memory), against the same open of a
    sound project as the baseline.
    """
    bombs = []
    for sub, build in (("g", C.generated_vertices), ("u", C.unkeyed_deformers)):
        (tmp_path / sub).mkdir()
        bombs.append(str(build(tmp_path / sub)))
    assert all(os.path.getsize(b) < 200_000 for b in bombs)
    good = C.base_project(tmp_path)
    res = child(
        """
        import json, sys
        from falloff.engine import Rig, ProjectFileError
        Rig.open(sys.argv[1])
        _reset_peak()
        _out = {}
        for p in sys.argv[2:]:
            try:
                Rig.open(p)
                _out[p] = "opened"
            except ProjectFileError as exc:
                _out[p] = "refused"
        """,
        str(good),
        *bombs,
    )
    assert [res[b] for b in bombs] == ["refused", "refused"]
    # a 1 GB zeroblob (or 9e8 per row) was never built: opening both bombs adds next to nothing
    assert res["grew_mb"] < 150, res


def test_a_value_can_never_be_longer_than_the_file(tmp_path):
    """Item 1: SQLITE_LIMIT_LENGTH is the file's size, so no value read can make a bigger one."""
    from falloff.engine.io.schema import check_header, connect_ro

    p = C.base_project(tmp_path)
    con = connect_ro(str(p), check_header(str(p)))
    try:
        limit = con.getlimit(sqlite3.SQLITE_LIMIT_LENGTH)
        assert limit <= max(1 << 16, p.stat().st_size)
        with pytest.raises(sqlite3.DataError):
            con.execute("SELECT zeroblob(?)", (limit + 1,)).fetchone()
    finally:
        con.close()


# ------------------------------------------------------------------ 2. sidecar files


def _other_rig() -> Rig:
    rig = C.base_rig("ours")
    rig.rename("a", "a-new")
    rig.blend = "anchor"
    return rig


def _plain_sqlite_view(p: Path) -> tuple[str, str, list[str], str]:
    """What any SQLite reader (not falloff's immutable one) sees in the file, and its integrity."""
    con = sqlite3.connect(p)
    try:
        name = con.execute("SELECT name FROM mesh").fetchone()[0]
        blend = con.execute("SELECT blend FROM rig").fetchone()[0]
        names = [r[0] for r in con.execute("SELECT name FROM deformers ORDER BY ord")]
        ok = con.execute("PRAGMA integrity_check").fetchone()[0]
    finally:
        con.close()
    return name, blend, names, ok


def test_a_viewers_pending_wal_never_mixes_into_a_save(tmp_path):
    """Item 2: a -wal left by a database viewer with a change pending."""
    p = C.base_project(tmp_path, "w.falloff")
    viewer = C.viewer_wal(p)
    try:
        _other_rig().save(p)
        assert not os.path.exists(f"{p}-wal") and not os.path.exists(f"{p}-shm")
        back = Rig.open(p)
        assert (back.mesh.name, back.blend, back.names) == ("ours", "anchor", ["a-new", "b"])
        assert _plain_sqlite_view(p) == ("ours", "anchor", ["a-new", "b"], "ok")
    finally:
        viewer.close()  # the viewer checkpoints into the file it had open: the old one
    assert _plain_sqlite_view(p) == ("ours", "anchor", ["a-new", "b"], "ok")
    assert Rig.open(p).mesh.name == "ours"


def test_a_wal_beside_a_project_is_not_read(tmp_path):
    """Item 2: falloff reads the file itself (immutable), never someone's -wal beside it."""
    p = C.base_project(tmp_path, "w.falloff")
    viewer = C.viewer_wal(p)
    try:
        assert Rig.open(p).mesh.name == "sheet"
    finally:
        viewer.close()


def test_a_hot_journal_beside_a_project(tmp_path):
    """Item 2: a -journal of a viewer killed mid-transaction; the fresh save opens whole."""
    p = C.base_project(tmp_path, "j.falloff")
    out = subprocess.run([sys.executable, "-c", C.HOT_JOURNAL, str(p)], capture_output=True, timeout=60)
    assert out.returncode == -signal.SIGKILL
    assert os.path.getsize(f"{p}-journal") > 0
    _other_rig().save(p)
    assert not os.path.exists(f"{p}-journal")
    assert _plain_sqlite_view(p) == ("ours", "anchor", ["a-new", "b"], "ok")
    assert Rig.open(p).names == ["a-new", "b"]


# ------------------------------------------------------------------ 4. special files and loops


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
            with pytest.raises(ProjectFileError, match="FIFO"):
                rig.import_weights(w)
        with pytest.raises(ProjectFileError, match="FIFO"):
            export.read_gltf_weights(C.fifo(tmp_path, "g.glb"))
        with pytest.raises(ProjectFileError, match="FIFO"):
            rig.save(C.fifo(tmp_path, "out.falloff"))
        with pytest.raises(ExportError, match="FIFO"):
            rig.export_npz(C.fifo(tmp_path, "out.npz"))
        project = C.base_project(tmp_path)
        (r,) = bake([project], tmp_path / "o", "npz", target_mesh=C.fifo(tmp_path, "dense.obj"), mode="serial")
    assert r.status == "failed" and "FIFO" in r.error


def test_cli_target_mesh_fifo(tmp_path, capsys):
    """Item 4: ``falloff bake --target-mesh FIFO`` reports the item and exits 1, at once."""
    project = C.base_project(tmp_path)
    with deadline():
        rc = main(["bake", str(project), "--out", str(tmp_path / "o"), "-q", "--target-mesh",
                   str(C.fifo(tmp_path, "dense.ply"))])  # fmt: skip
    assert rc == 1 and "FIFO" in capsys.readouterr().out


@pytest.mark.parametrize("loops", [1, 2, 3])
def test_globs_through_symlink_loops_find_each_project_once(tmp_path, loops):
    """Item 4: ``d/**/*.falloff`` with links back up the tree: one item, and the walk ends."""
    d = C.symlink_loop_tree(tmp_path, loops)
    with deadline():
        paths, unmatched = expand_projects([str(d / "**" / "*.falloff")])
        assert [os.path.realpath(p) for p in paths] == [os.path.realpath(d / "p.falloff")] and not unmatched
        rel = os.path.relpath(d, Path.cwd())
        assert len(expand_projects([os.path.join(rel, "**", "*.falloff")])[0]) == 1  # relative patterns too
        res = bake([str(d / "**" / "*.falloff"), str(d / "l0" / "p.falloff")], tmp_path / "o", "npz", mode="serial")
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


# ------------------------------------------------------------------ 6, 24. truncation and damage


def _icosphere(subdivisions: int = 1) -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions)


@pytest.mark.parametrize("fmt", ["ply", "off"])
def test_text_meshes_cut_short_never_load_smaller(tmp_path, fmt):
    """Item 6: an ASCII PLY or OFF cut anywhere either fails or loads whole (all it declares)."""
    m = _icosphere(1)
    data = (
        trimesh.exchange.ply.export_ply(m, encoding="ascii")
        if fmt == "ply"
        else trimesh.exchange.off.export_off(m).encode()
    )
    body = data.index(b"end_header") + 11 if fmt == "ply" else data.index(b"\n", 4) + 1
    p = tmp_path / f"cut.{fmt}"
    cuts = sorted({*range(body, len(data), 7), *[i + 1 for i in range(body, len(data)) if data[i] == 10]})
    loaded = failed = 0
    for cut in cuts:
        p.write_bytes(data[:cut])
        try:
            got = Mesh.load(p)
        except MeshFileError as exc:
            assert "cut short" in str(exc) or "damaged" in str(exc), str(exc)
            failed += 1
        else:  # only cuts inside the final line's trailing characters can still be whole
            assert (got.n_vertices, got.n_faces) == (len(m.vertices), len(m.faces)), cut
            loaded += 1
    assert failed > 0.9 * len(cuts)


@pytest.mark.parametrize("fmt", ["ply", "stl", "glb"])
def test_binary_meshes_cut_short_never_load_smaller(tmp_path, fmt):
    """Item 6: binary PLY, STL and GLB cut anywhere fail with MeshFileError or load whole."""
    m = _icosphere(1)
    data = {
        "ply": lambda: trimesh.exchange.ply.export_ply(m, encoding="binary"),
        "stl": lambda: trimesh.exchange.stl.export_stl(m),
        "glb": lambda: trimesh.exchange.gltf.export_glb(trimesh.Scene(m)),
    }[fmt]()
    p = tmp_path / f"cut.{fmt}"
    for cut in range(0, len(data), 13):
        p.write_bytes(data[:cut])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                got = Mesh.load(p)
            except FalloffError:
                continue
        assert (got.n_vertices, got.n_faces) == (len(m.vertices), len(m.faces)), cut


@pytest.mark.parametrize(
    "text, words",
    [
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", ("index 0", "start at 1")),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", ("index 0",)),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", ("2 vertices",)),
        (b"v 0 0 0\nv 1 0 0\nv 0 1", ("line 3", "three numbers")),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", ("'x'",)),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ("vertex 4", "3 vertices")),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", ("vertex -4",)),
        (b"v 0 0 0\nv 1 0 0\nv 0 1j 0\nf 1 2 3\n", ("three numbers",)),
    ],
    ids=[
        "face-index-0",
        "face-index-0-first",
        "two-vertex-face",
        "cut-mid-vertex",
        "not-an-index",
        "beyond-the-vertices",
        "relative-beyond",
        "complex-coordinate",
    ],  # fmt: skip
)
def test_damaged_obj_files(tmp_path, text, words):
    """Items 6 and 24: damaged OBJ lines are errors naming the line (index 0 was a warning)."""
    p = tmp_path / "bad.obj"
    p.write_bytes(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # and no DegenerateFacesWarning on the way
        with pytest.raises(MeshFileError) as info:
            Mesh.load(p)
    for w in words:
        assert w in str(info.value), str(info.value)


def test_valid_obj_variants_still_load(tmp_path):
    """Items 6 and 24: relative indices, vt/vn references, comment lines and quads are fine."""
    p = tmp_path / "ok.obj"
    p.write_bytes(b"# c\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf -4/1 -3//1 -2/1/1 -1\n")
    m = Mesh.load(p)
    assert (m.n_vertices, m.n_faces) == (4, 2)


def test_complex_vertices_are_an_error():
    """Item 24: complex coordinates lost their imaginary part silently."""
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1 + 2j, 0]])
    with pytest.raises(MeshError, match="complex"):
        Mesh(v, [[0, 1, 2]])


# ------------------------------------------------------------------ 7. declared-size bombs


def test_declared_size_bombs_fail_before_allocating(tmp_path):
    """Item 7: npz, JSON, Maya XML and ASCII PLY that declare far more than they hold.

    Before: the npz used 6.3 GB for 17 s, JSON raised MemoryError, the Maya file asked for 30 GiB.
    Run in a fresh interpreter; its peak resident memory is the measurement.
    """
    files = [C.npz_bomb(tmp_path), C.json_bomb(tmp_path), C.maya_bomb(tmp_path), C.ply_bomb(tmp_path)]
    assert all(f.stat().st_size < 1 << 20 for f in files)
    res = child(
        """
        import json, sys
        from falloff.engine import Mesh, export
        from falloff.engine.errors import FalloffError
        _reset_peak()
        _out = {}
        for p in sys.argv[1:]:
            try:
                if p.endswith(".ply"):
                    Mesh.load(p)
                else:
                    export.read_weights(p)
                    export.read_weights(p, n_vertices=36)
                _out[p] = "read"
            except FalloffError as exc:
                _out[p] = type(exc).__name__ + ": " + str(exc)
            except MemoryError:
                _out[p] = "MemoryError"
        """,
        *map(str, files),
    )
    for f in files:
        assert res[str(f)].split(":")[0] in ("ExportError", "MeshFileError", "ProjectFileError"), res[str(f)]
    assert res["grew_mb"] < 150, res  # the bombs declared 6.3 GB, 30 GiB and more


def test_npz_vertex_count_is_checked_before_reading(tmp_path):
    """Item 7: import_weights checks the declared rows against the mesh before decompressing."""
    p = C.npz_bomb(tmp_path, n_vertices=1000)
    with pytest.raises(ExportError, match="1000 vertices but the mesh has 36"):
        C.base_rig().import_weights(p)


def _glb_parts(data: bytes) -> tuple[dict, bytes]:
    """The JSON and BIN chunks of a GLB (glTF 2.0 binary container)."""
    n = int.from_bytes(data[12:16], "little")
    doc = json.loads(data[20 : 20 + n])
    m = int.from_bytes(data[20 + n : 24 + n], "little")
    return doc, data[28 + n : 28 + n + m]


def _glb(doc: dict, blob: bytes) -> bytes:
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    chunks = len(js).to_bytes(4, "little") + b"JSON" + js + len(blob).to_bytes(4, "little") + b"BIN\0" + blob
    return b"glTF" + (2).to_bytes(4, "little") + (12 + len(chunks)).to_bytes(4, "little") + chunks


def test_hostile_glb_gives_only_falloff_errors(tmp_path):
    """Item 15: indices, offsets and counts that point outside the file; random damage."""
    rig = C.base_rig()
    good = tmp_path / "good.glb"
    rig.export_gltf(good)
    doc, blob = _glb_parts(good.read_bytes())

    mutations = {
        "joints-accessor-missing": lambda d: d["meshes"][0]["primitives"][0]["attributes"].update(JOINTS_0=99),
        "view-missing": lambda d: d["accessors"][2].update(bufferView=42),
        "count-huge": lambda d: d["accessors"][2].update(count=10**12),
        "offset-huge": lambda d: d["accessors"][3].update(byteOffset=10**9),
        "component-uint32": lambda d: d["accessors"][2].update(componentType=5125),
        "type-scalar": lambda d: d["accessors"][2].update(type="SCALAR"),
        "joint-node-missing": lambda d: d["skins"][0].update(joints=[0, 77]),
        "negative-offset": lambda d: d["bufferViews"][2].update(byteOffset=-5),
        "count-text": lambda d: d["accessors"][3].update(count="many"),
        "no-primitives": lambda d: d["meshes"][0].update(primitives=[]),
        "no-skins": lambda d: d.update(skins=[]),
        "accessors-a-number": lambda d: d.update(accessors=5),
        "joint-name-missing": lambda d: d["nodes"][2].pop("name"),
    }
    p = tmp_path / "m.glb"
    for case, mutate in mutations.items():
        d = json.loads(json.dumps(doc))
        mutate(d)
        p.write_bytes(_glb(d, blob))
        with pytest.raises(FalloffError):
            export.read_gltf_weights(p)
            pytest.fail(case)
    data = good.read_bytes()
    rng = np.random.default_rng(14)
    p = tmp_path / "r.glb"
    for _ in range(200):
        b = bytearray(data)
        for i in rng.integers(0, len(b), size=int(rng.integers(1, 8))):
            b[int(i)] = int(rng.integers(0, 256))
        p.write_bytes(bytes(b[: int(rng.integers(20, len(b) + 1))]))
        try:
            export.read_gltf_weights(p)
        except FalloffError:
            pass


# ------------------------------------------------------------------ 8, 16, 17. encoding


@pytest.mark.parametrize("name", ["a\x00b", "esc\x1b[31m", "\x01", "bom\ufffe"])
def test_maya_xml_never_holds_control_characters(tmp_path, name):
    """Item 8: names XML cannot hold are an ExportError, and the bake reports the item failed."""
    rig = C.base_rig()
    rig.rename("a", name)
    with pytest.raises(ExportError, match="XML cannot hold"):
        rig.export_maya(tmp_path / "w.xml")
    assert not (tmp_path / "w.xml").exists()
    rig.save(tmp_path / "p.falloff")
    (r,) = bake([tmp_path / "p.falloff"], tmp_path / "o", "maya", mode="serial")
    assert r.status == "failed" and "XML cannot hold" in r.error


def test_maya_xml_keeps_tabs_and_newlines(tmp_path):
    """Item 8: what XML can hold (tab, newline, any Unicode letter) round-trips exactly."""
    rig = C.base_rig()
    rig.rename("a", "tab\there\nand é 日本")
    rig.export_maya(tmp_path / "w.xml")
    _, names = export.read_maya(tmp_path / "w.xml")
    assert names == ["tab\there\nand é 日本", "b"]


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-be", "utf-8-sig", "utf-8"])
def test_maya_entities_are_refused_in_any_encoding(tmp_path, encoding):
    """Item 16: 1 KB of entities in UTF-16 expanded to a 1,000,000-character name."""
    lol = '<!ENTITY l0 "lol">' + "".join(f'<!ENTITY l{k} "{f"&l{k - 1};" * 10}">' for k in range(1, 7))
    decl = "" if encoding == "utf-8-sig" else f'<?xml version="1.0" encoding="{encoding.replace("-be", "")}"?>'
    text = f'{decl}<!DOCTYPE d [{lol}]><deformerWeight><weights source="&l6;"/></deformerWeight>'
    p = tmp_path / "e.xml"
    p.write_bytes(text.encode(encoding))
    with pytest.raises(ExportError, match="DOCTYPE or entities"):
        export.read_maya(p)


def test_lone_surrogates_are_refused_cleanly(tmp_path):
    """Item 17: a lone surrogate raised UnicodeEncodeError in save and in the Maya export."""
    from falloff.engine.errors import RegionError

    with pytest.raises(RegionError, match="surrogate"):
        Deformer("bad\ud800")
    rig = C.base_rig()
    with pytest.raises(RegionError, match="surrogate"):
        rig.rename("a", "\udfff")
    assert rig.names == ["a", "b"]
    rig.mesh.name = "mesh\ud83d"
    with pytest.raises(ProjectFileError, match="surrogate"):
        rig.save(tmp_path / "p.falloff")
    with pytest.raises(ExportError, match="XML cannot hold"):
        export.write_maya(tmp_path / "w.xml", np.zeros((36, 1)), ["a"], shape="s\udc80")
    assert not (tmp_path / "p.falloff").exists() and not (tmp_path / "w.xml").exists()


# ------------------------------------------------------------------ 18. damaged manifests


@pytest.mark.parametrize("content", [b"[" * 100_000, b"{" * 50_000, b"\xff\xfe", b'{"key": 1' * 1000])
def test_a_damaged_manifest_means_bake_again(tmp_path, content):
    """Item 18: ``[`` x 100,000 failed its item with RecursionError on every run until --force."""
    project = C.base_project(tmp_path)
    out = tmp_path / "o"
    (first,) = bake([project], out, "npz", mode="serial")
    manifest = out / ".falloff-manifests" / "base.bake.json"
    manifest.write_bytes(content)
    (again,) = bake([project], out, "npz", mode="serial")
    assert (first.status, again.status) == ("baked", "baked")
    (third,) = bake([project], out, "npz", mode="serial")
    assert third.status == "skipped"  # the manifest was rewritten whole


# ------------------------------------------------------------------ 22, 23. cached weights, masks


def _set_spec(p: Path, change) -> None:
    con = sqlite3.connect(p)
    spec = json.loads(con.execute("SELECT spec FROM deformers WHERE ord = 0").fetchone()[0])
    change(spec)
    con.execute("UPDATE deformers SET spec = ? WHERE ord = 0", (json.dumps(spec),))
    con.commit()
    con.close()


def test_tampered_cached_weights_are_recomputed(tmp_path):
    """Item 22: weights whose checksum fails are not trusted, even with a matching fingerprint."""
    rig = C.base_rig()
    p = tmp_path / "t.falloff"
    rig.save(p)
    want = rig.raw_weights()
    con = sqlite3.connect(p)
    w = np.frombuffer(con.execute("SELECT weights FROM deformers WHERE ord = 0").fetchone()[0], "<f8") * (2 / 3)
    assert abs(w.max() - 0.667) < 1e-3
    con.execute("UPDATE deformers SET weights = ? WHERE ord = 0", (w.astype("<f8").tobytes(),))
    con.commit()
    con.close()
    back = Rig.open(p)
    np.testing.assert_array_equal(back.raw_weights(), want)  # recomputed from the regions: max 1
    assert back.stats["computed"] == 1  # the tampered deformer only
    rig.save(tmp_path / "u.falloff")
    intact = Rig.open(tmp_path / "u.falloff")
    intact.raw_weights()
    assert intact.stats["computed"] == 0  # an intact cache is still used


def test_a_stored_mask_of_the_wrong_length_fails_at_open(tmp_path):
    """Item 23: a bool mask of 5 entries for 36 vertices failed only at the first weights()."""
    p = C.base_project(tmp_path)
    _set_spec(p, lambda s: s.update(focal=[True, False, True, False, False]))
    with pytest.raises(ProjectFileError, match="does not fit the mesh.*5 entries"):
        Rig.open(p)


def test_a_sparse_maya_file_cannot_declare_vertices_by_its_largest_index(tmp_path):
    """Item 7: one point at vertex 1e8 and no <shape>: 100 bytes must not make an 800 MB matrix."""
    p = tmp_path / "sparse.xml"
    p.write_text('<deformerWeight><weights source="j"><point index="100000000" value="1"/></weights></deformerWeight>')
    with pytest.raises(ExportError, match="pass n_vertices="):
        export.read_maya(p)
    p.write_text('<deformerWeight><weights source="j"><point index="30" value="0.5"/></weights></deformerWeight>')
    w, names = export.read_maya(p)  # small sparse files still read without n_vertices
    assert w.shape == (31, 1) and w[30, 0] == 0.5 and names == ["j"]
    assert C.base_rig().import_weights(p, create=True) == ["j"]  # the rig gives the count


def test_a_gltf_naming_a_fifo_fails_fast(tmp_path):
    """Item 4: a .gltf whose buffer is a FIFO (trimesh would open and block on it)."""
    C.fifo(tmp_path, "buf.bin")
    doc = {"asset": {"version": "2.0"}, "buffers": [{"uri": "buf.bin", "byteLength": 36}]}
    (tmp_path / "m.gltf").write_text(json.dumps(doc))
    with deadline(), pytest.raises(MeshFileError, match="FIFO"):
        Mesh.load(tmp_path / "m.gltf")


def test_a_file_name_that_is_not_utf8(tmp_path):
    """Item 17: a mesh file named with undecodable bytes gives a name every file format can store."""
    raw = os.fsencode(str(tmp_path)) + b"/\xff\xfeshape.obj"
    with open(raw, "wb") as f:
        f.write(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    m = Mesh.load(os.fsdecode(raw))
    assert m.name == "\ufffd\ufffdshape"
    rig = Rig(m, [Deformer("a", focal=[0], falloff=[1, 2])])
    rig.save(tmp_path / "p.falloff")
    assert Rig.open(tmp_path / "p.falloff").mesh.name == m.name
    rig.export_maya(os.fsdecode(os.fsencode(str(tmp_path)) + b"/\xffw.xml"))  # a path XML cannot hold verbatim


def test_devices_and_sockets_fail_fast(tmp_path):
    """Item 4: a character device (through a link with a mesh's name) and a socket file."""
    import socket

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
            with pytest.raises(ProjectFileError, match="character device"):
                export.read_npz(tmp_path / "z.npz")
            with pytest.raises(ProjectFileError):
                Rig.open(tmp_path / "s.falloff")
            with pytest.raises(ProjectFileError, match="socket"):
                C.base_rig().save(tmp_path / "s.falloff")
    finally:
        s.close()


def test_values_adding_up_to_more_than_the_file_are_refused(tmp_path):
    """Item 1: the cell budget (lengths from record headers) against the file's size."""
    from falloff.engine.io import schema

    p = C.base_project(tmp_path)
    size = schema.check_header(str(p))
    con = schema.connect_ro(str(p), size)
    try:
        schema.check_cells(con, str(p), size)  # a sound file fits in itself
        with pytest.raises(ProjectFileError, match="values add up to"):
            schema.check_cells(con, str(p), 1000)  # as if its cells shared pages
    finally:
        con.close()


def test_cached_weights_without_a_checksum_are_recomputed_once(tmp_path):
    """Item 22: a file saved before the checksum existed (fingerprint only) is recomputed, then sealed."""
    rig = C.base_rig()
    p = tmp_path / "old.falloff"
    rig.save(p)
    con = sqlite3.connect(p)
    con.execute("UPDATE deformers SET fingerprint = substr(fingerprint, 1, instr(fingerprint, ':') - 1)")
    con.commit()
    con.close()
    back = Rig.open(p)
    np.testing.assert_array_equal(back.raw_weights(), rig.raw_weights())
    assert back.stats["computed"] == 2
    back.save(p)
    again = Rig.open(p)
    again.raw_weights()
    assert again.stats["computed"] == 0


def test_tampered_blended_weights_fail_their_checksum(tmp_path):
    """Item 22: the blended matrix read without a Rig (store.read_blended) is checked too."""
    from falloff.engine import store

    rig = C.base_rig()
    p = tmp_path / "b.falloff"
    rig.save(p)
    w, names = store.read_blended(p)
    np.testing.assert_array_equal(w, rig.weights())
    con = sqlite3.connect(p)
    con.execute("UPDATE blended SET weights = ?", ((w * 0.5).astype("<f8").tobytes(),))
    con.commit()
    con.close()
    with pytest.raises(ProjectFileError, match="fail their checksum"):
        store.read_blended(p)
    np.testing.assert_array_equal(Rig.open(p).weights(), rig.weights())  # the rig recomputes them
