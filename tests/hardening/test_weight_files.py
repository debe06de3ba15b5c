"""Malformed weights files (npz, JSON, Maya XML, glTF skins): only FalloffErrors, bounded work.

Hostile GLB indices, offsets and counts (issue 14 item 15), XML entities in any encoding (16),
sparse Maya files and npz headers that declare more vertices than the mesh has (7).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from falloff.engine import FalloffError, export
from falloff.engine.errors import ExportError

from . import corpus as C

# ------------------------------------------------------------------------------- glTF (item 15)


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


# ----------------------------------------------------------------------- Maya XML (items 7, 16)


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


# --------------------------------------------------------------------------------- npz (item 7)


def test_npz_vertex_count_is_checked_before_reading(tmp_path):
    """Item 7: import_weights checks the declared rows against the mesh before decompressing."""
    p = C.npz_bomb(tmp_path, n_vertices=1000)
    with pytest.raises(ExportError, match="1000 vertices but the mesh has 36"):
        C.base_rig().import_weights(p)
