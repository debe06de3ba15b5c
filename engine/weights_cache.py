"""The rig's weights cache: each deformer's computed weights, reused while its inputs are unchanged.

:class:`WeightsCache` keeps, per deformer, the weight vectors of its last ``cache_size`` states
(keyed by ``Deformer.fingerprint()``) plus the states where the last ``keep_size`` undo steps
began, so Undo and Redo recompute nothing and a long stroke's dabs do not push those out. The Rig
delegates every weight lookup to it (:meth:`WeightsCache.weights_of`).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable
from typing import Any

import numpy as np

from .deformer import Deformer
from .errors import RigError

__all__ = ["WeightsCache"]


class WeightsCache:
    """Computed weights per deformer, reused while the deformer's inputs are unchanged.

    Parameters
    ----------
    cache_size : int
        Weight vectors kept per deformer (its most recent states).
    keep_size : int
        States kept per deformer where undo steps began (see :meth:`keep`).

    Attributes
    ----------
    stats : dict
        ``{"computed": int, "reused": int}``: how many lookups computed or reused weights.
    """

    def __init__(self, cache_size: int = 4, keep_size: int = 8) -> None:
        # Keyed by id(deformer) with the deformer held, so an id cannot be reused while its entry lives.
        self._cache: dict[int, tuple[Deformer, OrderedDict[str, np.ndarray]]] = {}
        self._seen: dict[int, tuple[int, str]] = {}  # last (revision, fingerprint) looked up
        self._kept: dict[int, tuple[Deformer, OrderedDict[str, np.ndarray]]] = {}
        self.stats = {"computed": 0, "reused": 0}
        self.cache_size = int(cache_size)
        self.keep_size = int(keep_size)

    def _lru(self, d: Deformer) -> OrderedDict[str, np.ndarray]:
        entry = self._cache.get(id(d))
        if entry is None or entry[0] is not d:
            entry = (d, OrderedDict())
            self._cache[id(d)] = entry
            self._seen.pop(id(d), None)
        return entry[1]

    def keep(self, d: Deformer) -> None:
        """Move ``d``'s current weights (if cached) to the undo-step cache, which keeps step boundaries.

        The plain cache holds the last few states, which a long stroke's dabs push out; this one
        holds the states where undo steps begin (``keep_size`` of them), so Undo and Redo find them.
        """
        seen = self._seen.get(id(d))
        lru = self._lru(d)
        if seen is None or seen[0] != d.revision or seen[1] not in lru:
            return
        kept = self._kept.setdefault(id(d), (d, OrderedDict()))
        if kept[0] is not d:
            kept = self._kept[id(d)] = (d, OrderedDict())
        kept[1][seen[1]] = lru[seen[1]]
        kept[1].move_to_end(seen[1])
        while len(kept[1]) > self.keep_size:
            kept[1].popitem(last=False)

    def weights_of(self, d: Deformer, mesh: Any) -> np.ndarray:
        """``d``'s weights on ``mesh``, (n,) float64, read-only: cached, or computed and cached.

        A lookup with the deformer's revision unchanged costs a dict access; otherwise its
        fingerprint is hashed and looked up among the recent and the kept states.
        """
        key = id(d)
        lru = self._lru(d)
        seen = self._seen.get(key)
        if seen is not None and seen[0] == d.revision and seen[1] in lru:
            self.stats["reused"] += 1
            lru.move_to_end(seen[1])
            return lru[seen[1]]
        fp = d.fingerprint()
        self._seen[key] = (d.revision, fp)
        kept = self._kept.get(key)
        if fp not in lru and kept is not None and kept[0] is d and fp in kept[1]:
            lru[fp] = kept[1][fp]
            while len(lru) > self.cache_size:
                lru.popitem(last=False)
        if fp in lru:
            self.stats["reused"] += 1
            lru.move_to_end(fp)
            return lru[fp]
        w = np.asarray(d.weights(mesh), dtype=np.float64)
        if w.base is not None or not w.flags.writeable:
            w = w.copy()  # Deformer.weights gives a fresh array: no O(n) copy unless it is a view
        w.setflags(write=False)
        self.stats["computed"] += 1
        lru[fp] = w
        while len(lru) > self.cache_size:
            lru.popitem(last=False)
        return w

    def install(self, d: Deformer, weights: Any, n: int, fingerprint: str | None = None) -> None:
        """Install weights computed elsewhere for ``d``, used while its fingerprint equals ``fingerprint``.

        Parameters
        ----------
        d : Deformer
        weights : (n,) array_like
        n : int
            The number of points the rig weighs.
        fingerprint : str, optional
            Default: ``d.fingerprint()`` now.

        Raises
        ------
        RigError
            When ``weights`` does not have shape (n,).
        """
        w = np.array(weights, dtype=np.float64)
        if w.shape != (n,):
            raise RigError(f"weights for {d.name!r} must have shape ({n},), got {w.shape}")
        w.setflags(write=False)
        self._lru(d)[d.fingerprint() if fingerprint is None else fingerprint] = w

    def prune(self, live: Iterable[int]) -> None:
        """Forget the deformers whose ``id`` is not in ``live`` (those of the rig and of its undo steps)."""
        live = set(live)
        for k in list(self._cache):
            if k not in live:
                del self._cache[k]
                self._seen.pop(k, None)
        for k in list(self._kept):
            if k not in live:
                del self._kept[k]
