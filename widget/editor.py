"""``WeightEditor``: paint focal and falloff regions on a mesh, edit the warp, see the weights live.

The editor is a view and a controller of a :class:`falloff.engine.Rig`: every tool calls a Rig
method (so it is undoable and a script can do the same), and the view redraws from the Rig's
state whenever the Rig reports a change. Mouse handlers only change state; weights and colors are
recomputed on one background worker that always takes the newest state (:mod:`.scheduler`), so a
fast drag never queues stale work.
"""

from __future__ import annotations

import collections
import os
import threading
import time
from typing import Any

import ipywidgets as W
import numpy as np
from falloff.engine import Deformer, FalloffError, Mesh, Rig, Warp
from falloff.engine import selection as S

from . import colors as C
from . import tools
from .autosave import Autosave
from .curve import WarpCurveEditor
from .panel import DeformerPanel
from .scheduler import Coalescer
from .viewport import Viewport

DISPLAYS = (("Regions", "regions"), ("Weights", "weights"), ("Blend", "blend"), ("Deformed", "deformed"))
TOOLS = (("Brush", "brush"), ("Marquee", "marquee"), ("Lasso", "lasso"), ("Sphere", "sphere"), ("Box", "box"))
_SENTINEL_UV = [-1.0, -1.0]
#: A slider edit of a control stays one undo step while the user keeps moving it (seconds).
_IDLE_COMMIT_S = 1.0

_CSS = """
<style>
.falloff-editor { font-family: var(--jp-ui-font-family, sans-serif); }
.falloff-editor .falloff-title { font-size: 15px; font-weight: 600; }
.falloff-editor .falloff-status { font-size: 12px; color: #333; }
.falloff-editor .falloff-readout { font-family: var(--jp-code-font-family, monospace); font-size: 12px; }
.falloff-editor .falloff-viewport { border: 1px solid #c8ccd2; border-radius: 3px; }
</style>
"""


