"""``WeightEditor``: paint focal and falloff regions on a mesh, edit the warp, see the weights live.

The editor is a view and a controller of a :class:`falloff.engine.Rig`: every tool calls a Rig
method or an :mod:`falloff.engine.paint` function (so it is undoable and a script can do the
same), and the view redraws from the Rig's state whenever the Rig reports a change. Its rooms:
:mod:`.layout` builds the widgets, :mod:`.gestures` is the mouse state machine, :mod:`.view`
turns the model into colours, readout and status, :mod:`.pose` shows and sets the control,
:mod:`.keys` has the shortcuts. Mouse handlers only change state; colours are recomputed on one
background worker that always takes the newest state (:mod:`.scheduler`).
"""

from __future__ import annotations

import collections
import os
import threading
import time
from typing import Any

import ipywidgets as W
import numpy as np
from falloff.engine import Deformer, FalloffError, Mesh, NurbsSurface, Rig, SplineCurve, Warp
from falloff.engine import paint as P
from falloff.engine import selection as S

from . import colors as C
from . import layout
from .actions import DeformerActions, PaintActions, PoseActions
from .autosave import Autosave
from .curve import WarpCurveEditor
from .gestures import Gestures, SpanEdit
from .keys import Keyboard, ResizeGrip
from .netview import NetView
from .panel import DeformerPanel
from .pose import PosePanel
from .redraw import Redraw
from .scheduler import Coalescer
from .state import EditorState
from .view import View
from .viewport import DRAW_FACES, Viewport

DISPLAYS, TOOLS, HELP = layout.DISPLAYS, layout.TOOLS, layout.HELP


def _as_rig(model: Any) -> Rig:
    if isinstance(model, Rig):
        return model
    # a rig the editor makes itself anchors: with one deformer the remainder keeps the rest pose
    if isinstance(model, NurbsSurface | SplineCurve):
        return Rig(model, blend="anchor")
    if isinstance(model, str | os.PathLike) and os.fspath(model).lower().endswith(".3dm"):
        return Rig(model, blend="anchor")  # a Rhino file: its first surface (or curve), weighed on its CVs
    if isinstance(model, str | os.PathLike):
        bar = layout.OpeningBar(f"Opening {os.path.basename(os.fspath(model))}")
        try:
            mesh = Mesh.load(model)
            bar.step(0.8)
            return Rig(mesh, blend="anchor")
        finally:
            bar.close()
    mesh = Mesh.coerce(model)
    if mesh is not None:
        return Rig(mesh, blend="anchor")
    raise TypeError(
        "WeightEditor needs a Rig, a Mesh, a NurbsSurface, a SplineCurve or a mesh / .3dm file path, "
        f"got {type(model).__name__}"
    )


