"""Blending several deformers' weights, as the patent describes it.

Modes, on an (n_vertices, n_deformers) weight matrix:

``"normalize"``
    Displacing deformations: wherever any weight of a vertex is above 0, its weights are scaled
    to sum to 1.
``"anchor"``
    Local deformations: where a vertex's weights sum to less than 1 they are kept, and the
    remainder pins the point to its rest position (:func:`rest_weight`); where they sum to more
    than 1 they are normalized.
``"none"``
    The raw weights.

Locked deformers (Maya's and Blender's "lock weights") keep their columns exactly; the
unlocked ones share the remainder ``1 - sum(locked)`` (never below 0) in proportion to their
raw weights. A vertex whose unlocked weights are all 0 keeps them at 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import BlendError, qclip

__all__ = ["BLEND_MODES", "BlendError", "blend", "check_blend_mode", "rest_weight"]

BLEND_MODES = ("normalize", "anchor", "none")


def check_blend_mode(mode: Any) -> str:
    """The one check of a blend mode name: ``mode`` itself when it is one of :data:`BLEND_MODES`.

    Raises
    ------
    BlendError
        Naming the modes to choose from.
    """
    if not isinstance(mode, str) or mode not in BLEND_MODES:
        raise BlendError(f"unknown blend mode {qclip(mode, 80)}; use one of {', '.join(map(repr, BLEND_MODES))}")
    return mode


def _locked_mask(locked: Any, k: int) -> np.ndarray:
    if locked is None:
        return np.zeros(k, dtype=bool)
    arr = np.asarray(locked)
    if arr.dtype == bool:
        if arr.shape != (k,):
            raise BlendError(f"locked mask must have length {k} (one per deformer), got {arr.shape}")
        return arr.copy()
    if arr.size and arr.dtype.kind not in "iu":
        raise BlendError(f"locked must be a bool mask or column indices, got dtype {arr.dtype}")
    if arr.size and (arr.min() < -k or arr.max() >= k):  # in the array's own dtype: uint64 never wraps
        raise BlendError(f"locked column index out of range for {k} deformers: {arr.reshape(-1)[:20].tolist()}")
    idx = arr.astype(np.int64).reshape(-1)
    mask = np.zeros(k, dtype=bool)
    mask[idx] = True
    return mask


def blend(weights: Any, mode: str = "normalize", *, locked: Any = None) -> np.ndarray:
    """Blend an (n, k) weight matrix.

    Parameters
    ----------
    weights : (n, k) array_like of float
        One column per deformer, values in [0, 1] (larger values are allowed; they are blended the
        same way).
    mode : {"normalize", "anchor", "none"}
        See the module docstring.
    locked : (k,) bool mask or sequence of column indices, optional
        Columns kept exactly as they are.

    Returns
    -------
    (n, k) float64
        A new array; ``weights`` is not modified.

    Raises
    ------
    BlendError
        Unknown mode, a matrix that is not 2-D, NaN weights, or a bad ``locked``.
    """
    check_blend_mode(mode)
    w = np.array(weights, dtype=np.float64, copy=True)
    if w.ndim != 2:
        raise BlendError(f"weights must be an (n_vertices, n_deformers) matrix, got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise BlendError("weights contain NaN or infinite values; recompute or fix them first")
    if np.any(w < 0.0):
        raise BlendError("weights must not be negative")
    lock = _locked_mask(locked, w.shape[1])
    if mode == "none" or w.shape[1] == 0:
        return w
    free = ~lock
    locked_sum = w[:, lock].sum(axis=1)
    free_sum = w[:, free].sum(axis=1)
    budget = np.maximum(1.0 - locked_sum, 0.0)
    if mode == "normalize":
        rows = free_sum > 0.0
    else:  # anchor: only where the total exceeds 1
        rows = (free_sum > 0.0) & (locked_sum + free_sum > 1.0)
    if np.any(rows):
        sub = w[rows]
        # Divide first: a tiny (subnormal) sum would overflow budget / sum.
        sub[:, free] = sub[:, free] / free_sum[rows, None] * budget[rows, None]
        w[rows] = sub
    return w


def rest_weight(weights: Any) -> np.ndarray:
    """Return the weight that pins each vertex to its rest position: ``clip(1 - row sum, 0, 1)``."""
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 2:
        raise BlendError(f"weights must be an (n_vertices, n_deformers) matrix, got shape {w.shape}")
    return np.clip(1.0 - w.sum(axis=1), 0.0, 1.0)
