"""The Rig: structure, blending, caching, explicit edits, deformation (undo/redo and events: test_history.py).

Expected weights come from the deformers evaluated on their own and blended by hand; expected
positions from the controls' closed-form maps.
"""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, FalloffError, Mesh, Rig, Warp
from falloff.engine.controls import LatticeControl, MatrixControl
from falloff.engine.rig import PALETTE, RigError, UnknownDeformerError

from .rigs import left_deformer, left_right_rig, right_deformer, sheet13, x_band, x_column


@pytest.fixture(scope="module")
def mesh() -> Mesh:
    return sheet13()


@pytest.fixture
def rig(mesh) -> Rig:
    return left_right_rig(mesh)


def _by_hand(mesh, deformers, mode="normalize", locked=()):
    """Blend each deformer's own weights by the definitions (no engine blend code)."""
    w = np.stack([d.weights(mesh) for d in deformers], axis=1)
    out = w.copy()
    lock = np.array([d.name in locked for d in deformers])
    for i in range(len(w)):
        fs = w[i, ~lock].sum()
        ls = w[i, lock].sum()
        if fs == 0:
            continue
        if mode == "normalize" or (mode == "anchor" and fs + ls > 1):
            out[i, ~lock] = w[i, ~lock] / fs * max(0.0, 1 - ls)
    return out


# ------------------------------------------------------------------------------ structure


def test_structure_add_remove_rename_reorder(mesh):
    rig = Rig(mesh)
    assert len(rig) == 0 and rig.weights().shape == (mesh.n_vertices, 0)
    a = rig.add(left_deformer(mesh))
    b = rig.add("b", focal=[5], falloff=[6, 7, 8], metric="edges")
    assert isinstance(b, Deformer) and rig.names == ["left", "b"]
    assert rig["b"] is b and rig[0] is a and "left" in rig and a in rig
    rig.rename("b", "brow")
    assert rig.names == ["left", "brow"] and b.name == "brow"
    rig.reorder(["brow", "left"])
    assert rig.names == ["brow", "left"]
    rig.move("left", 0)
    assert rig.names == ["left", "brow"]
    assert rig.remove("left") is a and rig.names == ["brow"]
    with pytest.raises(RigError, match="already"):
        rig.add(Deformer("brow"))
    with pytest.raises(RigError, match="already"):
        rig.add(b)
    with pytest.raises(UnknownDeformerError) as info:
        rig["nope"]
    assert isinstance(info.value, KeyError) and isinstance(info.value, FalloffError)
    assert "brow" in str(info.value)
    with pytest.raises(RigError):
        rig.reorder([])
    rig.add(Deformer("x"), index=0)
    assert rig.names == ["x", "brow"]


def test_default_colours_are_distinct_and_from_the_palette(mesh):
    rig = Rig(mesh, [Deformer(f"d{i}") for i in range(12)])
    colors = rig.colors
    assert len(set(colors)) == 12
    assert colors[: len(PALETTE)] == list(PALETTE)
    rgb = rig.colors_rgb()
    assert rgb.shape == (12, 3) and rgb.min() >= 0 and rgb.max() <= 1
    rig.set_color("d0", (1.0, 0.0, 0.5))
    assert rig.color("d0") == "#FF0080"
    rig.set_color("d1", "#abc")
    assert rig.color("d1") == "#AABBCC"
    for bad in ("red", (2, 0, 0), "#12345"):
        with pytest.raises(RigError):
            rig.set_color("d2", bad)
    # Freed palette colours (d0 and d1 were recoloured, d3 removed) are offered first, in order.
    rig.remove("d3")
    rig.add(Deformer("new"))
    rig.add(Deformer("new2"))
    rig.add(Deformer("new3"))
    assert [rig.color(n) for n in ("new", "new2", "new3")] == [PALETTE[0], PALETTE[1], PALETTE[3]]


# ------------------------------------------------------------------------------ weights


def test_weights_match_blend_by_hand(mesh, rig):
    expect = _by_hand(mesh, [left_deformer(mesh), right_deformer(mesh)])
    np.testing.assert_allclose(rig.weights(), expect, atol=1e-15)
    w = rig.weights()
    some = w.sum(axis=1) > 0
    np.testing.assert_allclose(w[some].sum(axis=1), 1.0, rtol=1e-14)
    assert some.all()  # focal columns at both ends, falloff bands overlap in the middle
    np.testing.assert_array_equal(rig.raw_weights()[:, 0], left_deformer(mesh).weights(mesh))


def test_anchor_and_none(mesh, rig):
    rig.blend = "anchor"
    np.testing.assert_allclose(rig.weights(), _by_hand(mesh, rig.deformers, "anchor"), atol=1e-15)
    assert np.all(rig.weights().sum(axis=1) <= 1 + 1e-12)
    rig.blend = "none"
    np.testing.assert_array_equal(rig.weights(), rig.raw_weights())
    with pytest.raises(FalloffError):
        rig.blend = "mix"


