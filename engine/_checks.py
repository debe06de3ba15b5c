"""The one validation of vertex selections: index lists and boolean masks.

Every function that takes vertices (regions, selections, corrections, distance sources) goes
through :func:`vertex_indices`, so the rules are the same everywhere:

- a ``bool`` array is a mask: one entry per vertex, one-dimensional;
- anything else is a list of vertex indices: integers (integral floats are accepted), checked
  against ``0 .. n-1`` *before* any conversion, so ``uint64`` 2**64-1 is out of range instead of
  wrapping to -1 (the last vertex);
- a numeric array of three or more entries that are all 0 or 1 is refused: it is a mask in the
  wrong dtype (``mask.astype(float)``), and reading it as indices would select vertices {0, 1}.
  An index list that really is ``[0, 1, 1, 0, ...]`` is written ``[0, 1]``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import RegionError

__all__ = ["as_indices", "as_mask", "vertex_indices"]

_INT64_MAX = np.iinfo(np.int64).max


def _array(selection: Any, what: str) -> np.ndarray:
    if isinstance(selection, range | set | frozenset):
        try:
            selection = sorted(selection)
        except TypeError:
            raise RegionError(f"{what} must be vertex indices (integers) or a bool mask") from None
    try:
        return np.asarray(selection)
    except (TypeError, ValueError):  # ragged nesting
        raise RegionError(f"{what} must be a flat list of vertex indices or a bool mask") from None


def vertex_indices(selection: Any, n: int | None, what: str = "region", *, unique: bool = True) -> np.ndarray:
    """int64 vertex indices from ``None``, indices, a range or a bool mask.

    Parameters
    ----------
    selection : None, array_like of int, range, set, or (n,) bool
    n : int or None
        Number of vertices; None checks only that indices are non-negative integers (a mask's
        length is then not checked: see :meth:`Deformer.check`).
    what : str
        Named in the messages ("focal", "selection", ...).
    unique : bool
        Sorted and deduplicated (True), or in the caller's order (False).

    Returns
    -------
    (k,) int64

    Raises
    ------
    RegionError
        Indices out of range, non-integers, a mask of the wrong length or shape, or a 0/1 mask
        given as numbers.
    """
    if selection is None:
        return np.zeros(0, dtype=np.int64)
    arr = _array(selection, what)
    if arr.dtype == bool:
        if arr.ndim != 1:
            raise RegionError(f"{what} mask must be one-dimensional, got shape {arr.shape}")
        if n is not None and len(arr) != n:
            raise RegionError(
                f"{what} mask has {arr.size} entries but the mesh has {n} vertices; "
                "pass a mask per vertex or a list of vertex indices"
            )
        return np.flatnonzero(arr).astype(np.int64)
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    arr = arr.ravel()
    kind = arr.dtype.kind
    if kind not in "iuf":
        raise RegionError(f"{what} must be vertex indices (integers) or a bool mask, got {arr.dtype}")
    if kind == "f" and (not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr))):
        raise RegionError(f"{what} must be vertex indices (integers) or a bool mask, got {arr.dtype}")
    if arr.size >= 3 and np.all((arr == 0) | (arr == 1)):
        raise RegionError(
            f"{what} holds only 0s and 1s ({arr.size} of them, {arr.dtype}): that is a mask given as numbers; "
            f"pass it as bool (mask.astype(bool)) or as indices (np.flatnonzero(mask))"
        )
    lo, hi = arr.min(), arr.max()  # compared in the array's own dtype: nothing wraps
    if lo < 0:
        raise RegionError(f"{what} index {int(lo)} is negative; vertex indices start at 0")
    if hi > _INT64_MAX or (n is not None and hi >= n):
        limit = f"the mesh has vertices 0..{n - 1}" if n is not None else "indices are 64-bit"
        raise RegionError(f"{what} index {int(hi)} is out of range: {limit}")
    out = arr.astype(np.int64)
    if not unique or out.size < 2 or (out[1:] > out[:-1]).all():
        return out  # already sorted unique (a region handed on): no hashing and sorting again
    return np.unique(out)


def as_indices(selection: Any, n: int, what: str = "region") -> np.ndarray:
    """Sorted unique (k,) int64 indices in ``0..n-1`` (see :func:`vertex_indices`)."""
    return vertex_indices(selection, n, what)


def as_mask(selection: Any, n: int, what: str = "region") -> np.ndarray:
    """(n,) bool mask from indices or a mask (validated like :func:`vertex_indices`)."""
    m = np.zeros(n, dtype=bool)
    m[vertex_indices(selection, n, what)] = True
    return m
