"""Mouse gestures on the viewport: the pointer state machine, and an undo step that spans events.

The viewport's pickers report mouse down / move / up / leave as NDC positions (see
:mod:`.viewport`). :class:`Gestures` turns them into the editor's actions: a brush stroke (one
undo step, dabs filled in along fast drags), a marquee or lasso, a sphere or box click, a pivot
placement and the hover readout. Every pick is made on the surface *as displayed* (the deformed
positions in the Deformed display) and mapped back to the rest mesh, so a stroke lands where the
user sees it.
"""

from __future__ import annotations

import threading
import time
from contextlib import ExitStack
from typing import TYPE_CHECKING, Any

import numpy as np
from falloff.engine import Mesh
from falloff.engine import paint as P
from falloff.engine import selection as S

if TYPE_CHECKING:
    from .editor import WeightEditor

SENTINEL_UV = [-1.0, -1.0]
#: Brush-like tools: a marker follows the mouse.
_CURSOR_TOOLS = ("brush", "sphere", "box", "pivot")


class SpanEdit:
    """One undo step that spans several events: a stroke, a curve drag, a slider drag.

    ``open(label)`` starts a ``rig.transaction(label)`` (kept open in an :class:`ExitStack`) unless
    one with that label is open; ``commit()`` ends it (the Rig records one step and tells its
    observers); ``commit_later(s)`` commits after ``s`` seconds without another ``open``.
    """

    def __init__(self, rig: Any, lock: Any, on_error: Any) -> None:
        self.rig = rig
        self.lock = lock
        self.on_error = on_error
        self.label: str | None = None
        self._stack: ExitStack | None = None
        self._timer: threading.Timer | None = None

    @property
    def active(self) -> bool:
        """True while a span is open."""
        return self._stack is not None

    def open(self, label: str) -> None:
        """Open a rig transaction named ``label`` (an open span with the same label goes on)."""
        with self.lock:
            if self._stack is not None and self.label == label:
                return
            self.commit()
            stack = ExitStack()
            stack.enter_context(self.rig.transaction(label))
            self._stack, self.label = stack, label

    def commit(self) -> None:
        """Close the open span: its edits become one undo step (errors go to ``on_error``)."""
        with self.lock:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            stack, self._stack, self.label = self._stack, None, None
            if stack is not None:
                try:
                    stack.close()
                except Exception as exc:  # noqa: BLE001 - show, stay usable
                    self.on_error(exc)

    def commit_later(self, seconds: float) -> None:
        """Commit after ``seconds``; a later call restarts the wait, so quick edits stay one step."""
        if self._timer is not None:
            self._timer.cancel()
        self._timer = threading.Timer(seconds, self.commit)
        self._timer.daemon = True
        self._timer.start()