class WeightEditor(DeformerActions, PaintActions, PoseActions, Redraw, EditorState, W.VBox):
    """A notebook widget that edits a Rig's deformers with the mouse and the keyboard.

    Parameters
    ----------
    model : Rig, Mesh or path
        What to edit. A Mesh or a path gets a new Rig (blend "anchor") with one deformer.
    width, height : int
        Viewport size in pixels (the grip under the viewport resizes it too).
    autosave : path, optional
        Save the project there shortly after every change (:class:`falloff.widget.autosave.Autosave`).
    autosave_delay, autosave_max_delay : float
        Seconds of quiet before an autosave, and the longest a change stays unsaved.
    antialias : bool
        Smooth edges. Off by default: without a GPU (WebGL on the CPU) it doubles each frame.
    view : (3,) direction
        Where the camera looks from (towards the mesh's centre) at the start and on Reset view.
    symmetry : "x", "y", "z" or None
        Mirror every edit across the mesh's centre plane normal to that axis (toggle: X key).
    draw_faces : int or None
        Draw at most about this many triangles (default 250,000): a larger mesh is drawn with a
        level of detail made of its own vertices (a CPU-rendered frame costs its triangle count);
        painting, picking and the weights still use every vertex. None draws every face.

    Attributes
    ----------
    rig : Rig
        The model; edit it from code too, the editor follows.
    active : str or None
        The deformer being painted.
    mode, tool, target, op, display, brush : str
        The editor's state, traitlets linked to their buttons (:mod:`.state`): set them (the
        toolbar follows; a value the editor lacks raises ``EditorStateError``) or call ``set_*``.
    brush_value, brush_strength, brush_softness : float
        The weight brushes' value, strength and soft edge, in [0, 1].
    symmetry : str or None
        The mirror axis ("x", "y", "z") or None; the Symmetry button follows.

    Examples
    --------
    >>> editor = WeightEditor("data/meshes/homer.obj", symmetry="x")
    >>> editor.set_brush("smooth"); editor.brush_strength = 0.3
    >>> editor.rig.weights()        # (n_vertices, n_deformers)
    """

    TOOLS = TOOLS

    def __init__(
        self,
        model: Any,
        *,
        width: int = 640,
        height: int = 500,
        autosave: str | os.PathLike[str] | None = None,
        autosave_delay: float = 2.0,
        autosave_max_delay: float = 10.0,
        antialias: bool = False,
        view: Any = (0.0, 0.0, 1.0),
        symmetry: str | None = None,
        draw_faces: int | None = DRAW_FACES,
    ) -> None:
        self.rig = _as_rig(model)
        if len(self.rig) == 0:
            fresh = not (self.rig.can_undo or self.rig.can_redo)
            self.rig.add(Deformer("deformer1"))
            if fresh:  # the editor's starting deformer is not an edit to undo
                self.rig.clear_history()
        self.mesh = self.rig.mesh  # what the weights live on: the mesh, or the model's control points
        # A parametric model shows as its evaluated surface with the control net over it (netview.py).
        self.net_view = NetView(self.rig) if self.rig.is_parametric else None
        #: the triangle mesh drawn and picked at rest (the mesh itself, or the model's tessellation)
        self.display_mesh = self.mesh if self.net_view is None else self.net_view.mesh
        self.active: str | None = self.rig.names[0] if len(self.rig) else None
        self.lock = threading.RLock()
        self.worker = Coalescer(on_error=self._show_error, lock=self.lock)
        self.span = SpanEdit(self.rig, self.lock, self._show_error)
        self.gradations = True
        self.last_recompute_ms: float | None = None
        self.last_error: str | None = None
        self.stroke_samples = 0
        self.draws = 0
        self._hover_vertex: int | None = None
        self._axis = "x"  # the Symmetry button's axis (the last one set)
        #: (time.perf_counter(), event) of the last mouse events and redraws, for diagnostics
        self.events: collections.deque = collections.deque(maxlen=400)
        self.viewport = Viewport(
            self.display_mesh, width=width, height=height, antialias=antialias, view=view, max_faces=draw_faces
        )
        if self.net_view is not None:
            self.net_view.attach(self.viewport)
        self.view = View(self)
        self.curve = WarpCurveEditor(on_change=self._on_warp_change)
        self.panel = DeformerPanel(self)
        self.pose = PosePanel(float(self.mesh.scale) or 1.0, self._on_pose, self.reset_pose)
        children = layout.build(self)
        super().__init__(children=children, layout=W.Layout(width="100%"))
        self.add_class("falloff-editor")
        self.gestures = Gestures(self)
        self._wire()
        self.keyboard = Keyboard(self)
        self.grip_drag = ResizeGrip(self)
        self._unsubscribe = self.rig.observe(self._on_rig_change)
        self.autosave: Autosave | None = None
        if autosave is not None:
            self.autosave = Autosave(
                self.rig,
                autosave,
                delay=autosave_delay,
                max_delay=autosave_max_delay,
                lock=self.lock,
                on_error=self._show_error,
                on_save=lambda path: self._note(f"autosaved {time.strftime('%H:%M:%S')}"),
            )
        if symmetry:
            self.set_symmetry(symmetry)
        self._sync_from_rig()
        self.request_recompute(first=True)

    def _wire(self) -> None:
        """Link the state traits to their buttons and observe them."""
        for trait, w in (
            ("mode", self.mode_buttons),
            ("tool", self.tool_buttons),
            ("target", self.target_buttons),
            ("op", self.op_buttons),
            ("display", self.display_buttons),
            ("brush", self.brush_buttons),
            ("brush_value", self.value_slider),
            ("brush_strength", self.strength_slider),
            ("brush_softness", self.softness_slider),
        ):
            W.link((w, "value"), (self, trait))
        self.observe(lambda c: self._on_mode(c["new"]), names="mode")
        self.observe(lambda c: self._on_tool(c["new"]), names="tool")
        self.observe(lambda c: self._on_display(c["new"]), names="display")
        self.observe(lambda c: self._on_brush(c["new"]), names="brush")
        self.observe(lambda c: self._update_status(), names=["target", "op", "brush_strength"])
        self.gradations_box.observe(lambda c: self.set_gradations(c["new"]), names="value")
        self.wire_box.observe(lambda c: self.viewport.set_wireframe(c["new"]), names="value")
        self.radius.observe(lambda c: self._show_radius(), names="value")
        self.observe(lambda c: self._on_symmetry(c["new"]), names="symmetry")
        self.symmetry_button.observe(lambda c: self.set_symmetry(self._axis if c["new"] else None), names="value")
        self._show_radius()

    # ================================================================== controller: state
    def set_mode(self, mode: str) -> None:
        """ "orbit" (drag orbits, never paints) or "paint" (drag paints, orbit is off)."""
        self.mode = mode

    def _on_mode(self, mode: str) -> None:
        self.gestures.end()
        self.viewport.set_orbit(mode == "orbit")
        if mode == "orbit":
            self.viewport.show_marker(None)
        self._update_status()

    def set_tool(self, tool: str) -> None:
        """ "brush", "marquee", "lasso", "sphere", "box" or "pivot"."""
        self.tool = tool

    def _on_tool(self, tool: str) -> None:
        self.gestures.end()
        if tool not in ("brush", "sphere", "box", "pivot"):
            self.viewport.show_marker(None)
        self.request_recompute()  # the pivot tool shows the joint in every display
        self._update_status()

    def set_brush(self, brush: str) -> None:
        """ "regions" (paint the regions) or a weight brush: "value", "add" or "smooth"."""
        if brush not in P.BRUSHES:
            self._show_error(ValueError(f"brush must be one of {', '.join(P.BRUSHES)}, got {brush!r}"))
            return
        self.brush = brush

    def _on_brush(self, brush: str) -> None:
        self.weight_row.layout.display = "none" if brush == "regions" else "flex"
        if brush != "regions" and self.tool != "brush":
            self.tool = "brush"
        self._update_status()

    def set_display(self, display: str) -> None:
        """ "regions", "weights", "blend" or "deformed"."""
        self.display = display

    def _on_display(self, display: str) -> None:
        self.span.commit()
        self.pose.widget.layout.display = "flex" if display == "deformed" else "none"
        self._sync_pose()
        self.request_recompute()

    def set_gradations(self, on: bool) -> None:
        """Show (True) or hide the weight gradation bands, keeping the checkbox in step."""
        self.gradations = bool(on)
        if self.gradations_box.value != self.gradations:
            self.gradations_box.value = self.gradations
        self.request_recompute()

    def set_symmetry(self, axis: str | None) -> None:
        """Mirror every edit across the centre plane normal to ``axis`` ("x", "y", "z"; None: off).

        Like ``editor.symmetry = axis``, but a bad axis shows its error in the status line
        instead of raising, and the Symmetry button stays as it was.
        """
        try:
            self.symmetry = axis or None
        except FalloffError as exc:
            self._show_error(exc)
        self.symmetry_button.value = bool(self.symmetry)

    def _on_symmetry(self, axis: str | None) -> None:
        if axis:
            self._axis = axis
            self.symmetry_button.description = f"Symmetry {axis.upper()}"
            self._note(self.rig.mirror(axis).describe())
        self.symmetry_button.value = bool(axis)
        self._update_status()

    def mirror(self) -> Any:
        """The mesh's :class:`~falloff.engine.symmetry.Mirror` when symmetry is on, else None."""
        return self.rig.mirror(self.symmetry) if self.symmetry else None

    def active_locked(self) -> bool:
        """True when the active deformer is locked (strokes are refused)."""
        return self.active is not None and self.active in self.rig and self.rig.is_locked(self.active)

    def resize(self, width: int, height: int) -> None:
        """Resize the viewport (pixels)."""
        self.viewport.resize(width, height)
        self.left.layout.width = f"{self.viewport.width + 8}px"

    def _show_radius(self) -> None:
        r = float(self.radius.value)
        share = 100.0 * r / (float(self.mesh.scale) or 1.0)
        self.radius_label.value = (
            "<span style='font-size:12px;color:#555;white-space:nowrap' "
            "title='mesh units; share of the mesh size (bounding-box diagonal)'>"
            f"{r:.3g} units · {share:.1f} % of size</span>"
        )
        self._update_status()

    def reset_view(self) -> None:
        """Frame the whole mesh again from the start direction."""
        self.viewport.reset_view()

    def frame(self) -> None:
        """Frame the active deformer's regions (the whole mesh when it has none), keeping the view direction."""
        d = self.rig[self.active] if self.active in self.rig else None
        idx = np.union1d(d.focal, d.falloff) if d is not None else np.zeros(0, np.int64)
        if self.net_view is not None:
            pts = self.net_view.shown_cvs().vertices
        else:
            pts = self.gestures._shown if self.gestures._shown is not None else self.mesh.vertices
        self.viewport.frame(pts[idx] if len(idx) >= 2 else pts)

    def wait(self, timeout: float = 60.0) -> bool:
        """Block until every pending recompute has been drawn (for scripts and tests)."""
        return self.worker.wait(timeout)

    def close(self) -> None:
        """Stop the worker and close the widget (pending edits are committed)."""
        if not hasattr(self, "worker"):  # __init__ failed
            return super().close()
        self.span.commit()
        self._unsubscribe()
        if self.autosave is not None:
            self.autosave.close()
        self.worker.close()
        super().close()

    # ================================================================== warp curve
    def _on_warp_change(self, warp: Warp, final: bool) -> None:
        try:
            if self.active is None:
                return
            if not final:
                self.span.open("warp curve")
            with self.lock:
                self._guard(lambda: self.rig.set_warp(self.active, warp))
            if self.span.active:
                self.request_recompute()
                self._refresh_readout()  # inside the drag the rig tells nobody: refresh here
            if final:
                self.span.commit()
        except Exception as exc:  # noqa: BLE001 - the editor must stay usable
            self._show_error(exc)

    # ================================================================== status
    def _progress(self, value: float | None, label: str | None = None) -> None:
        p = self.progress
        if value is None:
            p.layout.visibility = "hidden"
            return
        p.value = float(value)
        if label:
            p.description = label
        p.layout.visibility = "visible"

    def _guard(self, fn: Any, default: Any = None) -> Any:
        """Run a model edit; a user error shows in the status line instead of raising."""
        try:
            return fn()
        except (FalloffError, ValueError, KeyError) as exc:
            self._show_error(exc)
            return default

    def _show_error(self, exc: BaseException) -> None:
        self.last_error = f"{type(exc).__name__}: {exc}"
        self._progress(None)
        self._update_status()

    def _note(self, note: str) -> None:
        self.view.set_note(note)
        self._update_status()

    def _pick(self, ndc: np.ndarray) -> tuple[int, np.ndarray] | None:
        """The rest surface under the mouse, ray cast in Python through the synced camera."""
        return S.pick(self.display_mesh, self.viewport.view_projection(), ndc)

    def size_text(self) -> str:
        """'n vertices, m faces', or what the parametric model is (for the title)."""
        if self.net_view is None:
            return f"{self.mesh.n_vertices:,} vertices, {self.mesh.n_faces:,} faces"
        model = self.rig.model
        if self.net_view.is_surface:
            nu, nv = model.shape
            return f"NURBS surface, {nu} x {nv} control points, degree {model.degree}"
        return f"spline curve, {model.n_points} control points, degree {model.degree}"

    def point_name(self, vertex: int) -> str:
        """'vertex 12', or 'CV (3, 4)' on a parametric model (readout)."""
        return f"vertex {vertex}" if self.net_view is None else self.net_view.label(vertex)

    def _update_status(self) -> None:
        if not hasattr(self, "status"):
            return
        rig = self.rig
        self.legend.value = (
            "<span style='font-size:12px;color:#444'>"
            + C.legend_html(self.display, rig.names, rig.colors, rig.hidden)
            + "</span>"
        )
        self.status.value = self.view.status_html()
        self.undo_button.disabled = not rig.can_undo and not self.span.active
        self.redo_button.disabled = not rig.can_redo
