"""The rig's undo history and change events: transactions, undo/redo, observers.

A transaction captures every deformer's state (:func:`capture`) and the rig's structure when it
opens; when it closes, the deformers whose state changed and the structural change become one
:class:`Step` on the undo stack and one :class:`RigChange` sent to the observers. A block that
raises is rolled back. :class:`History` holds that machinery; :class:`~falloff.engine.rig.Rig`
inherits it and provides three hooks: ``_struct()`` / ``_set_struct(struct)`` (its deformer list,
names, colours and flags, and the blend mode) and ``_keep_weights(deformer)`` (so the state an
undo step returns to stays in the weights cache).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .controls import control_from_dict
from .deformer import Deformer
from .errors import RigError

__all__ = ["History", "RigChange", "Step", "capture", "restore", "same_state", "state_what", "struct_what"]

@dataclass(frozen=True)
class RigChange:
    """What changed in a rig, passed to the callbacks of :meth:`Rig.observe`.

    Attributes
    ----------
    what : frozenset of str
        Any of ``"structure"`` (deformers added, removed, renamed, reordered), ``"display"``
        (colour, hidden, locked), ``"weights"`` (the weight matrix may differ), ``"deform"``
        (the deformed positions may differ).
    names : tuple of str
        Deformers concerned (current names; a removed deformer's last name).
    label : str
        The edit's label ("set_regions", a transaction's label, ...).
    source : str
        ``"edit"``, ``"undo"`` or ``"redo"``.
    """

    what: frozenset[str]
    names: tuple[str, ...]
    label: str
    source: str = "edit"



@dataclass
class Step:
    """One undo step: the rig's structure and the changed deformers' states before and after."""

    label: str
    struct_before: tuple
    struct_after: tuple
    states_before: dict[int, tuple[Deformer, dict]] = field(default_factory=dict)
    states_after: dict[int, tuple[Deformer, dict]] = field(default_factory=dict)


def capture(d: Deformer) -> dict:
    """A snapshot of everything about a deformer that an edit can change (cheap: arrays copied)."""
    ctl = d.control
    return {
        "focal": d.focal.copy(),
        "falloff": d.falloff.copy(),
        "metric": d.metric,
        "warp": d.warp,  # Warp is immutable
        "limits": (d.max_weight, d.min_weight),
        "offsets": (d.offsets[0].copy(), d.offsets[1].copy()),
        "overrides": (d.overrides[0].copy(), d.overrides[1].copy()),
        "position": None if d.position is None else np.array(d.position, dtype=np.float64),
        "control_obj": ctl,
        "control": ctl.to_dict() if ctl is not None and hasattr(ctl, "to_dict") else None,
        "control_position": None if d.control_position is None else np.array(d.control_position, dtype=float),
    }


def same_state(a: dict, b: dict) -> bool:
    """True when two captured states describe the same deformer inputs (and the same control object)."""
    for key in ("focal", "falloff"):
        if not np.array_equal(a[key], b[key]):
            return False
    for key in ("offsets", "overrides"):
        if not (np.array_equal(a[key][0], b[key][0]) and np.array_equal(a[key][1], b[key][1])):
            return False
    if a["metric"] != b["metric"] or a["warp"] != b["warp"] or a["limits"] != b["limits"]:
        return False
    if (a["position"] is None) != (b["position"] is None):
        return False
    if a["position"] is not None and not np.array_equal(a["position"], b["position"]):
        return False
    return a["control_obj"] is b["control_obj"] and a["control"] == b["control"]


def restore(d: Deformer, s: dict) -> None:
    """Put a deformer back into a captured state, in place (references to it stay valid)."""
    d.focal = s["focal"]
    d.falloff = s["falloff"]
    if d.metric != s["metric"]:
        d.metric = s["metric"]
    if d.warp != s["warp"]:
        d.warp = s["warp"]
    if (d.max_weight, d.min_weight) != s["limits"]:
        d.set_limits(*s["limits"])
    d.clear_offsets()
    if len(s["offsets"][0]):
        d.set_offsets(*s["offsets"])
    d.clear_overrides()
    if len(s["overrides"][0]):
        d.set_overrides(*s["overrides"])
    d.position = s["position"]
    obj, desc = s["control_obj"], s["control"]
    if obj is None:
        if d.control is not None:
            d.control = None
    else:
        if desc is not None and hasattr(obj, "assign"):
            obj.assign(control_from_dict(desc))
        if d.control is not obj:
            d.control = obj


def state_what(a: dict, b: dict) -> set[str]:
    """Which views a change from state ``a`` to state ``b`` affects."""
    what = {"deform"}
    plain_a = {**a, "control_obj": None, "control": None}
    plain_b = {**b, "control_obj": None, "control": None}
    cpos_a, cpos_b = a["control_position"], b["control_position"]
    if not same_state(plain_a, plain_b) or (cpos_a is None) != (cpos_b is None):
        what.add("weights")
    elif cpos_a is not None and not np.array_equal(cpos_a, cpos_b):
        what.add("weights")  # the position may stand in for missing regions
    return what


def struct_what(a: tuple, b: tuple, names: list[str]) -> set[str]:
    """Which views a change of the rig's structure from ``a`` to ``b`` affects (adds the names concerned)."""
    what: set[str] = set()
    if a[0] != b[0]:
        what |= {"weights", "deform"}
    ea, eb = a[1], b[1]
    if [(x[0], x[1]) for x in ea] != [(x[0], x[1]) for x in eb]:
        what |= {"structure", "weights", "deform", "display"}
        ids_a = {id(x[0]): x[1] for x in ea}
        ids_b = {id(x[0]): x[1] for x in eb}
        for k in set(ids_a) ^ set(ids_b):
            names.append(ids_a.get(k) or ids_b[k])
        for k in set(ids_a) & set(ids_b):
            if ids_a[k] != ids_b[k]:
                names.append(ids_b[k])
    else:
        for x, y in zip(ea, eb, strict=True):
            if x[2:] != y[2:]:
                what.add("display")
                names.append(y[1])
                if x[4] != y[4]:
                    what |= {"weights", "deform"}
    return what


