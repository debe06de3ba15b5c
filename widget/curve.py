"""The warp-curve editor: a bqplot chart of the warp over [0, 1] with draggable control points.

Presets linear, cubic, B-spline and custom. Every preset shows draggable points: the B-spline's
control polygon, the custom curve's points, and for linear and cubic five points on the curve;
dragging one of those turns the curve into a custom one through them. Weights recompute live while
dragging; points are added (in the widest gap) and removed. A custom curve stays monotone: a
dragged point pushes its neighbours along, so the weight never falls while the raw weight rises.
The editor holds the curve's *state* (kind and points); the curve itself is evaluated by
:class:`falloff.engine.Warp`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import bqplot as bq
import ipywidgets as W
import numpy as np
from falloff.engine import Warp, WarpError

PRESETS = (("Linear", "linear"), ("Cubic", "cubic"), ("B-spline", "bspline"), ("Custom", "custom"))
_EDITABLE = ("bspline", "custom")
_MIN_GAP = 0.01  # keep control points at least this far apart in x
_SAMPLES = 101
#: Where linear and cubic curves show their (draggable) points.
_PRESET_X = np.array([0.0, 0.25, 0.5, 0.75, 1.0])


def sanitize_points(points: Any, kind: str, moved: int | None = None) -> np.ndarray:
    """Make dragged points a valid control polygon for ``kind``, (k, 2).

    End points keep x = 0 and x = 1; inner points keep their order with at least
    ``_MIN_GAP`` between neighbours; all coordinates are clamped to [0, 1]. A custom curve is kept
    monotone: the point ``moved`` stays where it was put and pushes its neighbours up or down.
    """
    p = np.array(points, dtype=np.float64).reshape(-1, 2)
    p = np.clip(np.nan_to_num(p, nan=0.0), 0.0, 1.0)
    n = len(p)
    if n >= 2:
        p[0, 0], p[-1, 0] = 0.0, 1.0
        for i in range(1, n - 1):
            lo = p[i - 1, 0] + _MIN_GAP
            hi = 1.0 - _MIN_GAP * (n - 1 - i)
            p[i, 0] = min(max(p[i, 0], lo), hi)
    if kind == "custom" and n >= 2:
        if moved is not None and 0 <= moved < n:
            y = p[moved, 1]
            p[moved + 1 :, 1] = np.maximum(p[moved + 1 :, 1], y)
            p[:moved, 1] = np.minimum(p[:moved, 1], y)
        p[:, 1] = np.maximum.accumulate(p[:, 1])
    return p


class WarpCurveEditor:
    """bqplot editor for one deformer's warp curve.

    Parameters
    ----------
    on_change : callable(warp, final)
        Called with the new :class:`Warp` whenever the user changes the curve; ``final`` is False
        while a point is being dragged and True on a preset, add, remove or the end of a drag.
    """

    def __init__(self, on_change: Callable[[Warp, bool], Any] | None = None) -> None:
        self.on_change = on_change
        self.kind = "cubic"
        self.points = Warp.default_points("cubic")
        self._syncing = False
        self.last_touched: int | None = None

        xs = bq.LinearScale(min=0.0, max=1.0)
        ys = bq.LinearScale(min=0.0, max=1.0)
        self._scales = {"x": xs, "y": ys}
        grid = np.linspace(0, 1, _SAMPLES)
        self.identity = bq.Lines(
            x=[0, 1], y=[0, 1], scales=self._scales, colors=["#bbbbbb"], line_style="dashed", stroke_width=1
        )
        self.polygon = bq.Lines(
            x=[], y=[], scales=self._scales, colors=["#9aa7c7"], line_style="dotted", stroke_width=1.5
        )
        self.line = bq.Lines(x=grid, y=grid, scales=self._scales, colors=["#1f3b73"], stroke_width=3)
        self.handles = bq.Scatter(
            x=[],
            y=[],
            scales=self._scales,
            colors=["#e6194b"],
            default_size=140,
            stroke="white",
            enable_move=True,
            update_on_move=True,
        )
        self.handles.observe(self._on_drag, names=["x", "y"])
        # bqplot's "drag" event carries the point at once; its x/y sync can wait a round trip
        # behind the previous message (the widget protocol's throttle), ~100 ms on a busy kernel
        self.handles.on_drag(self._on_drag_event)
        self.handles.on_drag_end(self._on_drag_end)
        self.handles.on_drag_start(self._on_drag_start)
        ax = bq.Axis(
            scale=xs,
            side="bottom",
            label="raw W  (D_falloff / (D_focal + D_falloff))",
            tick_values=[0, 0.25, 0.5, 0.75, 1],
        )
        ay = bq.Axis(scale=ys, side="left", label="warped W", tick_values=[0, 0.25, 0.5, 0.75, 1])
        self.figure = bq.Figure(
            marks=[self.identity, self.polygon, self.line, self.handles],
            axes=[ax, ay],
            # room round the plot so the (0, 0) and (1, 1) handles are whole and can be grabbed
            fig_margin={"top": 16, "bottom": 42, "left": 52, "right": 18},
            display_toolbar=False,  # its buttons sat on the (1, 1) point
            layout=W.Layout(width="100%", height="250px"),
            min_aspect_ratio=0.6,
            max_aspect_ratio=2.0,
            animation_duration=0,
            padding_x=0.0,
            padding_y=0.0,
        )
        self.figure.add_class("falloff-curve")
        self.preset = W.ToggleButtons(
            options=PRESETS,
            value="cubic",
            tooltips=[
                "W unchanged (the patent's preliminary weight)",
                "Smooth ease 3W²−2W³: no crease at either boundary",
                "B-spline through a draggable control polygon; it may fall and rise again, and the weights with it",
                "Free curve through draggable points, kept monotone: a dragged point pushes its neighbours",
            ],
            style={"button_width": "82px"},
            layout=W.Layout(margin="0 0 4px 0"),
        )
        self.preset.add_class("falloff-warp-preset")
        self.preset.observe(self._on_preset, names="value")
        self.add_button = W.Button(
            description="Add point",
            icon="plus",
            tooltip="Insert a control point in the widest gap",
            layout=W.Layout(width="110px"),
        )
        self.remove_button = W.Button(
            description="Remove point",
            icon="minus",
            tooltip="Remove the last dragged point (never an end point)",
            layout=W.Layout(width="130px"),
        )
        self.add_button.on_click(lambda _: self.add_point())
        self.remove_button.on_click(lambda _: self.remove_point())
        self.hint = W.HTML(layout=W.Layout(margin="0 0 0 8px"))
        self.widget = W.VBox(
            [
                W.HTML("<b>Warp curve</b>"),
                self.preset,
                self.figure,
                W.HBox([self.add_button, self.remove_button, self.hint]),
            ],
            layout=W.Layout(width="100%"),
        )
        self._refresh()

    # ------------------------------------------------------------------ state
    @property
    def editable(self) -> bool:
        """True when the curve's own points are the handles (B-spline and custom)."""
        return self.kind in _EDITABLE

    def handle_points(self) -> np.ndarray:
        """The draggable points shown, (k, 2): the curve's own, or points on a linear / cubic curve."""
        if self.editable:
            return self.points
        return np.c_[_PRESET_X, self.warp()(_PRESET_X)]

    def warp(self) -> Warp:
        """The curve as an engine :class:`Warp`."""
        if self.kind == "linear":
            return Warp.linear()
        if self.kind == "cubic":
            return Warp.cubic()
        return Warp(self.kind, self.points)

    def set_warp(self, warp: Warp) -> None:
        """Show ``warp`` (e.g. the active deformer's) without notifying ``on_change``."""
        self.kind = warp.kind
        self.points = np.array(warp.points, dtype=np.float64)
        self._syncing = True
        try:
            self.preset.value = warp.kind
        finally:
            self._syncing = False
        self._refresh()

    def set_enabled(self, enabled: bool) -> None:
        """Grey out the editor (a locked deformer, or none)."""
        self.preset.disabled = not enabled
        self.add_button.disabled = not enabled  # on linear / cubic it starts a custom curve
        self.remove_button.disabled = not (enabled and self.editable and len(self.points) > 2)
        self.handles.enable_move = bool(enabled)

    def set_preset(self, kind: str, notify: bool = True) -> None:
        """Switch to a preset curve with its default control points."""
        self.kind = kind
        self.points = Warp.default_points(kind).astype(np.float64)
        self.last_touched = None
        self._refresh()
        if notify:
            self._emit(True)

    def add_point(self) -> None:
        """Insert a point on the curve in the widest x gap (linear/cubic become custom)."""
        w = self.warp()
        if not self.editable:
            self.kind = "custom"
            self.points = np.array([[0.0, 0.0], [0.5, float(w(0.5))], [1.0, 1.0]])
            self._sync_preset()
        else:
            p = self.points
            gaps = np.diff(p[:, 0])
            i = int(np.argmax(gaps))
            x = 0.5 * (p[i, 0] + p[i + 1, 0])
            y = float(w(x)) if self.kind == "custom" else 0.5 * (p[i, 1] + p[i + 1, 1])
            self.points = np.insert(p, i + 1, [x, y], axis=0)
            self.last_touched = i + 1
        self._refresh()
        self._emit(True)

    def remove_point(self, index: int | None = None) -> None:
        """Remove an inner point (the last dragged one by default, else the middle one)."""
        p = self.points
        if not self.editable or len(p) <= 2 or (self.kind == "bspline" and len(p) <= 2):
            self.hint.value = "<i>no inner point to remove</i>"
            return
        if index is None:
            index = self.last_touched if self.last_touched is not None else len(p) // 2
        index = int(np.clip(index, 1, len(p) - 2))
        self.points = np.delete(p, index, axis=0)
        self.last_touched = None
        self._refresh()
        self._emit(True)

    def drag_point(self, index: int, x: float, y: float, final: bool = True) -> None:
        """Move control point ``index`` (what a mouse drag does; also for scripts and tests)."""
        self._make_editable()
        p = self.points.copy()
        p[index] = (x, y)
        self.points = sanitize_points(p, self.kind, moved=index)
        self.last_touched = index
        self._refresh()
        self._emit(final)

    def _make_editable(self) -> None:
        """A linear or cubic curve becomes a custom one through its shown points (a drag started)."""
        if not self.editable:
            self.points = self.handle_points()
            self.kind = "custom"
            self._sync_preset()

    # ------------------------------------------------------------------ view
    def _sync_preset(self) -> None:
        self._syncing = True
        try:
            self.preset.value = self.kind
        finally:
            self._syncing = False

    def _refresh(self) -> None:
        grid = np.linspace(0.0, 1.0, _SAMPLES)
        try:
            y = self.warp()(grid)
            self.hint.value = ""
        except WarpError as exc:
            y = grid
            self.hint.value = f"<span style='color:#b00'>{exc}</span>"
        self._syncing = True
        try:
            with self.line.hold_sync():
                self.line.x, self.line.y = grid, y
            with self.handles.hold_sync():
                h = self.handle_points()
                self.handles.x, self.handles.y = h[:, 0], h[:, 1]
            with self.polygon.hold_sync():
                if self.kind == "bspline":
                    self.polygon.x, self.polygon.y = self.points[:, 0], self.points[:, 1]
                else:
                    self.polygon.x, self.polygon.y = np.array([]), np.array([])
        finally:
            self._syncing = False
        self.add_button.disabled = False
        self.remove_button.disabled = not (self.editable and len(self.points) > 2)

    def _emit(self, final: bool) -> None:
        if self.on_change is not None:
            self.on_change(self.warp(), final)

    def _on_preset(self, change: dict) -> None:
        if not self._syncing:
            self.set_preset(change["new"])

    def _on_drag_start(self, _mark: Any, event: dict) -> None:
        idx = event.get("index")
        if idx is not None:
            self.last_touched = int(idx)

    def _on_drag(self, change: dict) -> None:
        if self._syncing:
            return
        x = np.asarray(self.handles.x, dtype=np.float64)
        y = np.asarray(self.handles.y, dtype=np.float64)
        shown = self.handle_points()
        if x.shape != y.shape or len(x) != len(shown):
            return
        synced = np.c_[x, y]
        t = self.last_touched
        if t is not None and 0 <= t < len(shown):
            # The sync is a round trip behind the drag events: it still holds the neighbours the
            # kernel has since pushed. Only the dragged point's position is news; where that is
            # where the point already is, the sync says nothing (its neighbours are stale).
            if np.any(np.abs(synced[t] - shown[t]) > 1e-12):
                new = shown.copy()
                new[t] = synced[t]
                self._drag_to(new)
        else:
            self._drag_to(synced)

    def _on_drag_event(self, _mark: Any, event: dict) -> None:
        """A drag step: point ``event["index"]`` is at ``event["point"]`` (data coordinates)."""
        point, idx = event.get("point") or {}, event.get("index")
        if idx is None or "x" not in point or "y" not in point:
            return
        new = self.handle_points().copy()
        if 0 <= int(idx) < len(new):
            new[int(idx)] = (float(point["x"]), float(point["y"]))
            self._drag_to(new)

    def _drag_to(self, new: np.ndarray) -> None:
        """The shown points were dragged to ``new`` (k, 2): update the curve and the weights."""
        shown = self.handle_points()
        if len(new) != len(shown):
            return
        moved = np.flatnonzero(np.any(np.abs(new - shown) > 1e-12, axis=1))
        if not moved.size:
            return
        converted = not self.editable
        self._make_editable()
        self.last_touched = int(moved[0])
        clean = sanitize_points(new, self.kind, moved=self.last_touched)
        self.points = clean
        if converted or not np.allclose(clean, new):
            self._refresh()
        else:
            grid = np.linspace(0.0, 1.0, _SAMPLES)
            self._syncing = True
            try:
                self.line.y = self.warp()(grid)
                if self.kind == "bspline":
                    with self.polygon.hold_sync():
                        self.polygon.x, self.polygon.y = clean[:, 0], clean[:, 1]
            finally:
                self._syncing = False
        self._emit(False)

    def end_drag(self) -> None:
        """The mouse was released: report the curve as final (the drag's one undo step)."""
        self._emit(True)

    def _on_drag_end(self, _mark: Any, event: dict) -> None:
        self.end_drag()
