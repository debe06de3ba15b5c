"""Vertex colors for the display modes: regions, weights, blend.

Pure numpy: arrays of weights or masks in, ``(n, 3)`` float32 RGB in [0, 1] out. The palette is
chosen to read well under the viewport's lighting (colors are multiplied by the shading).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from falloff.engine.palette import hex_to_rgb as engine_hex_to_rgb

#: Color of vertices no deformer touches (a light clay gray).
UNAFFECTED_RGB = (0.80, 0.80, 0.78)
#: Region colors (the patent's display: focal in one color, falloff in another).
FOCAL_RGB = (0.86, 0.20, 0.16)
FALLOFF_RGB = (0.98, 0.72, 0.22)
#: Stand-ins the engine inferred for a region the user did not paint (DESIGN.md: missing regions).
FOCAL_INFERRED_RGB = (0.97, 0.58, 0.52)
UNAFFECTED_INFERRED_RGB = (0.62, 0.60, 0.52)
#: Vertices with a weight correction (an offset or override) in the weights display: a teal tint.
CORRECTED = (0.05, 0.62, 0.56)
#: The "weights" ramp ends (0 lightest, 1 darkest).
LIGHT = (0.96, 0.96, 0.95)
DARK = (0.08, 0.08, 0.10)


def hex_to_rgb(color: str | Sequence[float]) -> np.ndarray:
    """Parse ``"#rrggbb"`` / ``"#rgb"`` (or pass through an RGB triple in [0, 1]).

    Strings go through the engine's one colour parser (:func:`falloff.engine.palette.parse_color`).
    """
    if isinstance(color, str):
        return np.array(engine_hex_to_rgb(color))
    rgb = np.asarray(color, dtype=np.float64).reshape(3)
    return np.clip(rgb, 0.0, 1.0)


def rgb_to_hex(rgb: Sequence[float]) -> str:
    """``(r, g, b)`` in [0, 1] -> ``"#rrggbb"``."""
    r, g, b = (int(round(255 * float(np.clip(c, 0, 1)))) for c in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


def regions_colors(
    n: int,
    focal: np.ndarray,
    falloff: np.ndarray,
    *,
    inferred_focal: np.ndarray | None = None,
    inferred_unaffected: np.ndarray | None = None,
) -> np.ndarray:
    """Focal vertices in :data:`FOCAL_RGB`, falloff in :data:`FALLOFF_RGB`, the rest :data:`UNAFFECTED_RGB`.

    ``inferred_focal`` / ``inferred_unaffected`` (falloff vertices standing in for a region that
    was not painted) get :data:`FOCAL_INFERRED_RGB` / :data:`UNAFFECTED_INFERRED_RGB`.

    Returns
    -------
    (n, 3) float32
    """
    out = np.empty((n, 3), dtype=np.float32)
    out[:] = UNAFFECTED_RGB
    out[np.asarray(falloff, dtype=bool)] = FALLOFF_RGB
    if inferred_unaffected is not None:
        out[np.asarray(inferred_unaffected, dtype=bool)] = UNAFFECTED_INFERRED_RGB
    if inferred_focal is not None:
        out[np.asarray(inferred_focal, dtype=bool)] = FOCAL_INFERRED_RGB
    out[np.asarray(focal, dtype=bool)] = FOCAL_RGB
    return out


def weights_colors(w: np.ndarray, corrected: np.ndarray | None = None) -> np.ndarray:
    """Gray ramp: weight 0 lightest (:data:`LIGHT`), weight 1 darkest (:data:`DARK`).

    ``corrected`` ((n,) bool) marks vertices with a weight correction: their gray is mixed half
    with :data:`CORRECTED`, so the weight still reads and the corrected area stands out.

    Returns
    -------
    (n, 3) float32
    """
    w = np.clip(np.nan_to_num(np.asarray(w, dtype=np.float64), nan=0.0), 0.0, 1.0)[:, None]
    out = ((1.0 - w) * np.asarray(LIGHT) + w * np.asarray(DARK)).astype(np.float32)
    if corrected is not None:
        c = np.asarray(corrected, dtype=bool)
        out[c] = 0.5 * out[c] + 0.5 * np.asarray(CORRECTED, dtype=np.float32)
    return out


def blend_colors(
    weights: np.ndarray,
    colors: Sequence[str | Sequence[float]],
    *,
    gradations: bool = True,
    visible: Sequence[bool] | None = None,
    threshold: float = 1e-3,
) -> np.ndarray:
    """Every deformer in its own color, shaded by its weight, mixed where several overlap.

    Parameters
    ----------
    weights : (n, k) array
        Per-deformer weights (``rig.weights()``).
    colors : k colors
        Deformer colors (hex strings or RGB triples).
    gradations : bool
        True: each deformer's color fades into :data:`UNAFFECTED_RGB` with its weight and overlapping
        deformers mix in proportion to their weights. False: every vertex a deformer touches
        (weight > ``threshold``) gets its full color, overlaps get the plain average, so the
        extent of each influence and where influences overlap read at a glance.
    visible : k bools, optional
        Hidden deformers (False) are left out.
    """
    w = np.clip(np.nan_to_num(np.asarray(weights, dtype=np.float64), nan=0.0), 0.0, 1.0)
    if w.ndim == 1:
        w = w[:, None]
    n, k = w.shape
    base = np.asarray(UNAFFECTED_RGB, dtype=np.float64)
    out = np.empty((n, 3), dtype=np.float64)
    out[:] = base
    if k == 0:
        return out.astype(np.float32)
    rgb = np.array([hex_to_rgb(c) for c in colors], dtype=np.float64).reshape(k, 3)
    if visible is not None:
        w = w * np.asarray(visible, dtype=bool)[None, :]
    if not gradations:
        w = (w > threshold).astype(np.float64)
        total = w.sum(axis=1)
        touched = total > 0
        out[touched] = (w[touched] @ rgb) / total[touched, None]
        return out.astype(np.float32)
    total = w.sum(axis=1)
    # mix: the colors in proportion to their weights, then fade to the base by the total influence
    with np.errstate(invalid="ignore", divide="ignore"):
        mix = np.where(total[:, None] > 0, (w @ rgb) / np.maximum(total, 1e-12)[:, None], base)
    amount = np.clip(total, 0.0, 1.0)[:, None]
    out = (1.0 - amount) * base + amount * mix
    return out.astype(np.float32)


def _swatch(color: str | Sequence[float], label: str) -> str:
    c = color if isinstance(color, str) else rgb_to_hex(color)
    return (
        f"<span style='display:inline-block;width:11px;height:11px;background:{c};border:1px solid #8888;"
        f"vertical-align:middle;margin:0 3px 0 8px'></span>{label}"
    )


def legend_html(display: str, names: Sequence[str] = (), colors: Sequence[str] = (), hidden=()) -> str:
    """A one-line HTML legend for a display mode."""
    if display == "regions":
        return "".join(
            [
                _swatch(FOCAL_RGB, "focal"),
                _swatch(FALLOFF_RGB, "falloff"),
                _swatch(UNAFFECTED_RGB, "unaffected"),
                _swatch(FOCAL_INFERRED_RGB, "inferred focal"),
                _swatch(UNAFFECTED_INFERRED_RGB, "inferred edge"),
            ]
        )
    if display == "weights":
        a, b = rgb_to_hex(LIGHT), rgb_to_hex(DARK)
        return (
            "<span style='margin-left:8px'>weight 0</span><span style='display:inline-block;width:120px;"
            f"height:10px;margin:0 6px;vertical-align:middle;border:1px solid #8888;"
            f"background:linear-gradient(to right,{a},{b})'></span>1" + _swatch(CORRECTED, "corrected")
        )
    hidden = list(hidden) or [False] * len(names)
    return "".join(_swatch(c, n) for n, c, h in zip(names, colors, hidden, strict=False) if not h)
