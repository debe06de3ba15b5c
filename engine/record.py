"""Plain records of a rig: what a file reader produces and a writer consumes.

Readers and writers (the project file, bake staging, transfer) work on these records and never
import :class:`~falloff.engine.rig.Rig`; ``Rig.from_record`` is the one constructor that turns a
record into a rig, and ``Rig.to_record`` the one way back. So files never call back into the rig,
and the rig's undo history, observers and caches stay the rig's own business.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .deformer import Deformer
from .model import Model

__all__ = ["DeformerRecord", "RigRecord"]


@dataclass(frozen=True)
class DeformerRecord:
    """One deformer of a rig with its rig-level flags and, optionally, its computed weights.

    Attributes
    ----------
    deformer : Deformer
        The description (regions, settings, corrections, control).
    color : str or None
        Its display colour (``#rrggbb``); None picks the rig's next palette colour.
    hidden, locked : bool
        Hidden from the display; locked against edits and normalization.
    weights : (n_points,) float64 or None
        Weights computed for it (a project file's cache), used only while ``fingerprint`` matches.
    fingerprint : str or None
        ``deformer.fingerprint()`` when ``weights`` were computed; None when they are absent or
        cannot be trusted (a failed checksum).
    """

    deformer: Deformer
    color: str | None = None
    hidden: bool = False
    locked: bool = False
    weights: np.ndarray | None = None
    fingerprint: str | None = None

    def trusted_weights(self, n: int) -> np.ndarray | None:
        """The stored weights, (n,) float64, when they still describe the deformer, else None.

        They must come with a fingerprint equal to the deformer's current one, have ``n`` entries,
        and be finite within [0, 1]; anything else is recomputed by whoever reads the record.
        """
        w = self.weights
        if w is None or self.fingerprint is None or np.shape(w) != (n,):
            return None
        if self.deformer.fingerprint() != self.fingerprint:
            return None
        if not (np.all(np.isfinite(w)) and w.min(initial=0) >= 0 and w.max(initial=0) <= 1):
            return None
        return w


@dataclass(frozen=True)
class RigRecord:
    """A whole rig as plain data.

    Attributes
    ----------
    model : Mesh or NurbsSurface or SplineCurve
        What the weights live on (for a parametric model, on its control points).
    blend : str
        The blend mode (:data:`falloff.engine.blend.BLEND_MODES`).
    deformers : tuple of DeformerRecord
        In the rig's order.
    blended : (n_points, n_deformers) float64 or None
        The blended weights, when the writer needs them (the project file stores them for readers
        without a Rig, :func:`falloff.engine.store.read_blended`).
    """

    model: Model
    blend: str = "normalize"
    deformers: tuple[DeformerRecord, ...] = field(default_factory=tuple)
    blended: np.ndarray | None = None