class Gestures:
    """The pointer state machine of one editor (button state, the shape being drawn, the last dab)."""

    def __init__(self, editor: WeightEditor) -> None:
        self.ed = editor
        self.button_down = False
        self.shape: list[np.ndarray] = []
        self.last_dab: np.ndarray | None = None
        self.stroke_samples = 0
        #: positions currently drawn (None: the rest mesh) and a Mesh of them for picking
        self._shown: np.ndarray | None = None
        self._shown_mesh: Mesh | None = None
        vp = editor.viewport
        vp.screen_down.observe(self._safe(self.on_down), names="uv")
        vp.screen_move.observe(self._safe(self.on_move), names="uv")
        vp.screen_up.observe(self._safe(self.on_up), names="uv")
        vp.screen_leave.observe(self._safe(self.on_leave), names="uv")

    def _safe(self, handler: Any) -> Any:
        def run(change: dict) -> None:
            try:
                handler(change)
            except Exception as exc:  # noqa: BLE001 - the editor must stay usable
                self.ed._show_error(exc)

        return run

    # ------------------------------------------------------------------ the displayed surface
    def set_shown(self, positions: np.ndarray | None) -> None:
        """The vertex positions now drawn (None: the rest mesh); picks are made on them."""
        with self.ed.lock:
            self._shown = None if positions is None else np.asarray(positions, dtype=np.float64)
            self._shown_mesh = None

    def shown_mesh(self) -> Mesh:
        """The surface as displayed (the rest mesh unless deformed)."""
        if self._shown is None:
            return self.ed.display_mesh
        if self._shown_mesh is None:
            self._shown_mesh = Mesh(self._shown, self.ed.display_mesh.faces, name="shown")
        return self._shown_mesh

    def pick(self, ndc: np.ndarray) -> tuple[int, np.ndarray, np.ndarray] | None:
        """The surface under the mouse: ``(face, rest point, displayed point)``, or None."""
        with self.ed.lock:
            mesh = self.shown_mesh()
            rest_mesh = self.ed.display_mesh  # the mesh, or a parametric model's tessellation
            hit = self.ed._pick(ndc) if mesh is rest_mesh else S.pick(mesh, self.ed.viewport.view_projection(), ndc)
            if hit is None:
                return None
            face, shown = hit
            rest = shown if self._shown is None else P.to_rest(rest_mesh, self._shown, face, shown)
            return face, np.asarray(rest, dtype=np.float64), np.asarray(shown, dtype=np.float64)

    # ------------------------------------------------------------------ pointer events
    def on_down(self, change: dict) -> None:
        """Pointer pressed at ``change["new"]`` (u, v on the screen plane): start a stroke, pick or drag."""
        uv = change["new"]
        if list(uv) == SENTINEL_UV:
            return
        ed = self.ed
        ed.events.append((time.perf_counter(), "down"))
        ed.viewport.screen_down.uv = SENTINEL_UV  # so an identical next click still reports
        self.button_down = True
        if ed.mode != "paint":
            return
        ndc = ed.viewport.uv_to_ndc(uv)
        if ed.tool in ("marquee", "lasso"):
            self.shape = [ndc]
            return
        if ed.tool == "pivot":
            ed.place_pivot(ndc)
            return
        if ed.tool == "brush":  # a stroke may start off the mesh and paint once it reaches it
            ed.span.open("brush stroke")
            self.stroke_samples = 0
            self.last_dab = None
        hit = self.pick(ndc)
        if hit is None:
            return
        face, point, shown = hit
        if ed.tool == "brush":
            self.last_dab = point
            self._dab(point, face)
        elif ed.tool in ("sphere", "box"):
            ed.viewport.show_marker(ed.tool, shown, float(ed.radius.value))
            ed.select_primitive(ed.tool, point)

    def on_move(self, change: dict) -> None:
        """Pointer moved: extend the stroke, drag or hover readout."""
        uv = change["new"]
        if list(uv) == SENTINEL_UV:
            return
        ed = self.ed
        ndc = ed.viewport.uv_to_ndc(uv)
        painting = self.button_down and ed.mode == "paint"
        if painting and ed.tool in ("marquee", "lasso"):
            if not self.shape:
                return
            if ed.tool == "marquee":
                a = self.shape[0]
                self.shape = [a, ndc]
                ed.viewport.set_outline(np.array([a, [ndc[0], a[1]], ndc, [a[0], ndc[1]]]))
            elif np.linalg.norm(ndc - self.shape[-1]) > 0.01:
                self.shape.append(ndc)
                ed.viewport.set_outline(np.array(self.shape), closed=False)
            return
        hit = self.pick(ndc)
        if hit is None:
            ed.viewport.show_hover(None)
            return
        face, point, shown = hit
        if ed.mode == "paint" and ed.tool in _CURSOR_TOOLS:
            kind = "box" if ed.tool == "box" else "sphere"
            size = float(ed.radius.value) if ed.tool != "pivot" else 0.01 * ed.viewport.scale
            ed.viewport.show_marker(kind, shown, size, locked=ed.active_locked())
        if painting and ed.tool == "brush" and ed.span.active:
            self._stroke_to(point, face)
        ed._hover(shown, face)

    def on_up(self, change: dict) -> None:
        """Pointer released: end the stroke or drag and commit its undo step."""
        uv = change["new"]
        if list(uv) == SENTINEL_UV:
            return
        ed = self.ed
        ed.events.append((time.perf_counter(), "up"))
        ed.viewport.screen_up.uv = SENTINEL_UV
        self.button_down = False
        if ed.mode != "paint":
            return
        ndc = ed.viewport.uv_to_ndc(uv)
        if ed.tool == "brush":
            self.last_dab = None
            ed.span.commit()
        elif ed.tool == "marquee" and self.shape:
            a = self.shape[0]
            self.shape = []
            ed.viewport.set_outline(None)
            if np.all(np.abs(ndc - a) > 1e-3):
                ed.select_marquee(a, ndc)
        elif ed.tool == "lasso" and self.shape:
            poly = np.array(self.shape + [ndc])
            self.shape = []
            ed.viewport.set_outline(None)
            if len(poly) >= 3:
                ed.select_lasso(poly)

    def on_leave(self, change: dict) -> None:
        """The mouse left the canvas: a brush stroke ends (its release may happen outside)."""
        if list(change["new"]) == SENTINEL_UV:
            return
        ed = self.ed
        ed.viewport.screen_leave.uv = SENTINEL_UV
        ed.viewport.show_hover(None)
        if ed.tool in _CURSOR_TOOLS:
            ed.viewport.show_marker(None)
        if self.button_down and ed.tool == "brush":
            self.button_down = False
            self.last_dab = None
            ed.span.commit()

    def end(self) -> None:
        """Drop the gesture in progress (a tool or mode switch)."""
        self.button_down = False
        self.shape = []
        self.ed.viewport.set_outline(None)
        self.ed.span.commit()

    # ------------------------------------------------------------------ strokes
    def _dab(self, point: Any, face: int | None) -> None:
        self.stroke_samples += 1
        self.ed.stroke_samples = self.stroke_samples
        self.ed.events.append((time.perf_counter(), "dab"))
        self.ed.paint_at(point, face)

    def _stroke_to(self, point: np.ndarray, face: int) -> None:
        """Dab along the segment from the last dab, so a fast drag leaves no gaps."""
        r = float(self.ed.radius.value)
        last = self.last_dab
        if last is not None:
            gap = float(np.linalg.norm(point - last))
            steps = min(int(gap / (0.5 * r)), 16)
            for k in range(1, steps + 1):
                self._dab(last + (point - last) * (k / (steps + 1)), None)
        self.last_dab = point
        self._dab(point, face)
