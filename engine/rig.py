"""The Rig: a mesh and its deformers, blended, with display state, undo/redo and change events.

DESIGN.md: "The Rig is the model; the widget is a view and a controller of it." Everything the
widget can do goes through a Rig method, so it can be undone, redone and observed:

- structure: :meth:`Rig.add`, :meth:`Rig.remove`, :meth:`Rig.rename`, :meth:`Rig.reorder`, :meth:`Rig.move`;
- display: :meth:`Rig.set_color`, :meth:`Rig.set_hidden`, :meth:`Rig.set_locked`; the blend mode;
- the deformers' inputs: :meth:`Rig.set_regions`, :meth:`Rig.paint_region`, :meth:`Rig.set_metric`,
  :meth:`Rig.set_warp`, :meth:`Rig.set_limits`, :meth:`Rig.set_position`, :meth:`Rig.set_control`;
- explicit weight edits layered on the computed weights: :meth:`Rig.set_weights`,
  :meth:`Rig.add_weights`, :meth:`Rig.smooth_weights`, :meth:`Rig.clear_edits`. They are stored
  as the deformer's corrections (the patent's weight correction: overrides and offsets), so they
  are saved with it and survive region edits;
- :meth:`Rig.transaction` groups several edits (a brush stroke) into one undo step; any change
  made inside it, even straight on a deformer or its control, is captured.

``rig.weights()`` recomputes only the deformers whose inputs changed (by their ``revision`` and
``fingerprint()``), and keeps a few recent results per deformer so undo is instant.

Hidden is display state only: a hidden deformer still weighs and deforms. Locked deformers keep
their weights when the others are normalized, and the Rig refuses edits that would change a
locked deformer's weights (unlock it first), as Maya and Blender do.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import export
from .blend import blend as blend_weights
from .blend import check_blend_mode
from .controls import Control, control_from_dict
from .corrections import check_deltas, check_strength, laplacian_smooth, override_values, shifted_corrections
from .cvnet import points_of
from .deformer import Deformer
from .errors import FalloffError, ProjectFileError, RegionError, RigError, UnknownDeformerError, qclip
from .export import write_gltf
from .history import History, RigChange
from .io.html import write_html
from .io.project import read_record, write_record
from .io.usd import write_usda
from .mesh import Mesh
from .model import Model, coerce_model, is_parametric
from .palette import PALETTE, default_color, hex_to_rgb, parse_color
from .record import DeformerRecord, RigRecord
from .regions import as_indices
from .symmetry import Mirror, mirror_map, mirrored_name
from .symmetry import mirror_deformer as _mirror_deformer
from .warp import Warp
from .weights_cache import WeightsCache

__all__ = ["PALETTE", "Rig", "RigChange", "RigError", "UnknownDeformerError", "default_color"]


_KEEP: Any = object()


@dataclass
class _Entry:
    deformer: Deformer
    color: str
    hidden: bool = False
    locked: bool = False

    def frozen(self) -> tuple:
        return (self.deformer, self.deformer.name, self.color, self.hidden, self.locked)


class Rig(History):
    """A mesh, its deformers, how they blend and how they are shown.

    Parameters
    ----------
    mesh : Mesh, trimesh.Trimesh or path
        The mesh every deformer weighs.
    deformers : iterable of Deformer
        Added in order, with default colours.
    blend : {"normalize", "anchor", "none"}
        See :mod:`falloff.engine.blend`.
    max_undo : int
        Undo steps kept.

    Examples
    --------
    >>> rig = Rig(mesh, [Deformer("brow", focal=[0], falloff=range(1, 50))])
    >>> rig.set_regions("brow", focal=[0, 1])
    >>> rig.undo()
    >>> W = rig.weights()          # (n_vertices, n_deformers)
    """

    def __init__(
        self,
        mesh: Any,
        deformers: Iterable[Deformer] = (),
        blend: str = "normalize",
        *,
        max_undo: int = 200,
    ) -> None:
        #: What the rig holds: a Mesh, or a NurbsSurface / SplineCurve (docs/PARAMETRIC.md).
        self.model: Model = self._as_model(mesh)
        #: The points the weights live on: the mesh, or the parametric model's control net.
        self.mesh = points_of(self.model)
        self._blend = check_blend_mode(blend)
        self._entries: list[_Entry] = []
        self._init_history(max_undo)
        self._restoring = False
        #: Each deformer's computed weights (weights.py): recent states and undo-step boundaries.
        self._weights = WeightsCache(cache_size=4, keep_size=8)
        self._mirrors: dict[tuple, Mirror] = {}
        with self._paused_history(), self.transaction("init"):  # one capture, not one per add
            for d in deformers:
                self.add(d)

    @staticmethod
    def _as_model(model: Any) -> Model:
        found = coerce_model(model)
        if found is not None:
            return found
        raise RigError(
            "a Rig needs a Mesh, a NurbsSurface or a SplineCurve (or a trimesh, a mesh file or a .3dm path), "
            f"got {type(model).__name__}"
        )

    @property
    def is_parametric(self) -> bool:
        """True when the rig holds a NURBS surface or spline curve (its points are control points)."""
        return is_parametric(self.model)

    def deformed_model(self, weights: Any = None) -> Model:
        """The model posed: a Mesh with the deformed vertices, or a NurbsSurface / SplineCurve with
        the deformed control points (same degree, knots and rational weights). See :meth:`deform`."""
        moved = self.deform(weights)
        if is_parametric(self.model):
            return self.model.with_points(moved)
        return Mesh(moved, self.model.faces, name=self.model.name)

    # ------------------------------------------------------------------ lookup
    def __len__(self) -> int:
        return len(self._entries)

    def __iter__(self) -> Iterator[Deformer]:
        return iter([e.deformer for e in self._entries])

    def __contains__(self, name: object) -> bool:
        if isinstance(name, Deformer):
            return any(e.deformer is name for e in self._entries)
        return any(e.deformer.name == name for e in self._entries)

    def __getitem__(self, key: str | int) -> Deformer:
        return self._entry(key).deformer

    def __repr__(self) -> str:
        return f"Rig({self.mesh.name!r}, {len(self)} deformers {self.names}, blend={self._blend!r})"

    @property
    def names(self) -> list[str]:
        """Deformer names, in order."""
        return [e.deformer.name for e in self._entries]

    @property
    def deformers(self) -> tuple[Deformer, ...]:
        """The deformers, in order."""
        return tuple(e.deformer for e in self._entries)

    def index(self, key: str | int | Deformer) -> int:
        """Position of a deformer given by name, index or object."""
        if isinstance(key, Deformer):
            for i, e in enumerate(self._entries):
                if e.deformer is key:
                    return i
            raise UnknownDeformerError(f"deformer {key.name!r} is not in this rig; add it with rig.add()")
        if isinstance(key, int | np.integer) and not isinstance(key, bool):
            k = int(key)
            if -len(self._entries) <= k < len(self._entries):
                return k % len(self._entries)
            raise UnknownDeformerError(f"deformer index {k} out of range: the rig has {len(self)} deformers")
        for i, e in enumerate(self._entries):
            if e.deformer.name == key:
                return i
        raise UnknownDeformerError(
            f"no deformer named {key!r} in the rig; it has {', '.join(map(repr, self.names)) or 'none'}"
        )

    def _entry(self, key: str | int | Deformer) -> _Entry:
        return self._entries[self.index(key)]

    # ------------------------------------------------------------------ history
    def _struct(self) -> tuple:
        return (self._blend, tuple(e.frozen() for e in self._entries))

    def _set_struct(self, struct: tuple) -> None:
        blend, entries = struct
        self._blend = blend
        new = []
        self._restoring = True  # a swap of two names passes through a moment where they clash
        try:
            for d, name, color, hidden, locked in entries:
                if d.name != name:
                    d.name = name
                d._rigs.add(self)
                new.append(_Entry(d, color, hidden, locked))
        finally:
            self._restoring = False
        self._entries = new

    # ------------------------------------------------------------------ structure
    def add(
        self,
        deformer: Deformer | str,
        *,
        color: Any = None,
        hidden: bool = False,
        locked: bool = False,
        index: int | None = None,
        **deformer_kwargs: Any,
    ) -> Deformer:
        """Add a deformer (or create one: ``rig.add("brow", focal=..., falloff=...)``).

        Parameters
        ----------
        deformer : Deformer or str
            The deformer, or the name of a new one built from ``deformer_kwargs``.
        color : '#rrggbb' or (r, g, b), optional
            Display colour; the first unused palette colour when omitted.
        hidden, locked : bool
        index : int, optional
            Insert position; appended when omitted.

        Returns
        -------
        Deformer
        """
        if isinstance(deformer, str):
            deformer = Deformer(deformer, **deformer_kwargs)
        elif deformer_kwargs:
            raise RigError("keyword arguments for a new deformer need a name, not a Deformer")
        if not isinstance(deformer, Deformer):
            raise RigError(f"rig.add() takes a Deformer or a name, got {type(deformer).__name__}")
        if deformer in self:
            raise RigError(f"deformer {deformer.name!r} is already in this rig")
        if deformer.name in self.names:
            raise RigError(f"the rig already has a deformer named {qclip(deformer.name, 80)}; pick another name")
        deformer._rigs.add(self)
        c = parse_color(color) if color is not None else default_color(len(self), (e.color for e in self._entries))
        entry = _Entry(deformer, c, bool(hidden), bool(locked))
        with self.transaction(f"add {deformer.name}"):
            pos = len(self._entries) if index is None else int(np.clip(index, 0, len(self._entries)))
            self._entries.insert(pos, entry)
        return deformer

    def remove(self, key: str | int | Deformer) -> Deformer:
        """Remove a deformer; returns it."""
        i = self.index(key)
        d = self._entries[i].deformer
        with self.transaction(f"remove {d.name}"):
            del self._entries[i]
        return d

    def _check_name(self, d: Deformer, new_name: str) -> None:
        """Called by ``d.name = ...``: names stay unique in the rig, however they are set."""
        if self._restoring or not any(e.deformer is d for e in self._entries):
            return
        if any(e.deformer is not d and e.deformer.name == new_name for e in self._entries):
            raise RigError(
                f"the rig already has a deformer named {qclip(new_name, 80)}; pick another name (rig.rename)"
            )

    def rename(self, key: str | int | Deformer, new_name: str) -> None:
        """Rename a deformer (names are unique in a rig; they name the glTF joints)."""
        e = self._entry(key)
        if not isinstance(new_name, str) or not new_name.strip():
            raise RigError("a deformer needs a non-empty name")
        if new_name == e.deformer.name:
            return
        if new_name in self.names:
            raise RigError(f"the rig already has a deformer named {new_name!r}")
        with self.transaction(f"rename {e.deformer.name} -> {new_name}"):
            e.deformer.name = new_name

    def reorder(self, names: Sequence[str | int]) -> None:
        """Put the deformers in the given order (every deformer exactly once)."""
        idx = [self.index(k) for k in names]
        if sorted(idx) != list(range(len(self._entries))):
            raise RigError(f"reorder() needs every deformer exactly once: {self.names}")
        with self.transaction("reorder"):
            self._entries = [self._entries[i] for i in idx]

    def move(self, key: str | int | Deformer, index: int) -> None:
        """Move one deformer to position ``index``."""
        i = self.index(key)
        order = list(range(len(self._entries)))
        order.pop(i)
        order.insert(int(np.clip(index, 0, len(self._entries) - 1)), i)
        self.reorder(order)

    # ------------------------------------------------------------------ display
    def color(self, key: str | int | Deformer) -> str:
        """Display colour '#RRGGBB'."""
        return self._entry(key).color

    @property
    def colors(self) -> list[str]:
        """Display colours, in deformer order."""
        return [e.color for e in self._entries]

    def colors_rgb(self) -> np.ndarray:
        """Display colours as (k, 3) float64 in [0, 1]."""
        return np.array([hex_to_rgb(e.color) for e in self._entries], dtype=np.float64).reshape(-1, 3)

    def set_color(self, key: str | int | Deformer, color: Any) -> None:
        """Set the display colour ('#rrggbb' or three floats in [0, 1])."""
        e = self._entry(key)
        c = parse_color(color)
        with self.transaction(f"colour {e.deformer.name}"):
            e.color = c

    def is_hidden(self, key: str | int | Deformer) -> bool:
        """True when the deformer is hidden from the display (its weights still count)."""
        return self._entry(key).hidden

    def is_locked(self, key: str | int | Deformer) -> bool:
        """True when the deformer is locked: edits are refused and normalization leaves it as it is."""
        return self._entry(key).locked

    @property
    def hidden(self) -> list[bool]:
        """Each deformer's hidden flag, in order (a new list)."""
        return [e.hidden for e in self._entries]

    @property
    def locked(self) -> list[bool]:
        """Each deformer's locked flag, in order (a new list)."""
        return [e.locked for e in self._entries]

    def set_hidden(self, key: str | int | Deformer, hidden: bool = True) -> None:
        """Hide or show a deformer in views (it still weighs and deforms)."""
        e = self._entry(key)
        with self.transaction(f"{'hide' if hidden else 'show'} {e.deformer.name}"):
            e.hidden = bool(hidden)

    def set_locked(self, key: str | int | Deformer, locked: bool = True) -> None:
        """Lock or unlock a deformer's weights (kept as they are when the others are normalized)."""
        e = self._entry(key)
        with self.transaction(f"{'lock' if locked else 'unlock'} {e.deformer.name}"):
            e.locked = bool(locked)

    @property
    def blend(self) -> str:
        """The blend mode: "normalize", "anchor" or "none" (settable, undoable)."""
        return self._blend

    @blend.setter
    def blend(self, mode: str) -> None:
        check_blend_mode(mode)
        with self.transaction(f"blend {mode}"):
            self._blend = mode

    def set_blend(self, mode: str) -> None:
        """Same as ``rig.blend = mode``."""
        self.blend = mode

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
        if region not in ("focal", "falloff", "unaffected"):
            raise RegionError(f"region must be 'focal', 'falloff' or 'unaffected', got {region!r}")
        d = self._editable(key, "regions")
        idx = self._check_selection(indices, "painted")
        focal, fall = d.focal, d.falloff
        if region == "focal":
            focal, fall = np.union1d(focal, idx), np.setdiff1d(fall, idx)
        elif region == "falloff":
            focal, fall = np.setdiff1d(focal, idx), np.union1d(fall, idx)
        else:
            focal, fall = np.setdiff1d(focal, idx), np.setdiff1d(fall, idx)
        with self.transaction(f"paint {region} {d.name}"):
            d.focal = focal.astype(np.int64)
            d.falloff = fall.astype(np.int64)

    def set_metric(self, key: str | int | Deformer, metric: str) -> None:
        """Set the distance metric ("space", "edges" or "surface")."""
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

    # ------------------------------------------------------------------ weights
    @property
    def stats(self) -> dict[str, int]:
        """``{"computed": n, "reused": m}``: weight lookups that computed or reused a deformer's weights."""
        return self._weights.stats

    @property
    def cache_size(self) -> int:
        """Weight vectors kept per deformer (its recent states, for instant undo); settable."""
        return self._weights.cache_size

    @cache_size.setter
    def cache_size(self, n: int) -> None:
        self._weights.cache_size = int(n)

    @property
    def keep_size(self) -> int:
        """States kept per deformer where undo steps began (a stroke pushes those out of the recent ones)."""
        return self._weights.keep_size

    @keep_size.setter
    def keep_size(self, n: int) -> None:
        self._weights.keep_size = int(n)

    def _keep_weights(self, d: Deformer) -> None:
        self._weights.keep(d)

    def _weights_of(self, d: Deformer) -> np.ndarray:
        return self._weights.weights_of(d, self.mesh)

    def cache_weights(self, d: Deformer, weights: Any, fingerprint: str | None = None) -> None:
        """Install weights computed elsewhere for ``d`` (a project file, a bake worker).

        They are used as long as the deformer's ``fingerprint()`` equals ``fingerprint`` (default:
        its current one), so a later edit recomputes as usual.

        Parameters
        ----------
        d : Deformer
        weights : (n_points,) array_like
        fingerprint : str, optional
        """
        self._weights.install(d, weights, self.mesh.n_vertices, fingerprint)

    def raw_weights(self) -> np.ndarray:
        """Each deformer's own weights (with edits), not blended: (n_vertices, n_deformers)."""
        n = self.mesh.n_vertices
        if not self._entries:
            return np.zeros((n, 0))
        self._prune_cache()
        return np.stack([self._weights_of(e.deformer) for e in self._entries], axis=1)

    def _prune_cache(self) -> None:
        live = {id(e.deformer) for e in self._entries}
        for r in self._undo + self._redo:  # kept for undo: removed deformers, earlier states
            live |= {id(x[0]) for x in (*r.struct_before[1], *r.struct_after[1])}
        self._weights.prune(live)

    def weights(self) -> np.ndarray:
        """Blended weights, (n_vertices, n_deformers) float64 (a new array).

        Only deformers whose inputs changed since the last call are recomputed.
        """
        return blend_weights(self.raw_weights(), self._blend, locked=np.array(self.locked, dtype=bool))

    def rest_weights(self) -> np.ndarray:
        """The weight pinning each vertex to its rest position: ``clip(1 - sum, 0, 1)``, (n,)."""
        w = self.weights()
        return np.clip(1.0 - w.sum(axis=1), 0.0, 1.0)

    # ------------------------------------------------------------------ deformation
    def deform(self, weights: Any = None) -> np.ndarray:
        """Deformed vertex positions, (n_vertices, 3) (a parametric model's deformed control points).

        ``P + sum_i w_i * (control_i(P) - P)`` with the blended weights: in "normalize" mode (the
        weights sum to 1 where any is non-zero) this is the weighted sum of the controls' results,
        linear blend skinning for matrix controls; in "anchor" mode the remainder ``1 - sum w``
        keeps the rest position. Deformers without a control do not move anything.

        Parameters
        ----------
        weights : (n, k) array_like, optional
            Use these weights instead of :meth:`weights`.
        """
        rest = self.mesh.vertices
        w = self.weights() if weights is None else np.asarray(weights, dtype=np.float64)
        if w.shape != (len(rest), len(self._entries)):
            raise RigError(f"weights must have shape {(len(rest), len(self._entries))}, got {w.shape}")
        out = np.array(rest, dtype=np.float64, copy=True)
        for j, e in enumerate(self._entries):
            ctl = e.deformer.control
            if ctl is None:
                continue
            if hasattr(ctl, "is_identity"):
                try:
                    if ctl.is_identity():
                        continue
                except NotImplementedError:
                    pass
            col = w[:, j]
            rows = np.flatnonzero(col != 0.0)
            if not len(rows):
                continue
            moved = np.asarray(ctl.deform(rest[rows]), dtype=np.float64)
            out[rows] += col[rows, None] * (moved - rest[rows])
        return out

    # ------------------------------------------------------------------ files
    def to_record(self, *, weights: bool = True) -> RigRecord:
        """This rig as plain data (what the project file and bake staging write).

        Parameters
        ----------
        weights : bool
            Include each deformer's raw weights, (n_points,) with its fingerprint, and the
            blended (n_points, n_deformers) matrix. Without them nothing is computed.

        Returns
        -------
        RigRecord
            The deformers are this rig's own objects (not copies): write the record, or copy them
            before giving them to another rig.
        """
        raw = self.raw_weights() if weights else None
        records = tuple(
            DeformerRecord(
                e.deformer,
                e.color,
                e.hidden,
                e.locked,
                None if raw is None else raw[:, j],
                None if raw is None else e.deformer.fingerprint(),
            )
            for j, e in enumerate(self._entries)
        )
        blended = None if raw is None else blend_weights(raw, self._blend, locked=np.array(self.locked, dtype=bool))
        return RigRecord(self.model, self._blend, records, blended)

    @classmethod
    def from_record(cls, record: RigRecord, *, source: str | None = None) -> Rig:
        """The one way to build a rig from stored parts (project files, bake, transfer).

        The deformers are added in one step with no undo history; weights that come with a
        fingerprint still equal to the deformer's, finite and within [0, 1], seed the cache so
        nothing is recomputed.

        Parameters
        ----------
        record : RigRecord
        source : str, optional
            The file the record came from: a deformer that cannot be added (say, a duplicate
            name) then raises :class:`ProjectFileError` naming it.

        Returns
        -------
        Rig
        """
        rig = cls(record.model, blend=record.blend)
        with rig._paused_history(), rig.transaction("open"):  # one step, not one capture of all per add
            for r in record.deformers:
                try:
                    rig.add(r.deformer, color=r.color, hidden=r.hidden, locked=r.locked)
                except FalloffError as exc:
                    if source is None:
                        raise
                    raise ProjectFileError(
                        f"{source}: deformer {qclip(r.deformer.name, 80)} cannot be added ({exc})"
                    ) from None
        n = rig.mesh.n_vertices
        for r in record.deformers:
            w = r.weights
            if w is None or r.fingerprint is None or np.shape(w) != (n,) or r.deformer.fingerprint() != r.fingerprint:
                continue
            if np.all(np.isfinite(w)) and w.min(initial=0) >= 0 and w.max(initial=0) <= 1:
                rig.cache_weights(r.deformer, w, r.fingerprint)
        rig.clear_history()
        return rig

    def save(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> None:
        """Save as an SQLite project file (atomic; see :mod:`falloff.engine.io.project`).

        Raises
        ------
        ProjectFileError
            See :func:`falloff.engine.io.project.write_record`.
        """
        write_record(self.to_record(), path, overwrite=overwrite)

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> Rig:
        """Open a project file written by :meth:`save` (any schema up to ``SCHEMA_VERSION``).

        Raises
        ------
        ProjectFileError
            See :func:`falloff.engine.io.project.read_record`.
        """
        return cls.from_record(read_record(path), source=os.fspath(path))

    def skin_mesh(self, resolution: int = 8) -> tuple[Mesh, np.ndarray]:
        """The triangle mesh and per-vertex blended weights that skinned exports (glTF, USD) write.

        A mesh rig: its mesh and :meth:`weights`. A NURBS surface: its tessellation
        (``resolution`` quads per knot span), each vertex weighted by the CV weights interpolated
        with the surface's rational basis, so the skin moves the tessellation as the posed CVs
        move the surface under translations. A spline curve: a thin tube around it
        (:meth:`SplineCurve.tube`), weighted the same way.

        Returns
        -------
        mesh : Mesh
        weights : (m, k) float64
        """
        W = self.weights()
        if not is_parametric(self.model):
            return self.mesh, W
        tess = self.model.tessellation(resolution) if hasattr(self.model, "shape") else self.model.tube()
        return tess.mesh, np.clip(tess.interpolate(W), 0.0, 1.0)

    def export_gltf(self, path: str | os.PathLike[str], *, posed: bool = False) -> None:
        """Write a skinned glTF 2.0 (.glb or .gltf): one joint per deformer, named after it.

        On a parametric model the file holds the tessellated surface (a curve: a thin tube around
        it), skinned by weights interpolated from the control points with the rational basis
        (:meth:`skin_mesh`); the per-CV weights themselves go to npz, JSON or Maya.
        See :func:`falloff.engine.export.write_gltf`.
        """
        mesh, W = self.skin_mesh()
        write_gltf(
            path,
            mesh,
            W,
            self.names,
            self._joint_pivots(),
            self._joint_matrices() if posed else None,
        )

    def export_html(self, path: str | os.PathLike[str], *, title: str | None = None) -> None:
        """Write one self-contained HTML page of this rig that opens offline (see :mod:`falloff.engine.io.html`)."""
        if self.is_parametric:
            raise RigError(
                f"the HTML page shows a mesh's regions per vertex; this rig holds a {type(self.model).__name__}: "
                "export_gltf writes its tessellated surface skinned by the CV weights, which any glTF viewer shows"
            )
        write_html(path, self.to_record(), title=title)

    def joint_positions(self) -> np.ndarray:
        """Where each deformer's joint sits in exports, (k, 3) float64.

        The deformer's control position (explicit ``position``, else ``control.position``); for a
        deformer with neither, the weight-weighted centroid of its vertices (the mesh centroid if
        it weighs nothing).
        """
        return self._joint_pivots()

    def _joint_pivots(self) -> np.ndarray:
        out = []
        for d in self.deformers:
            p = d.control_position
            if p is None:
                w = self._weights_of(d)
                tot = float(w.sum())
                p = (w @ self.mesh.vertices) / tot if tot > 0 else self.mesh.centroid
            out.append(np.asarray(p, dtype=np.float64))
        return np.array(out, dtype=np.float64).reshape(-1, 3)

    def _joint_matrices(self) -> list[np.ndarray | None]:
        return [d.control.matrix if getattr(d.control, "kind", None) == "matrix" else None for d in self.deformers]

    def export_weights(self, path: str | os.PathLike[str], format: str | None = None, **kwargs: Any) -> None:
        """Write the blended weight matrix: ".npz", ".json" or Maya deformerWeights ".xml".

        One row per vertex, or per control point on a parametric model (C order: CV (i, j) of an
        (nu, nv) net is row ``i * nv + j``, as Maya indexes a NURBS surface's ``cv[i][j]``).

        ``format`` ("npz", "json", "maya") overrides the file extension. Maya options:
        ``shape`` (shape node name), ``deformer`` (skinCluster name).
        """
        fmt = export.weights_format(path, format)
        w = self.weights()
        if fmt == "npz":
            export.write_npz(path, w, self.names, blend=self._blend)
        elif fmt == "json":
            export.write_json(path, w, self.names, blend=self._blend)
        else:
            kwargs.setdefault("shape", f"{self.mesh.name}Shape")
            export.write_maya(path, w, self.names, vertices=self.mesh.vertices, **kwargs)

    def export_npz(self, path: str | os.PathLike[str]) -> None:
        """Deprecated alias of ``export_weights(path, "npz")``, kept so older scripts run."""
        self.export_weights(path, "npz")

    def export_json(self, path: str | os.PathLike[str]) -> None:
        """Deprecated alias of ``export_weights(path, "json")``, kept so older scripts run."""
        self.export_weights(path, "json")

    def export_maya(self, path: str | os.PathLike[str], **kwargs: Any) -> None:
        """Deprecated alias of ``export_weights(path, "maya", **kwargs)``, kept so older scripts run."""
        self.export_weights(path, "maya", **kwargs)

    def export_usd(self, path: str | os.PathLike[str]) -> None:
        """Write a UsdSkel ``.usda``: the mesh, one joint per deformer, jointIndices/jointWeights
        primvars (see :func:`falloff.engine.io.usd.write_usda`; no USD library needed to write it)."""
        mesh, W = self.skin_mesh()
        write_usda(path, mesh, W, self.names, self.joint_positions())

    def import_weights(
        self, path: str | os.PathLike[str], format: str | None = None, *, create: bool = False
    ) -> list[str]:
        """Read a weight matrix (npz, JSON or Maya XML) and set it as explicit weights, one undo step.

        Each column whose name matches a deformer replaces that deformer's weights on every vertex
        (as overrides). Columns naming no deformer raise :class:`RigError` unless ``create=True``,
        which adds a deformer for each. Returns the names that were set.
        """
        w, names = export.read_weights(path, format, n_vertices=self.mesh.n_vertices)
        missing = [nm for nm in names if nm not in self.names]
        if missing and not create:
            raise RigError(
                f"{os.fspath(path)} has weights for {missing}, which this rig does not have; "
                "rename the deformers or pass create=True to add them"
            )
        locked = [nm for nm in names if nm in self.names and self.is_locked(nm)]
        if locked:
            raise RigError(f"deformers {locked} are locked; unlock them before importing weights")
        everything = np.arange(self.mesh.n_vertices)
        with self.transaction(f"import {os.path.basename(os.fspath(path))}"):
            for j, nm in enumerate(names):
                if nm not in self.names:
                    self.add(Deformer(nm, position=self.mesh.centroid))
                col = np.clip(w[:, j], 0.0, 1.0)
                d = self[nm]
                d.clear_offsets()
                d.clear_overrides()
                d.set_overrides(everything, col)
        return list(names)