class History:
    """Undo/redo and change events for a rig (a mixin: the rig provides the hooks above)."""

    def _init_history(self, max_undo: int) -> None:
        self._undo: list[Step] = []
        self._redo: list[Step] = []
        #: How many undo steps are kept.
        self.max_undo = int(max_undo)
        self._observers: list[Callable[[RigChange], Any]] = []
        self._txn: dict | None = None
        self._history_paused = 0

    # ------------------------------------------------------------------ events
    def observe(self, callback: Callable[[RigChange], Any]) -> Callable[[], None]:
        """Call ``callback(change)`` after every change (edits, undo, redo); returns an unsubscribe function.

        A callback that raises is reported as a warning and does not stop the others.
        """
        if not callable(callback):
            raise RigError("observe() needs a callable, e.g. a function taking one RigChange argument")
        self._observers.append(callback)

        def unsubscribe() -> None:
            self.unobserve(callback)

        return unsubscribe

    def unobserve(self, callback: Callable[[RigChange], Any]) -> None:
        """Stop calling ``callback`` (no error if it was not observing).

        Compared by equality, so ``rig.unobserve(view.on_change)`` removes ``rig.observe(view.on_change)``:
        a bound method is a new object at every attribute access.
        """
        self._observers = [cb for cb in self._observers if cb != callback]

    def _emit(self, change: RigChange) -> None:
        for cb in list(self._observers):
            try:
                cb(change)
            except Exception as exc:  # a broken view must not break the model
                warnings.warn(f"rig observer {cb!r} failed: {type(exc).__name__}: {exc}", RuntimeWarning, stacklevel=3)

    @contextmanager
    def _paused_history(self):
        self._history_paused += 1
        try:
            yield
        finally:
            self._history_paused -= 1

    @contextmanager
    def transaction(self, label: str = "edit"):
        """Group the edits made inside into one undo step and one change event.

        Any change to the rig's deformers made inside (through the rig or straight on a deformer
        or its control) is captured. If the block raises, every change it made is rolled back.

        Examples
        --------
        >>> with rig.transaction("brush stroke"):
        ...     rig.paint_region("brow", [10, 11], "focal")
        ...     rig.paint_region("brow", [12], "focal")
        """
        if self._txn is not None:  # nested: part of the outer step
            yield self
            return
        deformers = {id(e.deformer): e.deformer for e in self._entries}
        for d in deformers.values():  # the state before an undo step stays cached: undo recomputes nothing
            self._keep_weights(d)
        txn = {
            "label": label,
            "struct": self._struct(),
            "states": {k: (d, capture(d)) for k, d in deformers.items()},
        }
        self._txn = txn
        try:
            yield self
        except BaseException:
            self._txn = None
            self._rollback(txn)
            raise
        self._txn = None
        self._commit(txn)

    def _rollback(self, txn: dict) -> None:
        self._set_struct(txn["struct"])
        for d, state in txn["states"].values():
            if not same_state(capture(d), state):
                restore(d, state)

    def _commit(self, txn: dict) -> None:
        struct_after = self._struct()
        before: dict[int, tuple[Deformer, dict]] = {}
        after: dict[int, tuple[Deformer, dict]] = {}
        what: set[str] = set()
        names: list[str] = []
        current = {id(e.deformer): e.deformer for e in self._entries}
        for key, (d, state) in txn["states"].items():
            now = capture(d)
            if not same_state(now, state):
                before[key] = (d, state)
                after[key] = (d, now)
                what |= state_what(state, now)
                names.append(d.name)
        for key, d in current.items():  # deformers added inside the transaction
            if key not in txn["states"]:
                names.append(d.name)
        what |= struct_what(txn["struct"], struct_after, names)
        if not what:
            return
        if not self._history_paused:
            rec = Step(txn["label"], txn["struct"], struct_after, before, after)
            self._undo.append(rec)
            del self._undo[: max(0, len(self._undo) - self.max_undo)]
            self._redo.clear()
        self._emit(RigChange(frozenset(what), tuple(dict.fromkeys(names)), txn["label"], "edit"))


    def _apply(self, rec: Step, undo: bool) -> None:
        struct = rec.struct_before if undo else rec.struct_after
        states = rec.states_before if undo else rec.states_after
        other = rec.states_after if undo else rec.states_before
        self._set_struct(struct)
        what: set[str] = set()
        names = []
        for key, (d, state) in states.items():
            restore(d, state)
            what |= state_what(other[key][1], state)
            names.append(d.name)
        what |= struct_what(rec.struct_after if undo else rec.struct_before, struct, names)
        self._emit(RigChange(frozenset(what), tuple(dict.fromkeys(names)), rec.label, "undo" if undo else "redo"))

    def undo(self) -> str | None:
        """Undo the last edit; returns its label, or None when there is nothing to undo."""
        if self._txn is not None:
            raise RigError("cannot undo inside a transaction; finish the `with rig.transaction()` block first")
        if not self._undo:
            return None
        rec = self._undo.pop()
        self._apply(rec, undo=True)
        self._redo.append(rec)
        return rec.label

    def redo(self) -> str | None:
        """Redo the last undone edit; returns its label, or None when there is nothing to redo."""
        if self._txn is not None:
            raise RigError("cannot redo inside a transaction; finish the `with rig.transaction()` block first")
        if not self._redo:
            return None
        rec = self._redo.pop()
        self._apply(rec, undo=False)
        self._undo.append(rec)
        return rec.label

    @property
    def can_undo(self) -> bool:
        """True when there is a step to undo."""
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        """True when there is an undone step to redo."""
        return bool(self._redo)

    @property
    def history(self) -> list[str]:
        """Labels of the undoable edits, oldest first."""
        return [r.label for r in self._undo]

    def clear_history(self) -> None:
        """Forget every undo and redo step."""
        self._undo.clear()
        self._redo.clear()
