"""Bad regions, indices, masks, limits, metrics, warps and control positions (issue 14 items 9, 21).

Each is a clear :class:`RegionError` (or the metric's, warp's, control's error) naming the fix;
the edge cases that are valid (empty, everything focal, overlaps, repeats) give documented weights.
"""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, MetricError, RegionError, Warp, WarpError, selection
from falloff.engine.blend import blend as blend_weights
from falloff.engine.controls import MatrixControl
from falloff.engine.errors import BlendError, ControlError

from ..geometry import strip
from . import corpus as C

LIN = Warp.linear()

pytestmark = pytest.mark.watchdog(120)


@pytest.fixture(scope="module")
def small():
    V, F, _, row = strip(rows=11)
    return Mesh(V, F), row


@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        ({"focal": [100]}, RegionError, ("100", "out of range", "0..32")),
        ({"falloff": [0, 33]}, RegionError, ("33", "out of range")),
        ({"focal": [-1]}, RegionError, ("-1", "negative", "start at 0")),
        ({"focal": [0.5]}, RegionError, ("integers",)),
        ({"focal": [np.nan]}, RegionError, ("integers",)),
        ({"focal": ["a"]}, RegionError, ("integers",)),
        ({"focal": np.ones(5, bool)}, RegionError, ("5 entries", "33 vertices")),
        ({"focal": np.ones((2, 33), bool)}, RegionError, ("one-dimensional",)),
        ({"metric": "geodesik"}, MetricError, ("unknown metric", "surface")),
        (lambda: {"warp": Warp.custom([[0, 0], [0, 1]])}, WarpError, ("increasing",)),
        ({"max_weight": 2.0}, RegionError, ("0 <= min_weight <= max_weight <= 1",)),
        ({"min_weight": 0.8, "max_weight": 0.5}, RegionError, ("min_weight <= max_weight",)),
        ({"max_weight": np.nan}, RegionError, ("max_weight",)),
    ],
    ids=[
        "focal-out-of-range",
        "falloff-out-of-range",
        "negative-index",
        "fractional-index",
        "nan-index",
        "string-index",
        "mask-wrong-length",
        "mask-2d",
        "unknown-metric",
        "warp-x-not-increasing",
        "max-weight-above-1",
        "min-above-max",
        "nan-limit",
    ],
)
def test_bad_selections_are_clear_errors(small, kwargs, error, words, raises):
    mesh, _ = small
    with raises(error, *words):
        Deformer("d", **(kwargs() if callable(kwargs) else kwargs)).weights(mesh)


def test_empty_selection_gives_zero_weights(small, valid):
    mesh, _ = small
    assert not valid(Deformer("d").weights(mesh), mesh.n_vertices).any()


def test_everything_focal_gives_max_weight(small, valid):
    mesh, _ = small
    w = valid(Deformer("d", focal=range(33), max_weight=0.7).weights(mesh), 33)
    assert np.all(w == 0.7)


def test_everything_falloff_needs_a_position(small, raises, valid):
    mesh, row = small
    with raises(RegionError, "control position", "position="):
        Deformer("d", falloff=range(33)).weights(mesh)
    # With a position at row 0: the nearest vertex is the focal stand-in, the far end (row 10) is 0.
    w = valid(Deformer("d", falloff=range(33), position=[0.1, 0.0, 0.0], metric="edges", warp=LIN).weights(mesh), 33)
    i0 = np.flatnonzero((row == 0) & np.isclose(mesh.vertices[:, 0], 0.1))[0]
    assert w[i0] == 1.0 and w[row == 10].min() == 0.0 and w.argmin() in np.flatnonzero(row == 10)


def test_overlapping_focal_and_falloff_focal_wins(small, valid):
    mesh, row = small
    both = Deformer("d", focal=row >= 10, falloff=row >= 0, warp=LIN).weights(mesh)
    ref = Deformer("d", focal=row >= 10, falloff=(row > 0) & (row < 10), warp=LIN).weights(mesh)
    # falloff covering everything: no unaffected region is painted, so its stand-in (row 0) is inferred
    assert np.allclose(valid(both, 33), ref) and np.allclose(ref, row / 10)
    same = Deformer("d", focal=[0, 1, 2], falloff=[0, 1, 2]).weights(mesh)
    assert np.all(same[[0, 1, 2]] == 1.0) and same.sum() == 3.0


def test_selection_with_duplicates_and_unsorted(small, valid):
    mesh, row = small
    d = Deformer("d", focal=[32, 32, 31, 30], falloff=list(range(29, 2, -1)) * 2)
    assert list(d.focal) == [30, 31, 32] and list(d.falloff) == list(range(3, 30))
    valid(d.weights(mesh), 33)


# -------------------------------------------------- numbers as masks, wrapping indices (item 9)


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


def test_corrections_use_the_same_index_check():
    """Item 9: offsets and overrides go through the one check (0/1 masks, uint64, negative)."""
    d = Deformer("x")
    for idx, words in (([0, 1, 1, 0], "mask given as numbers"), ([-1], "negative"), ([2**64 - 1], "out of range")):
        with pytest.raises(RegionError, match=words):
            d.set_offsets(np.array(idx, dtype=np.uint64 if idx == [2**64 - 1] else np.int64), 0.1)
    d.set_overrides([3, 1], [0.5, 0.25])
    assert d.overrides[0].tolist() == [1, 3] and d.overrides[1].tolist() == [0.25, 0.5]


# ------------------------------------------------------ warp names, control positions (item 21)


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
