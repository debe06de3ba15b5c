"""engine/io/usd.py: a UsdSkel .usda from arrays and names, read back with Pixar's USD (usd-core)."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, ExportError, Mesh, Rig
from falloff.engine.controls import MatrixControl
from falloff.engine.io.gltf import skin_influences
from falloff.engine.io.usd import write_usda
from pxr import Gf, Usd, UsdSkel

from .geometry import grid, strip


def _skel(stage):
    root = UsdSkel.Root(stage.GetPrimAtPath("/Rig"))
    cache = UsdSkel.Cache()
    cache.Populate(root, Usd.TraverseInstanceProxies())
    (binding,) = cache.ComputeSkelBindings(root, Usd.TraverseInstanceProxies())
    return binding, cache.GetSkelQuery(binding.GetSkeleton())


def test_joints_sit_at_the_pivots_and_names_become_tokens(tmp_path):
    v, f, col, _ = grid(3, 3)
    mesh = Mesh(v, f, name="sq")
    w = np.zeros((9, 2))
    w[col == 0, 0] = 1.0
    w[col == 2, 1] = 0.5
    pivots = np.array([[0.0, 0.5, 0.0], [1.0, 0.5, 0.25]])
    path = tmp_path / "sq.usda"
    write_usda(path, mesh, w, ["left arm", "é"], pivots)
    stage = Usd.Stage.Open(str(path))  # kept alive: its prims are valid only while it lives
    _binding, skel = _skel(stage)
    order = [str(j) for j in skel.GetJointOrder()]
    assert order == ["falloff_root", "falloff_root/left_arm", "falloff_root/_"]  # ASCII tokens, unique
    rest = skel.GetSkeleton().GetRestTransformsAttr().Get()
    np.testing.assert_allclose([list(m.ExtractTranslation()) for m in rest][1:], pivots)
    assert rest[0] == Gf.Matrix4d(1.0)
    assert 'falloff:deformerNames = ["left arm", "é"]' in path.read_text(encoding="utf-8")


def test_what_does_not_fit_is_an_export_error(tmp_path):
    v, f, _, _ = grid(3, 3)
    mesh = Mesh(v, f)
    with pytest.raises(ExportError, match="9 vertices"):
        write_usda(tmp_path / "x.usda", mesh, np.zeros((8, 1)), ["a"], np.zeros((1, 3)))
    with pytest.raises(ExportError, match=r"shape \(1, 3\)"):
        write_usda(tmp_path / "x.usda", mesh, np.zeros((9, 1)), ["a"], np.zeros((2, 3)))
    with pytest.raises(ExportError, match="no faces"):
        write_usda(tmp_path / "x.usda", Mesh(v), np.zeros((9, 1)), ["a"], np.zeros((1, 3)))


def test_rig_export_usd_reads_back_with_pixar_usd(tmp_path):
    """Rig.export_usd: pxr reads the skeleton and the top-4 influences of the blended weights."""
    V, F, col, row = strip()
    mesh = Mesh(V, F)
    rig = Rig(mesh, [
        Deformer("top", focal=row >= 50, falloff=(row > 20) & (row < 50), control=MatrixControl(pivot=(0.1, 1, 0))),
        Deformer("bottom", focal=row <= 5, falloff=(row > 5) & (row < 30), control=MatrixControl(pivot=(0.1, 0, 0))),
    ], blend="anchor")
    path = tmp_path / "strip.usda"
    rig.export_usd(path)
    stage = Usd.Stage.Open(str(path))
    binding, skel = _skel(stage)
    assert [str(j).split("/")[-1] for j in skel.GetJointOrder()] == ["falloff_root", "top", "bottom"]
    (target,) = binding.GetSkinningTargets()
    idx = np.asarray(target.GetJointIndicesPrimvar().Get()).reshape(-1, 4)
    wts = np.asarray(target.GetJointWeightsPrimvar().Get()).reshape(-1, 4)
    # independently: the blended weights of each vertex, scattered back to one column per joint
    dense = np.zeros((mesh.n_vertices, 3))
    np.add.at(dense, (np.repeat(np.arange(mesh.n_vertices), 4), idx.ravel()), wts.ravel())
    joints, top = skin_influences(rig.weights(), 4)
    expected = np.zeros_like(dense)
    np.add.at(expected, (np.repeat(np.arange(mesh.n_vertices), 4), joints.ravel()), top.ravel())
    assert np.allclose(dense, expected, atol=1e-6)
    assert np.allclose(dense[:, 1], rig.weights()[:, 0], atol=1e-6)  # the "top" joint carries its weights