def _safe(handler: Any) -> Any:
    """Wrap a widget event handler: an unexpected error shows in the status line, nothing breaks."""

    def run(self: WeightEditor, *args: Any, **kwargs: Any) -> Any:
        try:
            return handler(self, *args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - the editor must stay usable
            self._show_error(exc)
            return None

    run.__name__ = handler.__name__
    run.__doc__ = handler.__doc__
    return run


HELP = """
<div style='font-size:12px;line-height:1.5'>
<b>Orbit</b>: drag to turn the camera, wheel to zoom, right-drag to pan. <b>Paint</b>: drag on the mesh to
paint with the chosen tool; the camera stays still, so an orbit never paints.<br>
<b>Brush</b> paints every vertex within the radius <i>measured over the surface</i> (it does not bleed
through a lip into the other lip). <b>Marquee</b> / <b>Lasso</b>: drag a rectangle / draw a shape; only
vertices you can see are selected. <b>Sphere</b> / <b>Box</b>: click the surface to select what lies inside.<br>
<b>Focal</b> gets full weight, the weight fades to 0 across <b>Falloff</b>, <b>Erase</b> makes vertices
unaffected. A Falloff stroke never eats the focal region. Grow / Shrink / Invert / Clear act on the
target region. Each stroke, drag or click is one <b>Undo</b> step.<br>
<b>Weights</b> shows the active deformer (0 light, 1 dark); <b>Blend</b> every deformer in its color
(untick Gradations to see where they overlap); <b>Deformed</b> moves the active deformer's control
with the sliders. Hover the mesh for D_focal, D_falloff and W = D_falloff / (D_focal + D_falloff),
before and after the warp curve.
</div>
"""


class _OpeningBar:
    """A progress bar shown in the notebook while a mesh file is read (before the editor exists)."""

    def __init__(self, label: str) -> None:
        self.bar = None
        try:
            from IPython import get_ipython
            from IPython.display import display

            if get_ipython() is not None and hasattr(get_ipython(), "kernel"):
                self.bar = W.FloatProgress(
                    value=0.1,
                    min=0.0,
                    max=1.0,
                    description=label,
                    bar_style="info",
                    style={"description_width": "initial"},
                    layout=W.Layout(width="420px"),
                )
                self.handle = display(self.bar, display_id=True)
        except Exception:  # noqa: BLE001 - no notebook: no bar
            self.bar = None

    def step(self, value: float) -> None:
        if self.bar is not None:
            self.bar.value = value

    def close(self) -> None:
        if self.bar is not None:
            # Blank the output first: Voila draws outputs after the cell ran, and a closed widget left
            # in them shows as "Error displaying widget: model not found".
            from IPython.display import HTML

            self.handle.update(HTML(""))
            self.bar.close()


def _as_rig(model: Any) -> Rig:
    if isinstance(model, Rig):
        return model
    # a rig the editor makes itself anchors: with one deformer the remainder keeps the rest pose
    if isinstance(model, Mesh):
        return Rig(model, blend="anchor")
    if isinstance(model, str | os.PathLike):
        bar = _OpeningBar(f"Opening {os.path.basename(os.fspath(model))}")
        try:
            mesh = Mesh.load(model)
            bar.step(0.8)
            return Rig(mesh, blend="anchor")
        finally:
            bar.close()
    if hasattr(model, "vertices") and hasattr(model, "faces"):
        return Rig(Mesh.from_trimesh(model), blend="anchor")
    raise TypeError(f"WeightEditor needs a Rig, a Mesh or a mesh file path, got {type(model).__name__}")


class WeightEditor(W.VBox):
    """A notebook widget that edits a Rig's deformers with the mouse.

    Parameters
    ----------
    model : Rig, Mesh or path
        What to edit. A Mesh or a path gets a new Rig (blend "anchor") with one deformer.
    width, height : int
        Viewport size in pixels.
    autosave : path, optional
        Save the project there shortly after every change (atomic, locked; see
        :class:`falloff.widget.autosave.Autosave`), so a crashed kernel loses at most a few seconds.
    autosave_delay, autosave_max_delay : float
        Seconds of quiet before an autosave, and the longest a change stays unsaved.
    antialias : bool
        Smooth edges. Off by default: without a GPU (WebGL on the CPU) it doubles each frame.
    view : (3,) direction
        Where the camera looks from (towards the mesh's centre) at the start and on Reset view;
        default +Z. For the shipped cow, whose head points to -Z: ``view=(0.6, 0.3, -0.75)``.

    Attributes
    ----------
    rig : Rig
        The model; edit it from code too, the editor follows.
    active : str or None
        The deformer being painted.

    Examples
    --------
    >>> editor = WeightEditor("../shared/meshes/homer.obj")
    >>> editor                      # show it; paint with the mouse
    >>> editor.rig.weights()        # (n_vertices, n_deformers)
    """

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
    ) -> None:
        self.rig = _as_rig(model)
        if len(self.rig) == 0:
            fresh = not (self.rig.can_undo or self.rig.can_redo)
            self.rig.add(Deformer("deformer1"))
            if fresh:  # the editor's starting deformer is not an edit to undo
                self.rig.clear_history()
        self.mesh = self.rig.mesh
        self.active: str | None = self.rig.names[0] if len(self.rig) else None
        self.lock = threading.RLock()
        self.worker = Coalescer(on_error=self._show_error, lock=self.lock)
        self.mode = "orbit"
        self.tool = "brush"
        self.target = "focal"
        self.op = "add"
        self.display = "regions"
        self.gradations = True
        self.last_recompute_ms: float | None = None
        self.last_error: str | None = None
        self.stroke_samples = 0
        self.draws = 0
        self._txn: Any = None
        self._txn_label: str | None = None
        self._txn_timer: threading.Timer | None = None
        self._button_down = False
        self._shape: list[np.ndarray] = []
        self._rest_control: Any = None
        self._pose = np.zeros(6)
        self._eval_cache: dict[str, Any] = {}
        self._deformed_shown = False
        self._hover_vertex: int | None = None
        self._preview: np.ndarray | None = None
        #: (time.perf_counter(), event) of the last mouse events and redraws, for diagnostics
        self.events: collections.deque = collections.deque(maxlen=400)

        self.viewport = Viewport(self.mesh, width=width, height=height, antialias=antialias, view=view)
        self.curve = WarpCurveEditor(on_change=self._on_warp_change)
        self.panel = DeformerPanel(self)
        self._build()
        super().__init__(children=self._children, layout=W.Layout(width="100%"))
        self.add_class("falloff-editor")
        self._unsubscribe = self.rig.observe(self._on_rig_change)
        self.autosave: Autosave | None = None
        if autosave is not None:
            # Opt-in: a crashed kernel loses at most the last few seconds of painting.
            self.autosave = Autosave(
                self.rig,
                autosave,
                delay=autosave_delay,
                max_delay=autosave_max_delay,
                lock=self.lock,
                on_error=self._show_error,
                on_save=lambda path: self._update_status(note=f"autosaved {time.strftime('%H:%M:%S')}"),
            )
        self._sync_from_rig()
        self.request_recompute(first=True)

    # ================================================================== layout
    def _build(self) -> None:
        vp = self.viewport
        name = self.mesh.name or "mesh"
        self.title = W.HTML(
            f"{_CSS}<span class='falloff-title'>falloff · Weight Editor</span>"
            f"&nbsp;&nbsp;<span style='color:#666'>{name} — {self.mesh.n_vertices:,} vertices, "
            f"{self.mesh.n_faces:,} faces</span>"
        )
        self.mode_buttons = W.ToggleButtons(
            options=(("Orbit", "orbit"), ("Paint", "paint")),
            value="orbit",
            tooltips=["Drag to orbit, wheel to zoom (never paints)", "Drag to paint / select (orbit is off)"],
            style={"button_width": "64px"},
        )
        self.mode_buttons.add_class("falloff-mode")
        self.tool_buttons = W.ToggleButtons(
            options=TOOLS,
            value="brush",
            tooltips=[
                "Paint vertices within the radius, measured over the surface",
                "Drag a rectangle: selects the visible vertices inside",
                "Draw a free shape: selects the visible vertices inside",
                "Click the surface: selects the vertices inside a ball of the radius",
                "Click the surface: selects the vertices inside a cube of the radius",
            ],
            style={"button_width": "82px"},
        )
        self.tool_buttons.add_class("falloff-tool")
        scale = float(self.mesh.scale) or 1.0
        self.radius = W.FloatSlider(
            value=round(0.05 * scale, 4),
            min=round(0.005 * scale, 5),
            max=round(0.3 * scale, 4),
            step=round(0.001 * scale, 6),
            description="Radius",
            readout_format=".3g",
            continuous_update=False,
            style={"description_width": "48px"},
            layout=W.Layout(width="240px"),
        )
        self.target_buttons = W.ToggleButtons(
            options=(("Focal", "focal"), ("Falloff", "falloff"), ("Erase", "erase")),
            value="focal",
            tooltips=["Full weight (1)", "Weight falls from 1 to 0 across it", "Back to unaffected"],
            style={"button_width": "64px"},
        )
        self.target_buttons.add_class("falloff-target")
        self.op_buttons = W.ToggleButtons(
            options=(("Add", "add"), ("Subtract", "subtract")),
            value="add",
            tooltips=["Add the selection to the target region", "Remove the selection from it"],
            style={"button_width": "84px"},
        )
        self.op_buttons.add_class("falloff-op")

        def button(label: str, icon: str, tip: str, fn: Any, cls: str, width: str = "78px") -> W.Button:
            b = W.Button(description=label, icon=icon, tooltip=tip, layout=W.Layout(width=width))
            b.add_class(cls)
            b.on_click(lambda _: fn())
            return b

        self.grow_button = button("Grow", "expand", "Grow the target region by one ring", self.grow, "falloff-grow")
        self.shrink_button = button(
            "Shrink", "compress", "Shrink the target region by one ring", self.shrink, "falloff-shrink"
        )
        self.invert_button = button("Invert", "adjust", "Invert the target region", self.invert, "falloff-invert")
        self.clear_button = button("Clear", "eraser", "Empty the target region", self.clear, "falloff-clear")
        self.undo_button = button("Undo", "undo", "Undo the last edit", self.undo, "falloff-undo")
        self.redo_button = button("Redo", "repeat", "Redo", self.redo, "falloff-redo")
        self.display_buttons = W.ToggleButtons(
            options=DISPLAYS,
            value="regions",
            tooltips=[
                "Focal region red, falloff amber, unaffected gray",
                "The active deformer's weight: 0 lightest, 1 darkest",
                "Every deformer in its color, shaded by its weight, mixed where they overlap",
                "Move the active deformer's control with the sliders and see the deformation",
            ],
            style={"button_width": "88px"},
        )
        self.display_buttons.add_class("falloff-display")
        self.gradations_box = W.Checkbox(
            value=True,
            description="Gradations",
            indent=False,
            layout=W.Layout(width="110px"),
            tooltip="Off: flat colors show where influences overlap",
        )
        self.wire_box = W.Checkbox(value=False, description="Wireframe", indent=False, layout=W.Layout(width="100px"))
        self.reset_button = button(
            "Reset view", "crosshairs", "Frame the whole mesh", self.reset_view, "falloff-reset", width="116px"
        )
        # deformed-mode control sliders
        self.pose_sliders = []
        for label, lim, step in (
            ("Move X", scale / 4, scale / 1000),
            ("Move Y", scale / 4, scale / 1000),
            ("Move Z", scale / 4, scale / 1000),
            ("Rotate X", 180, 1),
            ("Rotate Y", 180, 1),
            ("Rotate Z", 180, 1),
        ):
            # fixed decimals: ".3g" showed the slider's float snapping as "-1.11e-16" at rest
            decimals = max(0, 3 - int(np.floor(np.log10(lim))))
            s = W.FloatSlider(
                value=0.0,
                min=-lim,
                max=lim,
                step=step,
                description=label,
                readout_format=f".{decimals}f",
                continuous_update=True,
                style={"description_width": "60px"},
                layout=W.Layout(width="300px"),
            )
            s.observe(self._on_pose, names="value")
            self.pose_sliders.append(s)
        self.pose_reset = button(
            "Rest pose", "home", "Put the control back at rest", self.reset_pose, "falloff-rest", width="104px"
        )
        self.pose_hint = W.HTML()
        self.pose_box = W.VBox(
            [
                W.HTML("<b>Control</b> <span style='color:#666'>(the active deformer's)</span>"),
                self.pose_hint,
                W.HBox([W.VBox(self.pose_sliders[:3]), W.VBox(self.pose_sliders[3:])]),
                self.pose_reset,
            ],
            layout=W.Layout(display="none", border="1px solid #dde", padding="4px", margin="4px 0"),
        )
        self.readout = W.HTML(
            "<span style='color:#888'>hover the mesh to read D_focal, D_falloff and W</span>",
            layout=W.Layout(min_height="38px"),
        )
        self.readout.add_class("falloff-readout")
        self.status = W.HTML()
        self.status.add_class("falloff-status")
        self.progress = W.FloatProgress(
            value=0.0,
            min=0.0,
            max=1.0,
            bar_style="info",
            style={"description_width": "initial"},
            layout=W.Layout(width="240px", visibility="hidden"),
        )
        self.progress.add_class("falloff-progress")

        self.mode_buttons.observe(lambda c: self.set_mode(c["new"]), names="value")
        self.tool_buttons.observe(lambda c: self.set_tool(c["new"]), names="value")
        self.target_buttons.observe(lambda c: self._set_attr("target", c["new"]), names="value")
        self.op_buttons.observe(lambda c: self._set_attr("op", c["new"]), names="value")
        self.display_buttons.observe(lambda c: self.set_display(c["new"]), names="value")
        self.gradations_box.observe(lambda c: self.set_gradations(c["new"]), names="value")
        self.wire_box.observe(lambda c: vp.set_wireframe(c["new"]), names="value")
        self.radius.observe(lambda c: self._update_status(), names="value")

        vp.screen_down.observe(self._on_screen_down, names="uv")
        vp.screen_move.observe(self._on_screen_move, names="uv")
        vp.screen_up.observe(self._on_screen_up, names="uv")
        vp.screen_leave.observe(self._on_screen_leave, names="uv")

        sep = W.HTML("<span style='color:#bbb;margin:0 4px'>|</span>")
        toolbar1 = W.HBox(
            [self.mode_buttons, sep, self.tool_buttons, self.radius],
            layout=W.Layout(flex_flow="row wrap", align_items="center"),
        )
        toolbar2 = W.HBox(
            [
                self.target_buttons,
                self.op_buttons,
                W.HTML("&nbsp;"),
                self.grow_button,
                self.shrink_button,
                self.invert_button,
                self.clear_button,
                W.HTML("&nbsp;"),
                self.undo_button,
                self.redo_button,
            ],
            layout=W.Layout(flex_flow="row wrap", align_items="center"),
        )
        viewbar = W.HBox(
            [W.HTML("<b>Show</b>&nbsp;"), self.display_buttons, self.gradations_box],
            layout=W.Layout(flex_flow="row wrap", align_items="center"),
        )
        self.legend = W.HTML(layout=W.Layout(margin="0 0 0 6px"))
        self.legend.add_class("falloff-legend")
        underbar = W.HBox(
            [self.wire_box, self.reset_button, self.legend],
            layout=W.Layout(align_items="center", justify_content="flex-start"),
        )
        left = W.VBox(
            [viewbar, vp.renderer, underbar, self.readout, self.pose_box],
            layout=W.Layout(width=f"{vp.width + 8}px", flex="0 0 auto"),
        )
        right = W.VBox(
            [self.panel.widget, W.HTML("<hr style='margin:6px 0'>"), self.curve.widget],
            layout=W.Layout(width="400px", min_width="340px", padding="0 0 0 10px"),
        )
        statusbar = W.HBox(
            [self.status, self.progress],
            layout=W.Layout(
                align_items="center", justify_content="space-between", border_top="1px solid #dde", padding="3px 0 0 0"
            ),
        )
        self.help = W.Accordion(children=[W.HTML(HELP)], selected_index=None)
        self.help.set_title(0, "How to use")
        self.help.add_class("falloff-help")
        self._children = [self.title, toolbar1, toolbar2, W.HBox([left, right]), statusbar, self.help]

    # ================================================================== public controller API
    def select_deformer(self, name: str) -> None:
        """Make ``name`` the deformer that the tools and the curve editor act on."""
        self._commit_txn()
        if name not in self.rig:
            self._show_error(KeyError(f"no deformer named {name!r}"))
            return
        self.active = name
        self._rest_control = None
        self._hover_vertex = None
        self.readout.value = "<span style='color:#888'>hover the mesh to read D_focal, D_falloff and W</span>"
        self._sync_from_rig()
        self.request_recompute()

    def add_deformer(self, name: str | None = None) -> str:
        """Add an empty deformer (named deformerN unless given) and make it active."""
        self._commit_txn()
        if name is None:
            i = len(self.rig) + 1
            while f"deformer{i}" in self.rig:
                i += 1
            name = f"deformer{i}"
        with self.lock:
            self._guard(lambda: self.rig.add(Deformer(name, warp=Warp.cubic())))
        self.select_deformer(name)
        return name

    def remove_deformer(self, name: str | None = None) -> None:
        """Remove a deformer (the active one by default)."""
        self._commit_txn()
        name = name or self.active
        if name is None:
            return
        with self.lock:
            self._guard(lambda: self.rig.remove(name))
        if self.active not in self.rig:
            self.active = self.rig.names[0] if len(self.rig) else None
        self._sync_from_rig()

    def rename_deformer(self, new_name: str) -> None:
        """Rename the active deformer."""
        self._commit_txn()
        old = self.active
        if old is None or not new_name or new_name == old:
            return
        self.active = new_name  # before the rig reports the change, so the view follows the new name
        with self.lock:
            self._guard(lambda: self.rig.rename(old, new_name))
        if new_name not in self.rig:
            self.active = old
        self._sync_from_rig()

    def set_color(self, name: str, color: str) -> None:
        with self.lock:
            self._guard(lambda: self.rig.set_color(name, color))

    def set_hidden(self, name: str, hidden: bool) -> None:
        with self.lock:
            self._guard(lambda: self.rig.set_hidden(name, hidden))

    def set_locked(self, name: str, locked: bool) -> None:
        with self.lock:
            self._guard(lambda: self.rig.set_locked(name, locked))

    def set_metric(self, metric: str) -> None:
        if self.active is not None:
            with self.lock:
                self._guard(lambda: self.rig.set_metric(self.active, metric))

    def set_limits(self, max_weight: float | None = None, min_weight: float | None = None) -> None:
        if self.active is not None:
            with self.lock:
                self._guard(lambda: self.rig.set_limits(self.active, max_weight, min_weight))

    def set_blend(self, mode: str) -> None:
        with self.lock:
            self._guard(lambda: self.rig.set_blend(mode))

    def set_control_kind(self, kind: str) -> None:
        """Give the active deformer a fresh control of ``kind`` (see :func:`tools.default_control`)."""
        if self.active is None:
            return
        self._commit_txn()
        with self.lock:
            self._guard(lambda: self.rig.set_control(self.active, tools.default_control(self.rig, self.active, kind)))
        self._rest_control = None
        self._reset_pose_sliders()

    def set_mode(self, mode: str) -> None:
        """ "orbit" (drag orbits, never paints) or "paint" (drag paints, orbit is off)."""
        self._end_gesture()
        self.mode = mode
        if self.mode_buttons.value != mode:
            self.mode_buttons.value = mode
        self.viewport.set_orbit(mode == "orbit")
        if mode == "orbit":
            self.viewport.show_marker(None)
        self._update_status()

    def set_tool(self, tool: str) -> None:
        self._end_gesture()
        self.tool = tool
        if self.tool_buttons.value != tool:
            self.tool_buttons.value = tool
        if tool not in ("brush", "sphere", "box"):
            self.viewport.show_marker(None)
        self._update_status()

    def set_display(self, display: str) -> None:
        """ "regions", "weights", "blend" or "deformed"."""
        self._commit_txn()
        self.display = display
        if self.display_buttons.value != display:
            self.display_buttons.value = display
        self.pose_box.layout.display = "flex" if display == "deformed" else "none"
        self._sync_pose_box()
        self.request_recompute()

    def set_gradations(self, on: bool) -> None:
        self.gradations = bool(on)
        if self.gradations_box.value != self.gradations:
            self.gradations_box.value = self.gradations
        self.request_recompute()

    def _set_attr(self, name: str, value: str) -> None:
        setattr(self, name, value)
        self._update_status()

    # --------------------------------------------------------------- region tools
    def paint_at(self, point: Any, face: int | None = None) -> int:
        """One brush dab at a surface point (what a mouse event does; also for scripts)."""
        if self.active is None:
            return 0
        with self.lock:
            sel = S.brush(self.mesh, point, float(self.radius.value), face=face)
            return self._apply(sel)

    def select_primitive(self, kind: str, center: Any, size: float | None = None) -> int:
        """Apply a sphere or box (half size ``size``, the radius by default) at ``center``."""
        r = float(self.radius.value if size is None else size)
        sel = S.sphere(self.mesh, center, r) if kind == "sphere" else S.box(self.mesh, center, r)
        with self.lock:
            return self._apply(sel, label=f"{kind} selection")

    def select_marquee(self, corner_a: Any, corner_b: Any) -> int:
        """Apply a screen rectangle (NDC corners) through the current camera, visible vertices only."""
        with self.lock:
            sel = S.marquee(self.mesh, self.viewport.view_projection(), corner_a, corner_b)
            return self._apply(sel, label="marquee selection")

    def select_lasso(self, polygon: Any) -> int:
        """Apply a screen polygon (NDC) through the current camera, visible vertices only."""
        with self.lock:
            sel = S.lasso(self.mesh, self.viewport.view_projection(), polygon)
            return self._apply(sel, label="lasso selection")

    def _apply(self, sel: np.ndarray, label: str | None = None) -> int:
        def run() -> int:
            if label and self._txn is None:
                with self.rig.transaction(label):
                    return tools.apply_selection(self.rig, self.active, sel, self.target, self.op)
            return tools.apply_selection(self.rig, self.active, sel, self.target, self.op)

        count = self._guard(run, default=0)
        if self._txn is not None:  # inside a stroke: the rig emits on commit, redraw now
            self.request_recompute()
        return count

    def _region_op(self, fn: Any) -> None:
        self._commit_txn()
        if self.active is None:
            return
        with self.lock:
            self._guard(lambda: fn(self.rig, self.active, self.target))

    def grow(self) -> None:
        """Grow the target region by one ring."""
        self._region_op(tools.grow)

    def shrink(self) -> None:
        """Shrink the target region by one ring."""
        self._region_op(tools.shrink)

    def invert(self) -> None:
        """Invert the target region."""
        self._region_op(tools.invert)

    def clear(self) -> None:
        """Empty the target region."""
        self._region_op(tools.clear)

    def undo(self) -> str | None:
        """Undo the last edit (a whole brush stroke, a whole curve drag)."""
        self._commit_txn()
        with self.lock:
            label = self._guard(self.rig.undo)
        self._update_status(note=f"undid {label}" if label else "nothing to undo")
        return label

    def redo(self) -> str | None:
        """Redo the last undone edit."""
        self._commit_txn()
        with self.lock:
            label = self._guard(self.rig.redo)
        self._update_status(note=f"redid {label}" if label else "nothing to redo")
        return label

    def reset_view(self) -> None:
        """Frame the whole mesh again."""
        self.viewport.reset_view()

    def wait(self, timeout: float = 60.0) -> bool:
        """Block until every pending recompute has been drawn (for scripts and tests)."""
        return self.worker.wait(timeout)

    def close(self) -> None:
        """Stop the worker and close the widget (pending edits are committed)."""
        if not hasattr(self, "worker"):  # __init__ failed
            return super().close()
        self._commit_txn()
        self._unsubscribe()
        if self.autosave is not None:
            self.autosave.close()
        self.worker.close()
        super().close()

    # ================================================================== transactions
    def _open_txn(self, label: str) -> None:
        """Start one undo step that spans several events (a stroke, a curve drag, a slider drag)."""
        with self.lock:
            if self._txn is not None and self._txn_label == label:
                return
            self._commit_txn()
            cm = self.rig.transaction(label)
            cm.__enter__()
            self._txn, self._txn_label = cm, label

    def _commit_txn(self) -> None:
        with self.lock:
            if self._txn_timer is not None:
                self._txn_timer.cancel()
                self._txn_timer = None
            cm, self._txn, self._txn_label = self._txn, None, None
            if cm is not None:
                try:
                    cm.__exit__(None, None, None)
                except Exception as exc:  # noqa: BLE001 - show, stay usable
                    self._show_error(exc)

    def _commit_later(self) -> None:
        if self._txn_timer is not None:
            self._txn_timer.cancel()
        self._txn_timer = threading.Timer(_IDLE_COMMIT_S, self._commit_txn)
        self._txn_timer.daemon = True
        self._txn_timer.start()

    # ================================================================== mouse
    def _pick(self, ndc: np.ndarray) -> tuple[int, np.ndarray] | None:
        """The surface point under the mouse, ray cast in Python through the synced camera."""
        return S.pick(self.mesh, self.viewport.view_projection(), ndc)

    @_safe
    def _on_screen_down(self, change: dict) -> None:
        uv = change["new"]
        if list(uv) == _SENTINEL_UV:
            return
        self.events.append((time.perf_counter(), "down"))
        self.viewport.screen_down.uv = _SENTINEL_UV  # so an identical next click still reports
        self._button_down = True
        if self.mode != "paint":
            return
        ndc = self.viewport.uv_to_ndc(uv)
        if self.tool in ("marquee", "lasso"):
            self._shape = [ndc]
            return
        hit = self._pick(ndc)
        if self.tool == "brush":  # a stroke may start off the mesh and paint once it reaches it
            self._open_txn("brush stroke")
            self.stroke_samples = 0
            self._last_dab = None
        if hit is None:
            return
        face, point = hit
        if self.tool == "brush":
            self._last_dab = point
            self._dab(point, face)
        elif self.tool in ("sphere", "box"):
            self.viewport.show_marker(self.tool, point, float(self.radius.value))
            self.select_primitive(self.tool, point)

    @_safe
    def _on_screen_move(self, change: dict) -> None:
        uv = change["new"]
        if list(uv) == _SENTINEL_UV:
            return
        ndc = self.viewport.uv_to_ndc(uv)
        painting = self._button_down and self.mode == "paint"
        if painting and self.tool in ("marquee", "lasso"):
            if not self._shape:
                return
            if self.tool == "marquee":
                a = self._shape[0]
                self._shape = [a, ndc]
                rect = np.array([a, [ndc[0], a[1]], ndc, [a[0], ndc[1]]])
                self.viewport.set_outline(rect)
            elif np.linalg.norm(ndc - self._shape[-1]) > 0.01:
                self._shape.append(ndc)
                self.viewport.set_outline(np.array(self._shape), closed=False)
            return
        hit = self._pick(ndc)
        if hit is None:
            return
        face, point = hit
        if self.mode == "paint" and self.tool in ("brush", "sphere", "box"):
            self.viewport.show_marker("box" if self.tool == "box" else "sphere", point, float(self.radius.value))
        if painting and self.tool == "brush" and self._txn is not None:
            self._stroke_to(point, face)
        self._hover(point, face)

    def _stroke_to(self, point: np.ndarray, face: int) -> None:
        """Dab along the segment from the last dab, so a fast drag leaves no gaps."""
        r = float(self.radius.value)
        last = getattr(self, "_last_dab", None)
        if last is not None:
            gap = float(np.linalg.norm(point - last))
            steps = min(int(gap / (0.5 * r)), 16)
            for k in range(1, steps + 1):
                mid = last + (point - last) * (k / (steps + 1))
                self._dab(mid, None)
        self._last_dab = point
        self._dab(point, face)

    @_safe
    def _on_screen_up(self, change: dict) -> None:
        uv = change["new"]
        if list(uv) == _SENTINEL_UV:
            return
        self.events.append((time.perf_counter(), "up"))
        self.viewport.screen_up.uv = _SENTINEL_UV
        self._button_down = False
        if self.mode != "paint":
            return
        ndc = self.viewport.uv_to_ndc(uv)
        if self.tool == "brush":
            self._last_dab = None
            self._commit_txn()
        elif self.tool == "marquee" and self._shape:
            a = self._shape[0]
            self._shape = []
            self.viewport.set_outline(None)
            if np.all(np.abs(ndc - a) > 1e-3):
                self.select_marquee(a, ndc)
        elif self.tool == "lasso" and self._shape:
            poly = np.array(self._shape + [ndc])
            self._shape = []
            self.viewport.set_outline(None)
            if len(poly) >= 3:
                self.select_lasso(poly)

    @_safe
    def _on_screen_leave(self, change: dict) -> None:
        """The mouse left the canvas: a brush stroke ends (its release may happen outside)."""
        if list(change["new"]) == _SENTINEL_UV:
            return
        self.viewport.screen_leave.uv = _SENTINEL_UV
        if self.tool == "brush":
            self.viewport.show_marker(None)
        if self._button_down and self.tool == "brush":
            self._button_down = False
            self._last_dab = None
            self._commit_txn()

    def _end_gesture(self) -> None:
        self._button_down = False
        self._shape = []
        self.viewport.set_outline(None)
        self._commit_txn()

    def _dab(self, point: Any, face: int | None) -> None:
        t0 = time.perf_counter()
        self.stroke_samples += 1
        self.events.append((t0, "dab"))
        self.paint_at(point, face)

    # ================================================================== warp curve, control sliders
    @_safe
    def _on_warp_change(self, warp: Warp, final: bool) -> None:
        if self.active is None:
            return
        if not final:
            self._open_txn("warp curve")
        with self.lock:
            self._guard(lambda: self.rig.set_warp(self.active, warp))
        if self._txn is not None:
            self.request_recompute()
        if final:
            self._commit_txn()

    @_safe
    def _on_pose(self, _change: dict) -> None:
        if getattr(self, "_pose_syncing", False) or self.active is None:
            return
        d = self.rig[self.active]
        if d.control is None:
            return
        values = np.array([s.value for s in self.pose_sliders], dtype=np.float64)
        self._open_txn(f"move {self.active}")
        with self.lock:
            if self._rest_control is None:
                self._rest_control = d.control.copy()
            posed = tools.pose_control(d.control, self._rest_control, values[:3], values[3:])
            self._guard(lambda: d.control.assign(posed))
        self._commit_later()
        self.request_recompute()

    def reset_pose(self) -> None:
        """Put the active deformer's control back to where it was when posing started."""
        if self.active is None or self._rest_control is None:
            return
        d = self.rig[self.active]
        self._commit_txn()
        with self.lock, self.rig.transaction(f"rest {self.active}"):
            d.control.assign(self._rest_control.copy())
        self._reset_pose_sliders()

    def _reset_pose_sliders(self) -> None:
        self._pose_syncing = True
        try:
            for s in self.pose_sliders:
                s.value = 0.0
        finally:
            self._pose_syncing = False
        self._sync_pose_box()

    def _sync_pose_box(self) -> None:
        d = self.rig[self.active] if self.active in self.rig else None
        kind = getattr(getattr(d, "control", None), "kind", None)
        if kind is None:
            self.pose_hint.value = (
                "<span style='color:#a60'>This deformer has no control: pick one under "
                "<b>Control</b> in the deformer panel (a joint is the usual choice).</span>"
            )
        else:
            self.pose_hint.value = f"<span style='color:#555'>{kind} control: move it, see the skin follow</span>"
        for s in self.pose_sliders[3:]:
            s.disabled = kind != "matrix"
        for s in self.pose_sliders[:3]:
            s.disabled = kind is None

    # ================================================================== model -> view
    def _on_rig_change(self, change: Any) -> None:
        if self.active not in self.rig:
            self.active = self.rig.names[0] if len(self.rig) else None
        if change.source in ("undo", "redo"):
            self._rest_control = None
            self._reset_pose_sliders()
        self._sync_from_rig()
        self.request_recompute()

    def _sync_from_rig(self) -> None:
        self.panel.refresh(self.rig, self.active)
        has = self.active is not None and self.active in self.rig
        if has:
            d = self.rig[self.active]
            if d.warp != self.curve.warp():
                self.curve.set_warp(d.warp)
            self.curve.set_enabled(not self.rig.is_locked(self.active))
        else:
            self.curve.set_enabled(False)
        for b in (self.grow_button, self.shrink_button, self.invert_button, self.clear_button):
            b.disabled = not has
        self.undo_button.disabled = not self.rig.can_undo
        self.redo_button.disabled = not self.rig.can_redo
        self._update_status()

    def request_recompute(self, first: bool = False) -> None:
        """Ask the worker to redraw from the newest state (older pending redraws are dropped)."""
        self.worker.request(lambda: self._recompute(first))

    def _recompute(self, first: bool = False) -> None:
        t0 = time.perf_counter()
        k = len(self.rig)
        if first:
            self._progress(0.0, "Preparing")
            S.pick(self.mesh, self.viewport.view_projection(), [0.0, 0.0])  # builds the ray-casting scene
            if self.mesh.n_faces:  # compiles the brush's distance front before the first dab
                S.brush(self.mesh, self.mesh.vertices[self.mesh.faces[0, 0]], 1e-9, face=0)
            self._progress(0.3)
            for i in range(k):  # warm the per-deformer caches, one step of the bar each
                self.rig.deformer_weights(i)
                self._progress(0.3 + 0.7 * (i + 1) / k)
        rgb, positions = self.colors_for(self.display)
        vp = self.viewport
        self._show_control_marker(positions is not None)
        if positions is not None:
            normals = Mesh(positions, self.mesh.faces).vertex_normals
            with vp.geometry.hold_sync():
                vp.set_positions(positions, normals)
                vp.set_colors(rgb)
            self._deformed_shown = True
        else:
            if self._deformed_shown:
                with vp.geometry.hold_sync():
                    vp.set_positions(self.mesh.vertices, self.mesh.vertex_normals)
                    vp.set_colors(rgb)
                self._deformed_shown = False
            else:
                vp.set_colors(rgb)
        self.draws += 1
        self.events.append((time.perf_counter(), f"draw {self.display}"))
        self.last_recompute_ms = (time.perf_counter() - t0) * 1000.0
        self.last_error = None
        self._progress(None)
        self._update_status()

    def _show_control_marker(self, on: bool) -> None:
        """In the deformed display, mark where the active deformer's control (its pivot) is now."""
        d = self.rig[self.active] if on and self.active in self.rig else None
        ctl = getattr(d, "control", None)
        if ctl is None:
            self.viewport.show_control(None)
            return
        pos = np.asarray(ctl.deform(np.asarray(ctl.position, dtype=np.float64)[None]), dtype=np.float64)[0]
        self.viewport.show_control(pos)

    def colors_for(self, display: str) -> tuple[np.ndarray, np.ndarray | None]:
        """Vertex colors (and deformed positions for "deformed") of a display mode, from the Rig."""
        n = self.mesh.n_vertices
        rig = self.rig
        active = self.active if self.active in rig else None
        if display == "regions":
            if active is None:
                return C.regions_colors(n, np.zeros(n, bool), np.zeros(n, bool)), None
            d = rig[active]
            focal = np.zeros(n, dtype=bool)
            focal[d.focal] = True
            fall = np.zeros(n, dtype=bool)
            fall[d.falloff] = True
            inf_focal = inf_edge = None
            if len(d.falloff):  # show the stand-ins the engine infers for an unpainted region
                try:
                    reg = self.evaluation(active).regions
                    inf_focal = reg.focal_boundary & reg.falloff
                    inf_edge = reg.falloff_boundary & reg.falloff
                except FalloffError:
                    pass
            rgb = C.regions_colors(n, focal, fall, inferred_focal=inf_focal, inferred_unaffected=inf_edge)
            return rgb, None
        if display == "weights":
            if active is None:
                return C.weights_colors(np.zeros(n)), None
            return C.weights_colors(rig.deformer_weights(active)), None
        # each deformer shaded by its own weight; the blend mode shows in the deformation
        visible = [not h for h in rig.hidden]
        rgb = C.blend_colors(rig.raw_weights(), rig.colors, gradations=self.gradations, visible=visible)
        if display == "blend":
            return rgb, None
        if display == "deformed":
            return rgb, rig.deform()
        raise ValueError(f"unknown display {display!r}; use regions, weights, blend or deformed")

    # ================================================================== hover readout
    def _hover(self, point: Any, face: int) -> None:
        v = S.nearest_vertex(self.mesh, point, face)
        self._hover_vertex = v
        self.worker.request(lambda: self._show_readout(v), slot="hover")

    def evaluation(self, name: str | None = None) -> Any:
        """The engine's :class:`Evaluation` of a deformer (cached by its fingerprint)."""
        name = name or self.active
        d = self.rig[name]
        fp = d.fingerprint()
        ev = self._eval_cache.get(name)
        if ev is None or ev[0] != fp:
            ev = (fp, d.evaluate(self.mesh))
            self._eval_cache[name] = ev
        return ev[1]

    def readout_values(self, vertex: int) -> dict[str, float]:
        """The numbers the hover readout shows for a vertex of the active deformer."""
        ev = self.evaluation()
        w = self.rig.weights()
        return {
            "vertex": int(vertex),
            "d_focal": float(ev.d_focal[vertex]),
            "d_falloff": float(ev.d_falloff[vertex]),
            "raw": float(ev.raw[vertex]),
            "warped": float(ev.warped[vertex]),
            "weight": float(ev.weights[vertex]),
            "blended": float(w[vertex, self.rig.index(self.active)]),
        }

    def _show_readout(self, vertex: int) -> None:
        if self.active is None or self._hover_vertex != vertex:
            return
        try:
            r = self.readout_values(vertex)
        except FalloffError as exc:
            self.readout.value = f"<span style='color:#a33'>vertex {vertex}: {exc}</span>"
            return

        def f(x: float) -> str:
            return "—" if not np.isfinite(x) else f"{x:.4g}"

        region = "focal" if r["raw"] >= 1 and r["d_focal"] == 0 else ("unaffected" if r["raw"] <= 0 else "falloff")
        self.readout.value = (
            f"<b>vertex {r['vertex']}</b> ({region}) &nbsp; D_focal <b>{f(r['d_focal'])}</b> &nbsp; "
            f"D_falloff <b>{f(r['d_falloff'])}</b> &nbsp; raw W <b>{f(r['raw'])}</b> &nbsp; "
            f"warped W <b>{f(r['warped'])}</b><br><span style='color:#666'>final weight {f(r['weight'])}"
            f" &nbsp; blended {f(r['blended'])} &nbsp; [{self.active}]</span>"
        )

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

    def _tip(self) -> str:
        """A one-line hint for the next step, for people new to focal/falloff weighting."""
        if self.active is None or self.active not in self.rig:
            return "add a deformer to start"
        d = self.rig[self.active]
        if not len(d.focal) and not len(d.falloff):
            return "tip: choose Paint, then brush a Focal region (full weight)"
        if not len(d.falloff):
            return "tip: paint a Falloff region around the focal one: the weight fades across it"
        return ""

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

    def _update_legend(self) -> None:
        rig = self.rig
        self.legend.value = (
            "<span style='font-size:12px;color:#444'>"
            + C.legend_html(self.display, rig.names, rig.colors, rig.hidden)
            + "</span>"
        )

    def _update_status(self, note: str | None = None) -> None:
        self._update_legend()
        tool = dict((v, k) for k, v in TOOLS)[self.tool]
        mode = "Paint" if self.mode == "paint" else "Orbit"
        parts = [f"<b>{mode}</b>"]
        if self.mode == "paint":
            parts.append(f"{tool} → {self.target}" + ("" if self.target == "erase" else f" ({self.op})"))
        parts.append(f"{self.mesh.n_vertices:,} vertices")
        if self.active is not None:
            parts.append(f"editing <b>{self.active}</b>")
        if self.last_recompute_ms is not None:
            ms = self.last_recompute_ms
            parts.append(f"recompute {ms:.1f} ms" if ms < 10 else f"recompute {ms:.0f} ms")
        if note:
            parts.append(note)
        tip = self._tip()
        if tip:
            parts.append(f"<span style='color:#777'>{tip}</span>")
        html = " · ".join(parts)
        if self.last_error:
            html += f" · <span style='color:#c00'>⚠ {self.last_error}</span>"
        self.status.value = html
        self.undo_button.disabled = not self.rig.can_undo and self._txn is None
        self.redo_button.disabled = not self.rig.can_redo
