"""Display-mode colors: regions, weights (0 lightest, 1 darkest), per-deformer blend."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.widget import colors as C


def test_regions_colors():
    n = 6
    focal = np.array([1, 1, 0, 0, 0, 0], bool)
    fall = np.array([0, 1, 1, 1, 0, 0], bool)  # vertex 1 is in both: focal wins
    rgb = C.regions_colors(n, focal, fall)
    assert rgb.shape == (6, 3) and rgb.dtype == np.float32
    np.testing.assert_allclose(rgb[[0, 1]], [C.FOCAL_RGB] * 2, atol=1e-6)
    np.testing.assert_allclose(rgb[[2, 3]], [C.FALLOFF_RGB] * 2, atol=1e-6)
    np.testing.assert_allclose(rgb[[4, 5]], [C.UNAFFECTED_RGB] * 2, atol=1e-6)


def test_weights_ramp_is_light_to_dark():
    w = np.linspace(0.0, 1.0, 11)
    rgb = C.weights_colors(w)
    np.testing.assert_allclose(rgb[0], C.LIGHT, atol=1e-6)
    np.testing.assert_allclose(rgb[-1], C.DARK, atol=1e-6)
    lum = rgb @ np.array([0.2126, 0.7152, 0.0722])
    assert np.all(np.diff(lum) < 0)
    # NaN and out-of-range weights are shown as the nearest valid weight, never as garbage
    odd = C.weights_colors(np.array([np.nan, -1.0, 2.0]))
    np.testing.assert_allclose(odd, [C.LIGHT, C.LIGHT, C.DARK], atol=1e-6)


def test_blend_single_and_mixed():
    red, blue = "#ff0000", "#0000ff"
    w = np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5], [0.0, 0.0], [0.5, 0.0]])
    rgb = C.blend_colors(w, [red, blue])
    np.testing.assert_allclose(rgb[0], [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(rgb[1], [0, 0, 1], atol=1e-6)
    np.testing.assert_allclose(rgb[2], [0.5, 0, 0.5], atol=1e-6)  # equal parts of both
    np.testing.assert_allclose(rgb[3], C.UNAFFECTED_RGB, atol=1e-6)
    # half weight: halfway between the base and the deformer's color
    np.testing.assert_allclose(rgb[4], 0.5 * np.array(C.UNAFFECTED_RGB) + 0.5 * np.array([1, 0, 0]), atol=1e-6)


def test_blend_without_gradations_shows_extent_and_overlap():
    w = np.array([[0.2, 0.0], [0.01, 0.9], [0.0, 0.0005]])
    rgb = C.blend_colors(w, ["#ff0000", "#0000ff"], gradations=False)
    np.testing.assert_allclose(rgb[0], [1, 0, 0], atol=1e-6)  # any influence: full color
    np.testing.assert_allclose(rgb[1], [0.5, 0, 0.5], atol=1e-6)  # overlap: plain average
    np.testing.assert_allclose(rgb[2], C.UNAFFECTED_RGB, atol=1e-6)  # below the threshold


def test_blend_hides_hidden_deformers_and_handles_none():
    w = np.array([[1.0, 1.0]])
    rgb = C.blend_colors(w, ["#ff0000", "#0000ff"], visible=[False, True])
    np.testing.assert_allclose(rgb[0], [0, 0, 1], atol=1e-6)
    empty = C.blend_colors(np.zeros((3, 0)), [])
    np.testing.assert_allclose(empty, [C.UNAFFECTED_RGB] * 3, atol=1e-6)


def test_hex_colors():
    np.testing.assert_allclose(C.hex_to_rgb("#ff8000"), [1.0, 128 / 255, 0.0])
    np.testing.assert_allclose(C.hex_to_rgb("#f80"), [1.0, 0x88 / 255, 0.0])
    assert C.rgb_to_hex((1.0, 0.5, 0.0)) == "#ff8000"
    with pytest.raises(ValueError):
        C.hex_to_rgb("#12")