def test_locked_deformer_is_untouched_by_normalization(mesh, rig):
    rig.set_locked("right")
    assert rig.is_locked("right") and rig.locked == [False, True]
    w = rig.weights()
    np.testing.assert_array_equal(w[:, 1], right_deformer(mesh).weights(mesh))
    np.testing.assert_allclose(w, _by_hand(mesh, rig.deformers, locked=("right",)), atol=1e-15)
    with pytest.raises(RigError, match="locked"):
        rig.set_regions("right", focal=[0])
    with pytest.raises(RigError, match="locked"):
        rig.set_weights("right", [0], 0.5)
    rig.set_locked("right", False)
    rig.set_weights("right", [0], 0.5)


def test_hidden_is_display_only(mesh, rig):
    w = rig.weights()
    rig.set_hidden("left")
    assert rig.hidden == [True, False] and rig.is_hidden("left")
    np.testing.assert_array_equal(rig.weights(), w)


def test_only_changed_deformers_are_recomputed(mesh, rig, monkeypatch):
    calls: list[str] = []
    original = Deformer.weights

    def counting(self, m):
        calls.append(self.name)
        return original(self, m)

    monkeypatch.setattr(Deformer, "weights", counting)
    rig.weights()
    assert sorted(calls) == ["left", "right"]
    calls.clear()
    rig.weights()
    rig.set_color("left", "#000000")
    rig.blend = "anchor"
    rig.weights()
    assert calls == []
    rig.set_regions("right", focal=x_column(mesh, 1.1))
    rig.weights()
    assert calls == ["right"]
    calls.clear()
    rig.undo()  # back to a state seen before: served from the cache
    rig.weights()
    assert calls == []
    rig["left"].warp = Warp.linear()  # a change straight on the deformer is seen too
    rig.weights()
    assert calls == ["left"]


# -------------------------------------------------------------------------- explicit edits


def _neighbours(mesh: Mesh) -> list[set[int]]:
    nb: list[set[int]] = [set() for _ in range(mesh.n_vertices)]
    for a, b, c in mesh.faces:
        for u, v in ((a, b), (b, c), (c, a)):
            nb[u].add(int(v))
            nb[v].add(int(u))
    return nb


def test_set_add_smooth_and_clear(mesh, rig):
    base = rig.deformer_weights("left")
    idx = x_band(mesh, 0.0, 0.6)[:5]
    rig.set_weights("left", idx, [0.1, 0.2, 0.3, 0.4, 0.5])
    w = rig.deformer_weights("left")
    np.testing.assert_array_equal(w[idx], [0.1, 0.2, 0.3, 0.4, 0.5])
    others = np.setdiff1d(np.arange(mesh.n_vertices), idx)
    np.testing.assert_array_equal(w[others], base[others])
    # add on top of a set value, and on a computed value (clamped to [0, 1]).
    free = x_band(mesh, 0.0, 0.6)[10:13]
    rig.add_weights("left", np.r_[idx[:2], free], 0.25)
    w = rig.deformer_weights("left")
    np.testing.assert_allclose(w[idx[:2]], [0.35, 0.45], atol=1e-15)
    np.testing.assert_allclose(w[free], np.clip(base[free] + 0.25, 0, 1), atol=1e-15)
    rig.add_weights("left", free, -0.25)
    np.testing.assert_allclose(rig.deformer_weights("left")[free], base[free], atol=1e-15)
    # smooth: w_i <- (1 - s) w_i + s * mean of neighbours, computed with explicit loops.
    rig.clear_edits("left")
    np.testing.assert_array_equal(rig.deformer_weights("left"), base)
    sel = x_band(mesh, 0.0, 0.6)[::3]
    nb = _neighbours(mesh)
    expect = base.copy()
    for _ in range(2):
        prev = expect.copy()
        for i in sel:
            expect[i] = 0.5 * prev[i] + 0.5 * np.mean([prev[j] for j in nb[i]])
    rig.smooth_weights("left", sel, strength=0.5, iterations=2)
    np.testing.assert_allclose(rig.deformer_weights("left"), expect, atol=1e-14)
    # Edits survive a region edit (they are the deformer's corrections).
    rig.set_regions("left", falloff=x_band(mesh, 0.0, 0.7))
    np.testing.assert_allclose(rig.deformer_weights("left")[sel], expect[sel], atol=1e-14)
    with pytest.raises(FalloffError):
        rig.set_weights("left", [0], 1.5)
    with pytest.raises(FalloffError):
        rig.set_weights("left", [mesh.n_vertices], 0.5)


def test_set_weights_values_follow_the_callers_order(mesh, rig):
    rig.set_weights("left", [9, 3, 5], [0.9, 0.3, 0.5])
    np.testing.assert_array_equal(rig.deformer_weights("left")[[3, 5, 9]], [0.3, 0.5, 0.9])


