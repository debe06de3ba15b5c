"""Names every file format must hold or refuse clearly (issue 14 items 8, 13, 17).

Control characters XML cannot hold, lone surrogates, non-UTF-8 file names, USD joint tokens
for any Unicode name, and renames that would make two deformers share a name.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, ProjectFileError, RegionError, Rig, export
from falloff.engine.bake import bake
from falloff.engine.errors import ExportError, RigError

from . import corpus as C

# --------------------------------------------------------------------------------- XML (item 8)


@pytest.mark.parametrize("name", ["a\x00b", "esc\x1b[31m", "\x01", "bom\ufffe"])
def test_maya_xml_never_holds_control_characters(tmp_path, name):
    """Item 8: names XML cannot hold are an ExportError, and the bake reports the item failed."""
    rig = C.base_rig()
    rig.rename("a", name)
    with pytest.raises(ExportError, match="XML cannot hold"):
        rig.export_weights(tmp_path / "w.xml")
    assert not (tmp_path / "w.xml").exists()
    rig.save(tmp_path / "p.falloff")
    (r,) = bake([tmp_path / "p.falloff"], tmp_path / "o", "maya", runner="serial")
    assert r.status == "failed" and "XML cannot hold" in r.error


def test_maya_xml_keeps_tabs_and_newlines(tmp_path):
    """Item 8: what XML can hold (tab, newline, any Unicode letter) round-trips exactly."""
    rig = C.base_rig()
    rig.rename("a", "tab\there\nand é 日本")
    rig.export_weights(tmp_path / "w.xml")
    _, names = export.read_maya(tmp_path / "w.xml")
    assert names == ["tab\there\nand é 日本", "b"]


# -------------------------------------------------------------------------- encodings (item 17)


def test_lone_surrogates_are_refused_cleanly(tmp_path):
    """Item 17: a lone surrogate raised UnicodeEncodeError in save and in the Maya export."""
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
    rig.export_weights(os.fsdecode(os.fsencode(str(tmp_path)) + b"/\xffw.xml"))  # a path XML cannot hold verbatim


# ------------------------------------------------------------------------- USD tokens (item 13)


def test_usd_joint_tokens_stay_distinct_for_any_names(tmp_path):
    """Item 13: "é" was written as \\u00e9, which USD reads as "u00e9": two deformers, one joint."""
    from pxr import Usd, UsdSkel  # optional (the bake extra)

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


# ---------------------------------------------------------------------------- renames (item 17)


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
