"""Keyboard shortcuts over the viewport, and the viewport's resize grip (both through ipyevents).

ipyevents listens for keys only while the pointer is over the viewport, and then stops every key
from reaching the page (``stopPropagation`` in the capture phase), so JupyterLab's command-mode
shortcuts (``d d`` deletes a cell, ``x`` cuts it) never see them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ipyevents import Event

if TYPE_CHECKING:
    from .editor import WeightEditor

#: key -> (what it does, shown in the help)
KEYS = {
    "Tab": "Orbit / Paint",
    "b": "Brush",
    "m": "Marquee",
    "l": "Lasso",
    "[": "smaller radius",
    "]": "larger radius",
    "1": "Regions",
    "2": "Weights",
    "3": "Blend",
    "4": "Deformed",
    "f": "frame the active deformer",
    "x": "Symmetry on / off",
    "Ctrl+Z": "Undo",
    "Ctrl+Shift+Z": "Redo",
}
_DISPLAYS = {"1": "regions", "2": "weights", "3": "blend", "4": "deformed"}
_TOOLS = {"b": "brush", "m": "marquee", "l": "lasso"}
#: Radius change per [ or ] press.
RADIUS_STEP = 1.25


class Keyboard:
    """Shortcut keys while the pointer is over the editor's viewport."""

    def __init__(self, editor: WeightEditor) -> None:
        self.ed = editor
        self.pressed: list[str] = []
        self.event = Event(
            source=editor.viewport.renderer,
            watched_events=["keydown"],
            prevent_default_action=True,
            ignore_modifier_key_events=True,
        )
        self.event.on_dom_event(self.on_key)

    def on_key(self, event: dict) -> None:
        """Do what a key does (see :data:`KEYS`)."""
        key = str(event.get("key", ""))
        ctrl = bool(event.get("ctrlKey") or event.get("metaKey"))
        shift = bool(event.get("shiftKey"))
        self.pressed.append(("Ctrl+" if ctrl else "") + ("Shift+" if shift else "") + key)
        ed = self.ed
        k = key.lower()
        if ctrl and k == "z":
            ed.redo() if shift else ed.undo()
        elif ctrl and k == "y":
            ed.redo()
        elif ctrl:
            return
        elif key == "Tab":
            ed.set_mode("orbit" if ed.mode == "paint" else "paint")
        elif k in _TOOLS:
            ed.set_tool(_TOOLS[k])
        elif key in ("[", "]"):
            r = ed.radius
            r.value = min(r.max, max(r.min, r.value * (RADIUS_STEP if key == "]" else 1 / RADIUS_STEP)))
        elif key in _DISPLAYS:
            ed.set_display(_DISPLAYS[key])
        elif k == "f":
            ed.frame()
        elif k == "x":
            ed.set_symmetry(None if ed.symmetry else "x")


class ResizeGrip:
    """Drag the grip under the viewport to resize it (the page's mouse moves are watched only
    while the grip is held)."""

    def __init__(self, editor: WeightEditor) -> None:
        self.ed = editor
        self.start: tuple[float, float, int, int] | None = None
        self.down = Event(source=editor.grip, watched_events=["mousedown"], prevent_default_action=True)
        self.down.on_dom_event(self._on_down)
        self.track = Event(source=editor, watched_events=[], wait=40, throttle_or_debounce="throttle")
        self.track.on_dom_event(self._on_track)

    def _on_down(self, event: dict) -> None:
        vp = self.ed.viewport
        self.start = (float(event["clientX"]), float(event["clientY"]), vp.width, vp.height)
        self.track.watched_events = ["mousemove", "mouseup", "mouseleave"]

    def _on_track(self, event: dict) -> None:
        if self.start is None:
            return
        x0, y0, w0, h0 = self.start
        w = int(w0 + float(event.get("clientX", x0)) - x0)
        h = int(h0 + float(event.get("clientY", y0)) - y0)
        self.ed.resize(w, h)
        if event.get("type") in ("mouseup", "mouseleave"):
            self.start = None
            self.track.watched_events = []