# ------------------------------------------------------------------------------ deformation


def test_identity_controls_give_the_rest_pose(mesh, rig):
    rig.set_control("left", MatrixControl(pivot=(0, 0.6, 0)))
    rig.set_control("right", LatticeControl.around(mesh.vertices, (3, 3, 3)))
    np.testing.assert_allclose(rig.deform(), mesh.vertices, atol=1e-12)
    assert np.array_equal(Rig(mesh, [left_deformer(mesh)]).deform(), mesh.vertices)  # no control at all


@pytest.mark.parametrize("mode", ["normalize", "anchor", "none"])
def test_translations_move_each_point_by_w_times_t(mesh, rig, mode):
    t1, t2 = np.array([0.0, 0.0, 1.0]), np.array([0.3, -0.2, 0.0])
    rig.set_control("left", MatrixControl(pivot=(0, 0.6, 0)).translate(t1))
    rig.set_control("right", MatrixControl(pivot=(1.2, 0.6, 0)).translate(t2))
    rig.blend = mode
    w = rig.weights()
    expect = mesh.vertices + w[:, :1] * t1 + w[:, 1:] * t2
    np.testing.assert_allclose(rig.deform(), expect, atol=1e-12)


def test_normalize_is_linear_blend_skinning(mesh):
    # One joint with weight 1 everywhere: the mesh turns rigidly about the pivot.
    everything = np.arange(mesh.n_vertices)
    d = Deformer("all", focal=everything, control=MatrixControl(pivot=(0.6, 0.6, 0)).rotate(90, (0, 0, 1)))
    rig = Rig(mesh, [d])
    v = mesh.vertices
    expect = np.c_[0.6 - (v[:, 1] - 0.6), 0.6 + (v[:, 0] - 0.6), v[:, 2]]
    np.testing.assert_allclose(rig.deform(), expect, atol=1e-12)
    # Two joints splitting every vertex 50/50: the average of the two rigid results.
    d2 = Deformer("all2", focal=everything, control=MatrixControl().translate((0, 0, 2)))
    rig.add(d2)
    np.testing.assert_allclose(rig.deform(), 0.5 * expect + 0.5 * (v + [0, 0, 2]), atol=1e-12)


def test_lattice_translated_in_a_rig(mesh, rig):
    lat = LatticeControl.around(mesh.vertices, (2, 3, 2)).translate((0, 0, 0.5))
    rig.set_control("left", lat)
    np.testing.assert_allclose(rig.deform(), mesh.vertices + rig.weights()[:, :1] * [0, 0, 0.5], atol=1e-12)


def test_deform_with_explicit_weights(mesh, rig):
    rig.set_control("left", MatrixControl().translate((1, 0, 0)))
    w = np.zeros((mesh.n_vertices, 2))
    w[:, 0] = 0.25
    np.testing.assert_allclose(rig.deform(weights=w), mesh.vertices + [0.25, 0, 0], atol=1e-12)
    with pytest.raises(RigError):
        rig.deform(weights=w[:, :1])


# ---------------------------------------------------------------------------- real mesh


def test_real_mesh_rig(tmp_path, real_mesh):
    mesh = real_mesh("woody")
    v = mesh.vertices
    top = np.flatnonzero(v[:, 1] > np.quantile(v[:, 1], 0.9))
    band = np.flatnonzero((v[:, 1] > np.quantile(v[:, 1], 0.6)) & (v[:, 1] <= np.quantile(v[:, 1], 0.9)))
    head = Deformer(
        "head",
        focal=top,
        falloff=band,
        metric="edges",
        control=MatrixControl(pivot=v[top].mean(axis=0)).translate((0, 0.1, 0)),
    )
    rest = Deformer("body", focal=np.flatnonzero(v[:, 1] < np.quantile(v[:, 1], 0.5)), falloff=band, metric="edges")
    rig = Rig(mesh, [head, rest])
    w = rig.weights()
    assert np.all(np.isfinite(w)) and w.shape == (mesh.n_vertices, 2)
    some = w.sum(axis=1) > 0
    np.testing.assert_allclose(w[some].sum(axis=1), 1.0, rtol=1e-14)
    np.testing.assert_allclose(rig.deform(), v + w[:, :1] * [0, 0.1, 0], atol=1e-12)


def test_joint_positions(mesh, rig):
    rig.set_control("left", MatrixControl(pivot=(0.1, 0.2, 0.3)))
    rig.set_position("left", (0.5, 0.5, 0.5))  # explicit position wins over the control's
    pos = rig.joint_positions()
    np.testing.assert_array_equal(pos[0], [0.5, 0.5, 0.5])
    w = rig.deformer_weights("right")
    np.testing.assert_allclose(pos[1], (w[:, None] * mesh.vertices).sum(axis=0) / w.sum(), atol=1e-12)
