"""``palette.py``: the default deformer colours and the one colour parser."""

from __future__ import annotations

import colorsys

import numpy as np
from falloff.engine import RigError
from falloff.engine.palette import PALETTE, default_color, hex_to_rgb, parse_color


def test_palette_colours_are_far_apart_and_so_are_their_mixes():
    rgb = np.array([[int(c[i : i + 2], 16) / 255 for i in (1, 3, 5)] for c in PALETTE])
    d = np.linalg.norm(rgb[:, None] - rgb[None], axis=2)
    assert d[np.triu_indices(len(PALETTE), 1)].min() > 0.25
    # Where two colours mix 50/50 the result is not mistaken for a third palette colour.
    for i in range(len(PALETTE)):
        for j in range(i + 1, len(PALETTE)):
            mix = (rgb[i] + rgb[j]) / 2
            others = np.delete(rgb, [i, j], axis=0)
            assert np.linalg.norm(others - mix, axis=1).min() > 0.08


def test_default_color_hands_out_the_palette_first_ignoring_case():
    assert default_color(0) == PALETTE[0]
    assert default_color(5, [PALETTE[0].lower(), PALETTE[2]]) == PALETTE[1]
    assert default_color(0, PALETTE[:-1]) == PALETTE[-1]


def test_past_the_palette_colours_stay_distinct():
    taken = list(PALETTE)
    for i in range(len(PALETTE), 400):
        c = default_color(i, taken)
        assert c not in taken and c == parse_color(c), (i, c)
        taken.append(c)
    # golden-ratio hues: well spread, so consecutive ones differ in hue by about 0.38 of the wheel
    hues = [colorsys.rgb_to_hls(*hex_to_rgb(c))[0] for c in taken[len(PALETTE) : len(PALETTE) + 20]]
    gaps = np.abs((np.diff(hues) + 0.5) % 1.0 - 0.5)
    assert gaps.min() > 0.3


def test_default_color_finds_a_free_colour_when_the_hues_run_out():
    # every golden hue the index could try, and more, already taken: the cube walk finds another
    taken = {default_color(i, PALETTE) for i in range(0, 200)} | set(PALETTE)
    c = default_color(0, taken)
    assert c not in taken and len(c) == 7 and c.startswith("#")


def test_parse_color_by_hand(raises):
    assert parse_color("#e69f00") == "#E69F00"
    assert parse_color(" abc ") == "#AABBCC"
    assert parse_color((1.0, 0.5, 0.0)) == "#FF8000"  # 127.5 rounds to even: 128
    assert parse_color(np.array([0.0, 1.0, 0.2])) == "#00FF33"
    for bad in ("red", "#12345", "#GGGGGG"):
        with raises(RigError, "'#rrggbb'", "#E69F00"):
            parse_color(bad)
    for bad in ((2, 0, 0), (0.5, 0.5), (np.nan, 0, 0)):
        with raises(RigError, "three numbers in [0, 1]"):
            parse_color(bad)
    with raises(RigError, "neither"):
        parse_color(object())


def test_hex_to_rgb_by_hand():
    assert hex_to_rgb("#FF8000") == (1.0, 128 / 255, 0.0)
    assert hex_to_rgb("#f80") == (1.0, 0x88 / 255, 0.0)
    assert hex_to_rgb((0.0, 0.2, 1.0)) == (0.0, 0.2, 1.0)
