"""Display colours of deformers: the default palette, and the one parser of colour values.

Every colour the engine stores is ``"#RRGGBB"`` (upper case), from :func:`parse_color`.
:func:`default_color` hands out distinct colours for any number of deformers: the palette first,
then golden-ratio hues, then (past a few thousand deformers, where 8-bit hues run out) a walk
over all 2**24 colours that visits each once; it always returns.
"""

from __future__ import annotations

import colorsys
from collections.abc import Iterable
from typing import Any

import numpy as np

from .errors import RigError, qclip

__all__ = ["PALETTE", "default_color", "hex_to_rgb", "parse_color"]

# Okabe & Ito's colour-blind-safe qualitative palette (minus black), reordered so neighbours
# differ in hue and lightness; mixes of any two stay distinguishable from every third.
PALETTE: tuple[str, ...] = (
    "#E69F00",  # orange
    "#56B4E9",  # sky blue
    "#009E73",  # bluish green
    "#CC79A7",  # reddish purple
    "#0072B2",  # blue
    "#D55E00",  # vermillion
    "#F0E442",  # yellow
    "#7F3C8D",  # purple (extension)
)

_GOLDEN_TRIES = 64  # golden-ratio hues tried after the palette before walking the colour cube
_CUBE = 1 << 24
_STRIDE = 0x9E3779  # odd, so coprime with 2**24: k * _STRIDE mod 2**24 visits every colour once


def _golden(k: int) -> str:
    h = (0.11 + 0.618033988749895 * k) % 1.0
    light = (0.45, 0.6, 0.35)[k % 3]
    r, g, b = colorsys.hls_to_rgb(h, light, 0.75)
    return "#{:02X}{:02X}{:02X}".format(*(round(v * 255) for v in (r, g, b)))


def default_color(index: int, used: Iterable[str] = ()) -> str:
    """The first palette colour not in ``used``; past the palette, golden-ratio hues; never loops.

    Parameters
    ----------
    index : int
        Position of the deformer (used once the palette is exhausted).
    used : iterable of str
        Colours already taken ("#rrggbb", any case).

    Returns
    -------
    str
        ``"#RRGGBB"``, not in ``used`` unless all 2**24 colours are.
    """
    taken = {c.upper() for c in used}
    for c in PALETTE:
        if c not in taken:
            return c
    for k in range(index, index + _GOLDEN_TRIES):
        c = _golden(k)
        if c not in taken:
            return c
    # 8-bit rounding makes golden hues repeat after ~2,760: walk the cube, each colour once.
    start = (index * 2654435761) % _CUBE
    for j in range(min(_CUBE, len(taken) + 1)):  # at most len(taken) of them can be taken
        v = (start + j * _STRIDE) % _CUBE
        c = f"#{v:06X}"
        if c not in taken:
            return c
    return PALETTE[index % len(PALETTE)]  # pragma: no cover - every one of 2**24 colours is taken


def parse_color(color: Any) -> str:
    """``"#RRGGBB"`` from ``"#rrggbb"``, ``"#rgb"`` or three floats in [0, 1].

    Raises
    ------
    RigError
        For anything else (named colours, wrong lengths, values outside [0, 1]).
    """
    if isinstance(color, str):
        s = color.strip()
        if s.startswith("#"):
            s = s[1:]
        if len(s) == 3:
            s = "".join(ch * 2 for ch in s)
        if len(s) != 6 or any(ch not in "0123456789abcdefABCDEF" for ch in s):
            raise RigError(f"colour {qclip(color, 40)} is not '#rrggbb'; pass e.g. '#E69F00' or (0.9, 0.6, 0.0)")
        return "#" + s.upper()
    try:
        rgb = np.asarray(color, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise RigError(f"colour {qclip(color, 40)} is neither '#rrggbb' nor three numbers in [0, 1]") from None
    if rgb.shape != (3,) or not np.all(np.isfinite(rgb)) or rgb.min() < 0 or rgb.max() > 1:
        raise RigError(f"colour {qclip(color, 40)} must be three numbers in [0, 1] (r, g, b) or '#rrggbb'")
    return "#{:02X}{:02X}{:02X}".format(*(round(float(v) * 255) for v in rgb))


def hex_to_rgb(color: Any) -> tuple[float, float, float]:
    """(r, g, b) floats in [0, 1] from a colour :func:`parse_color` accepts."""
    s = parse_color(color)[1:]
    return tuple(int(s[i : i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]
