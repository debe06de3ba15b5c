"""The Rig's undoable edits of its deformers' inputs and of their explicit weights (a mixin of the Rig).

Every method checks its input, refuses a locked deformer, and makes its change inside one
``transaction`` (one undo step). The work is done where it belongs: region painting in
:mod:`falloff.engine.regions`, the correction arithmetic in :mod:`falloff.engine.corrections`,
mirroring in :mod:`falloff.engine.symmetry`; the Rig (:mod:`falloff.engine.rig`) inherits these
methods so that ``rig.set_weights`` and the rest are called where users look for them.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any

import numpy as np

from .controls import Control, control_from_dict
from .corrections import check_deltas, check_strength, laplacian_smooth, override_values, shifted_corrections
from .deformer import Deformer
from .errors import RigError
from .regions import as_indices, paint
from .symmetry import Mirror, mirror_map, mirrored_name
from .symmetry import mirror_deformer as _mirror_deformer
from .warp import Warp

__all__ = ["RigEdits"]

_KEEP: Any = object()


class RigEdits:
    """Edits of the deformers' regions, settings, control and explicit weights, each one undo step.

    A mixin: the Rig provides ``_entry``, ``transaction``, ``mesh``, ``names``, ``add``,
    ``_weights_of`` and ``_mirrors``.
    """

    # ------------------------------------------------------------------ deformer inputs
    def _editable(self, key: str | int | Deformer, what: str) -> Deformer:
        e = self._entry(key)
        if e.locked:
            raise RigError(
                f"deformer {e.deformer.name!r} is locked, so its {what} cannot change; "
                f"unlock it first (rig.set_locked({e.deformer.name!r}, False))"
            )
        return e.deformer

    def set_regions(self, key: str | int | Deformer, focal: Any = _KEEP, falloff: Any = _KEEP) -> None:
        """Replace a deformer's focal and/or falloff region (indices, bool mask or None)."""
        d = self._editable(key, "regions")
        with self.transaction(f"regions {d.name}"):
            if focal is not _KEEP:
                d.focal = self._check_selection(focal, "focal")
            if falloff is not _KEEP:
                d.falloff = self._check_selection(falloff, "falloff")

    def _check_selection(self, sel: Any, what: str) -> np.ndarray:
        return as_indices(sel, self.mesh.n_vertices, what)

    def paint_region(self, key: str | int | Deformer, indices: Any, region: str) -> None:
        """Assign vertices to ``region``: "focal", "falloff" or "unaffected" (removed from both)."""
        d = self._editable(key, "regions")
        focal, falloff = paint(d.focal, d.falloff, self._check_selection(indices, "painted"), region)
        with self.transaction(f"paint {region} {d.name}"):
            d.focal = focal
            d.falloff = falloff

    def set_metric(self, key: str | int | Deformer, metric: str) -> None:
        """Set the distance metric ("space", "edges", "surface" or "exact")."""
        d = self._editable(key, "metric")
        with self.transaction(f"metric {d.name}"):
            d.metric = metric

    def set_warp(self, key: str | int | Deformer, warp: Warp | dict) -> None:
        """Set the warp curve (a Warp, or its ``to_dict()``)."""
        d = self._editable(key, "warp")
        w = warp if isinstance(warp, Warp) else Warp.from_dict(warp)
        with self.transaction(f"warp {d.name}"):
            d.warp = w

    def set_limits(
        self, key: str | int | Deformer, max_weight: float | None = None, min_weight: float | None = None
    ) -> None:
        """Set the weight limits (claims 5 and 6); None keeps a limit as it is."""
        d = self._editable(key, "limits")
        hi = d.max_weight if max_weight is None else max_weight
        lo = d.min_weight if min_weight is None else min_weight
        with self.transaction(f"limits {d.name}"):
            d.set_limits(hi, lo)

    def set_position(self, key: str | int | Deformer, position: Any) -> None:
        """Set the explicit control position (None: use the control's)."""
        d = self._editable(key, "position")
        with self.transaction(f"position {d.name}"):
            d.position = position

    def set_control(self, key: str | int | Deformer, control: Control | dict | None) -> None:
        """Give a deformer a control (a Control, its ``to_dict()``, or None)."""
        e = self._entry(key)
        ctl = control_from_dict(control) if isinstance(control, dict) else control
        if ctl is not None and not (hasattr(ctl, "deform") and hasattr(ctl, "position")):
            raise RigError("a control needs .deform(points) and .position; use falloff.engine.controls")
        with self.transaction(f"control {e.deformer.name}"):
            e.deformer.control = ctl

    @contextmanager
    def edit_control(self, key: str | int | Deformer):
        """Yield a deformer's control to change in place, as one undo step.

        Examples
        --------
        >>> with rig.edit_control("jaw") as joint:
        ...     joint.rotate(15, (1, 0, 0))
        """
        e = self._entry(key)
        if e.deformer.control is None:
            raise RigError(f"deformer {e.deformer.name!r} has no control; give it one with rig.set_control()")
        with self.transaction(f"move {e.deformer.name}"):
            yield e.deformer.control

    def mirror(self, axis: str = "x", tolerance: float | None = None) -> Mirror:
        """The mesh's mirror correspondence across its centre plane (cached per axis and tolerance)."""
        key = (axis, tolerance)
        m = self._mirrors.get(key)
        if m is None:
            m = self._mirrors[key] = mirror_map(self.mesh, axis, tolerance)
        return m

    def mirror_deformer(
        self,
        key: str | int | Deformer,
        new_name: str | None = None,
        axis: str = "x",
        *,
        tolerance: float | None = None,
    ) -> str:
        """Copy a deformer to the other side of the mesh, as one undo step; returns the copy's name.

        Regions and corrections go to the mirror vertices (closest point within ``tolerance``,
        :func:`falloff.engine.symmetry.mirror_map`); warp, limits and metric are copied; the control
        is mirrored (a joint's pivot and rotation reflected). ``new_name`` defaults to the name
        with left and right (``_L`` / ``_R``, ``l_`` / ``r_``) swapped, else ``NAME_mirror``.
        Raises :class:`SymmetryError` where the mesh is not symmetric under the deformer's regions.
        """
        e = self._entry(key)
        name = new_name or mirrored_name(e.deformer.name, self.names)
        copy = _mirror_deformer(e.deformer, self.mirror(axis, tolerance), name)
        with self.transaction(f"mirror {e.deformer.name}"):
            self.add(copy)
        return name

    # ------------------------------------------------------------------ explicit weight edits
    def deformer_weights(self, key: str | int | Deformer) -> np.ndarray:
        """One deformer's own weights (with its edits, before blending), (n,) float64."""
        return self._weights_of(self._entry(key).deformer).copy()

    def _edit_indices(self, indices: Any) -> np.ndarray:
        return as_indices(indices, self.mesh.n_vertices, "edited vertices")

    def set_weights(self, key: str | int | Deformer, indices: Any, values: Any) -> None:
        """Fix the weights of ``indices`` to ``values`` (a number or one per index), in [0, 1]."""
        d = self._editable(key, "weights")
        idx = self._edit_indices(indices)
        vals = override_values(indices, idx, values)
        with self.transaction(f"set weights {d.name}"):
            if len(idx):
                d.clear_offsets(idx)
                d.set_overrides(idx, vals)

    def add_weights(self, key: str | int | Deformer, indices: Any, delta: float | Any) -> None:
        """Add ``delta`` (a number or one per index) to the weights of ``indices``.

        Stored as offsets (kept when the regions change), or as a change of the override where a
        vertex has one; the result is clamped to [0, 1] when weights are computed.
        """
        d = self._editable(key, "weights")
        idx = self._edit_indices(indices)
        dv = check_deltas(idx, delta)
        if not len(idx):
            return
        overrides, offsets = shifted_corrections(d.offsets, d.overrides, idx, dv)
        with self.transaction(f"add weights {d.name}"):
            if len(overrides[0]):
                d.set_overrides(*overrides)
            if len(offsets[0]):
                d.set_offsets(*offsets)

    def smooth_weights(
        self, key: str | int | Deformer, indices: Any, strength: float = 0.5, iterations: int = 1
    ) -> None:
        """Smooth the weights of a vertex set towards their neighbours' average (Laplacian smoothing).

        Each iteration sets ``w[i] = (1 - strength) * w[i] + strength * mean(w[neighbours of i])``
        for every ``i`` in the set (neighbours outside the set are read, not changed). The result
        is stored as overrides of those vertices.
        """
        d = self._editable(key, "weights")
        idx = self._edit_indices(indices)
        s = check_strength(strength)
        if int(iterations) < 1 or not len(idx):
            return
        new = laplacian_smooth(self.mesh.adjacency, self._weights_of(d), idx, s, int(iterations))
        with self.transaction(f"smooth weights {d.name}"):
            d.clear_offsets(idx)
            d.set_overrides(idx, np.clip(new, 0.0, 1.0))

    def clear_edits(self, key: str | int | Deformer, indices: Any = None) -> None:
        """Remove explicit weight edits (all, or those of ``indices``)."""
        d = self._editable(key, "weights")
        idx = None if indices is None else self._edit_indices(indices)
        with self.transaction(f"clear edits {d.name}"):
            d.clear_offsets(idx)
            d.clear_overrides(idx)
