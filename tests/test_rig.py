"""The Rig: structure, blending, caching, explicit edits, undo/redo, events, deformation.

Expected weights come from the deformers evaluated on their own and blended by hand; expected
positions from the controls' closed-form maps.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from falloff.engine import Deformer, FalloffError, Mesh, Rig, Warp
from falloff.engine.controls import LatticeControl, MatrixControl
from falloff.engine.rig import PALETTE, RigChange, RigError, UnknownDeformerError

from .geometry import grid

NX = NY = 13


@pytest.fixture(scope="module")
def mesh() -> Mesh:
    v, f, _, _ = grid(NX, NY, width=1.2, height=1.2)
    return Mesh(v, f, name="sheet")


def _col(mesh: Mesh, x: float, tol: float = 1e-9) -> np.ndarray:
    return np.flatnonzero(np.abs(mesh.vertices[:, 0] - x) < tol)


def _band(mesh: Mesh, lo: float, hi: float) -> np.ndarray:
    x = mesh.vertices[:, 0]
    return np.flatnonzero((x > lo + 1e-9) & (x < hi - 1e-9))


def _left(mesh):
    # focal: column x = 0; falloff: 0 < x < 0.6 (unaffected beyond).
    return Deformer("left", focal=_col(mesh, 0.0), falloff=_band(mesh, 0.0, 0.6), metric="edges")


def _right(mesh):
    return Deformer("right", focal=_col(mesh, 1.2), falloff=_band(mesh, 0.4, 1.2), metric="edges")


@pytest.fixture
def rig(mesh) -> Rig:
    return Rig(mesh, [_left(mesh), _right(mesh)])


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
    a = rig.add(_left(mesh))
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
    expect = _by_hand(mesh, [_left(mesh), _right(mesh)])
    np.testing.assert_allclose(rig.weights(), expect, atol=1e-15)
    w = rig.weights()
    some = w.sum(axis=1) > 0
    np.testing.assert_allclose(w[some].sum(axis=1), 1.0, rtol=1e-14)
    assert some.all()  # focal columns at both ends, falloff bands overlap in the middle
    np.testing.assert_array_equal(rig.raw_weights()[:, 0], _left(mesh).weights(mesh))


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
    np.testing.assert_array_equal(w[:, 1], _right(mesh).weights(mesh))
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
    rig.set_regions("right", focal=_col(mesh, 1.1))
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
    idx = _band(mesh, 0.0, 0.6)[:5]
    rig.set_weights("left", idx, [0.1, 0.2, 0.3, 0.4, 0.5])
    w = rig.deformer_weights("left")
    np.testing.assert_array_equal(w[idx], [0.1, 0.2, 0.3, 0.4, 0.5])
    others = np.setdiff1d(np.arange(mesh.n_vertices), idx)
    np.testing.assert_array_equal(w[others], base[others])
    # add on top of a set value, and on a computed value (clamped to [0, 1]).
    free = _band(mesh, 0.0, 0.6)[10:13]
    rig.add_weights("left", np.r_[idx[:2], free], 0.25)
    w = rig.deformer_weights("left")
    np.testing.assert_allclose(w[idx[:2]], [0.35, 0.45], atol=1e-15)
    np.testing.assert_allclose(w[free], np.clip(base[free] + 0.25, 0, 1), atol=1e-15)
    rig.add_weights("left", free, -0.25)
    np.testing.assert_allclose(rig.deformer_weights("left")[free], base[free], atol=1e-15)
    # smooth: w_i <- (1 - s) w_i + s * mean of neighbours, computed with explicit loops.
    rig.clear_edits("left")
    np.testing.assert_array_equal(rig.deformer_weights("left"), base)
    sel = _band(mesh, 0.0, 0.6)[::3]
    nb = _neighbours(mesh)
    expect = base.copy()
    for _ in range(2):
        prev = expect.copy()
        for i in sel:
            expect[i] = 0.5 * prev[i] + 0.5 * np.mean([prev[j] for j in nb[i]])
    rig.smooth_weights("left", sel, strength=0.5, iterations=2)
    np.testing.assert_allclose(rig.deformer_weights("left"), expect, atol=1e-14)
    # Edits survive a region edit (they are the deformer's corrections).
    rig.set_regions("left", falloff=_band(mesh, 0.0, 0.7))
    np.testing.assert_allclose(rig.deformer_weights("left")[sel], expect[sel], atol=1e-14)
    with pytest.raises(FalloffError):
        rig.set_weights("left", [0], 1.5)
    with pytest.raises(FalloffError):
        rig.set_weights("left", [mesh.n_vertices], 0.5)


def test_set_weights_values_follow_the_callers_order(mesh, rig):
    rig.set_weights("left", [9, 3, 5], [0.9, 0.3, 0.5])
    np.testing.assert_array_equal(rig.deformer_weights("left")[[3, 5, 9]], [0.3, 0.5, 0.9])


# ---------------------------------------------------------------------------- undo / redo


def test_undo_redo_walks_every_kind_of_edit(mesh, rig):
    snapshots = []

    def snap():
        snapshots.append((rig.names, rig.colors, rig.hidden, rig.locked, rig.blend, rig.weights()))

    snap()
    steps = [
        lambda: rig.set_regions("left", focal=_col(mesh, 0.1), falloff=_band(mesh, 0.1, 0.7)),
        lambda: rig.paint_region("left", _col(mesh, 0.2), "focal"),
        lambda: rig.set_metric("left", "space"),
        lambda: rig.set_warp("left", Warp.linear()),
        lambda: rig.set_limits("right", max_weight=0.8, min_weight=0.1),
        lambda: rig.set_weights("right", [0, 1, 2], 0.7),
        lambda: rig.add_weights("left", [3, 4], 0.2),
        lambda: rig.smooth_weights("left", _band(mesh, 0.1, 0.7)),
        lambda: rig.set_position("left", (0, 0, 1)),
        lambda: rig.set_control("right", MatrixControl(pivot=(1.2, 0.6, 0))),
        lambda: rig.add(Deformer("mid", focal=_col(mesh, 0.6), falloff=_band(mesh, 0.3, 0.9), metric="edges")),
        lambda: rig.rename("mid", "middle"),
        lambda: rig.set_color("middle", "#123456"),
        lambda: rig.reorder(["middle", "left", "right"]),
        lambda: rig.set_locked("left"),
        lambda: rig.set_hidden("right"),
        lambda: setattr(rig, "blend", "anchor"),
        lambda: rig.remove("right"),
        lambda: rig.clear_edits("middle"),
    ]
    for step in steps:
        step()
        snap()
    n = len(rig.history)
    assert n == len(steps) - 1  # clear_edits on a deformer with no edits changes nothing
    snapshots.pop()  # the no-op step's snapshot; snapshots[-1] is the current state

    def same(a, b):
        return a[:5] == b[:5] and np.array_equal(a[5], b[5])

    for i in range(len(snapshots) - 2, -1, -1):
        assert rig.undo() is not None
        now = (rig.names, rig.colors, rig.hidden, rig.locked, rig.blend, rig.weights())
        assert same(now, snapshots[i]), f"undo to step {i}"
    assert rig.undo() is None and not rig.can_undo
    for i in range(1, len(snapshots)):
        assert rig.redo() is not None
        now = (rig.names, rig.colors, rig.hidden, rig.locked, rig.blend, rig.weights())
        assert same(now, snapshots[i]), f"redo to step {i}"
    # A new edit after undo clears the redo stack.
    rig.undo()
    rig.set_color("middle", "#000000")
    assert not rig.can_redo


def test_undo_restores_the_same_objects(mesh, rig):
    d = rig["left"]
    ctl = MatrixControl(pivot=(0, 0.6, 0))
    rig.set_control("left", ctl)
    with rig.edit_control("left") as joint:
        joint.translate((0, 0, 1))
    moved = rig.deform()
    rig.undo()
    assert rig["left"] is d and d.control is ctl and ctl.is_identity()
    rig.redo()
    np.testing.assert_array_equal(rig.deform(), moved)


def test_transaction_is_one_step_and_rolls_back_on_error(mesh, rig):
    before = rig.weights()
    with rig.transaction("stroke"):
        rig.paint_region("left", [20, 21], "focal")
        rig.paint_region("left", [22], "focal")
        rig["right"].min_weight = 0.2  # straight on the deformer: captured too
    assert rig.history[-1] == "stroke" and len(rig.history) == 1
    rig.undo()
    np.testing.assert_array_equal(rig.weights(), before)
    assert rig["right"].min_weight == 0.0
    with pytest.raises(FalloffError):
        with rig.transaction("bad"):
            rig.set_metric("left", "space")
            rig.set_metric("left", "telepathy")
    assert rig["left"].metric == "edges" and not rig.can_undo
    # Manual enter/exit, as a widget does across mouse events.
    cm = rig.transaction("drag")
    cm.__enter__()
    rig.paint_region("left", [30], "focal")
    with pytest.raises(RigError):
        rig.undo()
    cm.__exit__(None, None, None)
    assert rig.history == ["drag"]


# ---------------------------------------------------------------------------------- events


def test_observe_reports_changes(mesh, rig):
    seen: list[RigChange] = []
    stop = rig.observe(seen.append)
    rig.set_regions("left", focal=_col(mesh, 0.1))
    assert seen[-1].what >= {"weights", "deform"} and seen[-1].names == ("left",) and seen[-1].source == "edit"
    rig.set_color("right", "#000000")
    assert seen[-1].what == {"display"} and seen[-1].names == ("right",)
    rig.add(Deformer("extra"))
    assert "structure" in seen[-1].what and "extra" in seen[-1].names
    rig.undo()
    assert seen[-1].source == "undo" and "structure" in seen[-1].what
    rig.redo()
    assert seen[-1].source == "redo"
    rig.set_control("left", MatrixControl())
    with rig.edit_control("left") as c:
        c.translate((1, 0, 0))
    assert seen[-1].what == {"deform"}
    n = len(seen)
    with rig.transaction("two"):
        rig.set_metric("left", "space")
        rig.set_metric("right", "space")
    assert len(seen) == n + 1 and set(seen[-1].names) == {"left", "right"}
    stop()
    rig.set_metric("left", "edges")
    assert len(seen) == n + 1

    def broken(change):
        raise RuntimeError("view crashed")

    rig.observe(broken)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rig.set_metric("left", "space")
    assert any("view crashed" in str(w.message) for w in caught)
    assert rig["left"].metric == "space"


# ------------------------------------------------------------------------------ deformation


def test_identity_controls_give_the_rest_pose(mesh, rig):
    rig.set_control("left", MatrixControl(pivot=(0, 0.6, 0)))
    rig.set_control("right", LatticeControl.around(mesh.vertices, (3, 3, 3)))
    np.testing.assert_allclose(rig.deform(), mesh.vertices, atol=1e-12)
    assert np.array_equal(Rig(mesh, [_left(mesh)]).deform(), mesh.vertices)  # no control at all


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
