"""The patent's weight correction: the arithmetic of offsets and overrides.

A deformer stores its corrections as two sorted ``(indices, values)`` pairs (:func:`correction_pairs`
parses and checks them); :func:`apply_corrections` adds the offsets, then lets the overrides replace,
and clamps to [0, 1]. The Rig's weight edits are built here: :func:`override_values` (``set_weights``:
values in the caller's index order), :func:`check_deltas` and :func:`shifted_corrections`
(``add_weights``: a change of the override where a vertex has one, else of its offset), and
:func:`laplacian_smooth` (``smooth_weights``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from ._checks import vertex_indices
from .errors import RegionError

__all__ = [
    "apply_corrections",
    "check_deltas",
    "check_strength",
    "correction_pairs",
    "laplacian_smooth",
    "override_values",
    "shifted_corrections",
    "without",
]


def correction_pairs(value: Any, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Corrections as sorted ``(indices, values)`` from a mapping, a pair of sequences, or None.

    Parameters
    ----------
    value : dict {vertex: value}, (indices, values) or None
        A single value is repeated for every index; for a repeated index the last value wins.
    what : str
        "offsets" or "overrides", for the messages.

    Returns
    -------
    indices : (m,) int64, sorted unique
    values : (m,) float64

    Raises
    ------
    RegionError
        Indices that are not non-negative integers, values that are not finite numbers, or
        counts that differ.
    """
    if value is None:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    if isinstance(value, dict):
        idx, vals = list(value.keys()), list(value.values())
    else:
        try:
            idx, vals = value
        except (TypeError, ValueError):
            raise RegionError(f"{what} must be a dict {{vertex: value}} or a pair (indices, values)") from None
    try:
        i = np.asarray(idx).ravel()
        v = np.asarray(vals, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise RegionError(f"{what} must be vertex indices and numbers, e.g. {{12: 0.5}} or ([12], [0.5])") from None
    if v.size == 1 and i.size > 1:
        v = np.full(i.size, float(v[0]))
    if i.size != v.size:
        raise RegionError(f"{what}: {i.size} indices but {v.size} values")
    if i.size and not np.issubdtype(i.dtype, np.integer):
        raise RegionError(f"{what} indices must be integers")
    if not np.isfinite(v).all():
        raise RegionError(f"{what} values must be finite numbers")
    i = vertex_indices(i, None, what, unique=False)  # the one check: negative, beyond int64, 0/1 masks
    # Keep the last value given for a repeated index.
    _, last = np.unique(i[::-1], return_index=True)
    keep = np.sort(len(i) - 1 - last)
    order = np.argsort(i[keep], kind="stable")
    return i[keep][order], v[keep][order]


def without(pairs: tuple[np.ndarray, np.ndarray], indices: Any) -> tuple[np.ndarray, np.ndarray]:
    """The corrections with those of ``indices`` removed (all of them when ``indices`` is None).

    Parameters
    ----------
    pairs : ((m,) int64, (m,) float64)
    indices : (k,) array_like of int, or None

    Returns
    -------
    ((j,) int64, (j,) float64)
    """
    if indices is None:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    keep = ~np.isin(pairs[0], np.asarray(indices, dtype=np.int64))
    return pairs[0][keep], pairs[1][keep]


def apply_corrections(
    out: np.ndarray,
    offsets: tuple[np.ndarray, np.ndarray],
    overrides: tuple[np.ndarray, np.ndarray],
    touched: tuple[np.ndarray, ...] | None = None,
) -> np.ndarray:
    """Add the offsets, then let the overrides replace, then clamp to [0, 1]; in place.

    Parameters
    ----------
    out : (n,) float64
        The weights after the warp and the limits; changed in place and returned.
    offsets, overrides : ((m,) int64, (m,) float64)
    touched : tuple of (k,) int64 arrays, optional
        The entries that may lie outside [0, 1] before the corrections (the caller wrote only
        these; every other entry is already in [0, 1]). Given, only they and the corrected
        entries are clamped, so the cost stays with them; default: all of ``out``.

    Returns
    -------
    (n,) float64
        ``out``.
    """
    oi, v = offsets
    if len(oi):
        out[oi] += v
    if touched is None:
        i, v = overrides
        if len(i):
            out[i] = v
        np.clip(out, 0.0, 1.0, out=out)
        return out
    for idx in (*touched, oi):
        out[idx] = np.clip(out[idx], 0.0, 1.0)
    i, v = overrides
    if len(i):
        out[i] = np.clip(v, 0.0, 1.0)
    return out


def override_values(indices: Any, idx: np.ndarray, values: Any) -> np.ndarray:
    """The values ``set_weights`` fixes at ``idx`` (the checked, sorted unique form of ``indices``).

    Parameters
    ----------
    indices : array_like
        What the caller gave: indices in its own order (repeats allowed: the last value wins)
        or a bool mask.
    idx : (k,) int64
        ``indices`` checked, sorted and deduplicated.
    values : float or array_like
        One number for all, or one per given index (or per ``idx`` entry).

    Returns
    -------
    (k,) float64
        In [0, 1], in the order of ``idx``.

    Raises
    ------
    RegionError
        A count that fits neither, or values outside [0, 1] or not finite.
    """
    raw = np.asarray(indices)
    vals = np.asarray(values, dtype=np.float64).reshape(-1)
    if vals.size == 1:
        vals = np.full(len(idx), float(vals[0]))
    elif raw.dtype != bool and vals.size == raw.size:
        # values follow the caller's index order; idx is sorted and deduplicated.
        order = raw.reshape(-1).astype(np.int64)
        _, last = np.unique(order[::-1], return_index=True)
        vals = vals[len(order) - 1 - last]
    elif vals.size != len(idx):
        raise RegionError(f"set_weights: {len(idx)} vertices but {vals.size} values")
    if not np.all(np.isfinite(vals)) or vals.min(initial=0.0) < 0 or vals.max(initial=0.0) > 1:
        raise RegionError("set_weights: values must be finite numbers in [0, 1]")
    return vals


def check_deltas(idx: np.ndarray, delta: Any) -> np.ndarray:
    """What ``add_weights`` adds at ``idx``: one number for all, or one per index.

    Parameters
    ----------
    idx : (k,) int64
    delta : float or (k,) array_like

    Returns
    -------
    (k,) float64

    Raises
    ------
    RegionError
        A count other than 1 or k, or values that are not finite.
    """
    dv = np.asarray(delta, dtype=np.float64).reshape(-1)
    if dv.size == 1:
        dv = np.full(len(idx), float(dv[0]))
    if dv.size != len(idx):
        raise RegionError(f"add_weights: {len(idx)} vertices but {dv.size} deltas")
    if not np.all(np.isfinite(dv)):
        raise RegionError("add_weights: deltas must be finite numbers")
    return dv


def check_strength(strength: float) -> float:
    """A smoothing strength as a float in [0, 1]; :class:`RegionError` otherwise."""
    s = float(strength)
    if not 0.0 <= s <= 1.0:
        raise RegionError(f"smooth strength must lie in [0, 1], got {strength}")
    return s


def laplacian_smooth(
    adjacency: sp.spmatrix, w: np.ndarray, idx: np.ndarray, strength: float, iterations: int
) -> np.ndarray:
    """Smooth the weights of ``idx`` towards their neighbours' mean, ``iterations`` times.

    Each iteration sets ``w[i] = (1 - strength) * w[i] + strength * mean(w[neighbours of i])`` for
    every ``i`` in ``idx`` (neighbours outside ``idx`` are read, not changed); a vertex with no
    neighbour keeps its weight.

    Parameters
    ----------
    adjacency : (n, n) sparse
        The mesh's adjacency pattern (nonzero where two vertices share an edge).
    w : (n,) float64
    idx : (k,) int64
    strength : float
        In [0, 1].
    iterations : int

    Returns
    -------
    (k,) float64
        The new weights of ``idx``, in their order (not clipped).
    """
    w = np.array(w, dtype=np.float64)
    sub = adjacency.tocsr()[idx]
    deg = np.asarray(sub.sum(axis=1)).reshape(-1).astype(np.float64)
    isolated = deg == 0
    deg[isolated] = 1.0
    for _ in range(int(iterations)):
        mean = (sub @ w) / deg
        new = (1.0 - strength) * w[idx] + strength * mean
        new[isolated] = w[idx][isolated]
        w[idx] = new
    return w[idx]


def shifted_corrections(
    offsets: tuple[np.ndarray, np.ndarray],
    overrides: tuple[np.ndarray, np.ndarray],
    idx: np.ndarray,
    delta: np.ndarray,
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Add ``delta`` to the weights of ``idx``: as a change of the override where a vertex has one,
    else as a change of its offset.

    Parameters
    ----------
    offsets, overrides : ((m,) int64 sorted, (m,) float64)
        The deformer's current corrections.
    idx : (k,) int64, sorted unique
    delta : (k,) float64

    Returns
    -------
    new_overrides, new_offsets : ((j,) int64, (j,) float64)
        The corrections to set (overrides clipped to [0, 1]; offsets are clamped when weights are
        computed).
    """
    oi, ov = overrides
    fi, fv = offsets
    has_ovr = np.isin(idx, oi)
    pos = np.searchsorted(oi, idx[has_ovr])
    new_overrides = (idx[has_ovr], np.clip(ov[pos] + delta[has_ovr], 0.0, 1.0))
    rest = ~has_ovr
    cur = np.zeros(int(rest.sum()))
    have = np.isin(idx[rest], fi)
    cur[have] = fv[np.searchsorted(fi, idx[rest][have])]
    return new_overrides, (idx[rest], cur + delta[rest])
