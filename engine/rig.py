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

The Rig delegates: the edits of the deformers' inputs and weights are :class:`RigEdits`
(:mod:`falloff.engine.rig_edits`), the records, files and exports :class:`RigFiles`
(:mod:`falloff.engine.rig_files`), the undo history :class:`History`; the weights come from
:class:`~falloff.engine.weights_cache.WeightsCache` and :func:`falloff.engine.blend.blend`, the
deformation from :func:`falloff.engine.skinning.deform`. This module holds the deformers, their
display state and the blend mode.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .blend import blend as blend_weights
from .blend import check_blend_mode
from .cvnet import points_of
from .deformer import Deformer
from .errors import RigError, UnknownDeformerError, qclip
from .history import History, RigChange
from .model import Model, coerce_model, is_parametric
from .palette import PALETTE, default_color, hex_to_rgb, parse_color
from .rig_edits import RigEdits
from .rig_files import RigFiles
from .skinning import deform, deformed_model
from .symmetry import Mirror
from .weights_cache import WeightsCache

__all__ = ["PALETTE", "Rig", "RigChange", "RigError", "UnknownDeformerError", "default_color"]




@dataclass
class _Entry:
    deformer: Deformer
    color: str
    hidden: bool = False
    locked: bool = False

    def frozen(self) -> tuple:
        return (self.deformer, self.deformer.name, self.color, self.hidden, self.locked)


class Rig(RigEdits, RigFiles, History):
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
        return deformed_model(self.model, self.deform(weights))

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
    def blend(self, blend_mode: str) -> None:
        check_blend_mode(blend_mode)
        with self.transaction(f"blend {blend_mode}"):
            self._blend = blend_mode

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
        return self._blended(self.raw_weights())

    def _blended(self, raw: np.ndarray) -> np.ndarray:
        """``raw`` (n, k) blended by the rig's mode, its locked columns kept."""
        return blend_weights(raw, self._blend, locked=np.array(self.locked, dtype=bool))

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
        w = self.weights() if weights is None else weights
        return deform(self.mesh.vertices, w, [e.deformer.control for e in self._entries])
