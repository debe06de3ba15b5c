"""Building the editor's widgets: toolbars, the viewport column, the side panel, status and help.

Everything here is construction; behaviour is wired in :mod:`.editor`. The layout fits the
output area's width: toolbars wrap, and the side panel (deformers, warp curve) sits beside the
viewport when there is room and folds under it when there is not (a flex row that wraps). The
viewport is resized with the grip under it, or ``WeightEditor(..., width=, height=)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import ipywidgets as W
from IPython import get_ipython
from IPython.display import HTML, display

if TYPE_CHECKING:
    from .editor import WeightEditor

DISPLAYS = (("Regions", "regions"), ("Weights", "weights"), ("Blend", "blend"), ("Deformed", "deformed"))
TOOLS = (
    ("Brush", "brush"),
    ("Marquee", "marquee"),
    ("Lasso", "lasso"),
    ("Sphere", "sphere"),
    ("Box", "box"),
    ("Pivot", "pivot"),
)
BRUSHES = (("Regions", "regions"), ("Value", "value"), ("Offset", "add"), ("Smooth", "smooth"))

CSS = """
<style>
.falloff-editor { font-family: var(--jp-ui-font-family, sans-serif); max-width: 100%; }
.falloff-editor .falloff-title { font-size: 15px; font-weight: 600; }
.falloff-editor .falloff-status { font-size: 12px; color: #333; }
.falloff-editor .falloff-readout { font-family: var(--jp-code-font-family, monospace); font-size: 12px;
  height: 44px; line-height: 18px; overflow: hidden; white-space: nowrap; text-overflow: ellipsis; }
.falloff-editor .falloff-radius-label { white-space: nowrap; }
.falloff-editor .falloff-readout .widget-html-content { line-height: 18px; }
.falloff-editor .falloff-viewport { border: 1px solid #c8ccd2; border-radius: 3px; }
.falloff-editor .falloff-grip { cursor: nwse-resize; user-select: none; color: #889; font-size: 12px; }
.falloff-editor .widget-toggle-buttons .widget-toggle-button { padding: 0 4px; }
</style>
"""

HELP = """
<div style='font-size:12px;line-height:1.5'>
<b>Orbit</b>: drag to turn the camera, wheel to zoom, right-drag to pan. <b>Paint</b>: drag on the mesh to
paint with the chosen tool; the camera stays still, so an orbit never paints. Every tool acts on the
surface as you see it (in <b>Deformed</b> too) and lands on the rest mesh.<br>
<b>Brush</b> paints every vertex within the radius <i>measured over the surface</i> (it does not bleed
through a lip into the other lip). <b>Marquee</b> / <b>Lasso</b>: drag a rectangle / draw a shape; only
vertices you can see are selected. <b>Sphere</b> / <b>Box</b>: click the surface to select what lies inside.
<b>Pivot</b>: click a limb: the active deformer's joint goes to the middle of the limb under the click
(half way between the front and back surface).<br>
<b>Regions</b> brush: <b>Focal</b> gets full weight, the weight fades to 0 across <b>Falloff</b>, <b>Erase</b>
makes vertices unaffected; a Falloff stroke never eats the focal region. <b>Weight brushes</b> correct the
computed weights (the patent's weight correction): <b>Value</b> paints a weight, <b>Offset</b> raises it by
the value (with Subtract, lowers it), <b>Smooth</b> relaxes towards the neighbours, each by <b>Strength</b> and fading
softly to the brush's edge; <b>Flood</b> does it to the whole target region, and Marquee, Lasso,
Sphere or Box with a weight brush do it to the vertices they select. The Weights display tints
corrected vertices teal; <b>Clear corrections</b> removes them.<br>
<b>Symmetry</b>: every dab, selection, grow / shrink and weight brush also acts at the mirror image
across the mesh's centre plane; <b>Mirror deformer</b> copies the active deformer to the other side.
Each stroke, drag or click is one <b>Undo</b> step.<br>
<b>Weights</b> shows the active deformer (0 light, 1 dark); <b>Blend</b> every deformer in its colour
(untick Gradations to see where they overlap); <b>Deformed</b> moves the active deformer's control with
the sliders (type a number, or hold Shift for fine turns). Hover the mesh for D_focal, D_falloff and
W = D_falloff / (D_focal + D_falloff), before and after the warp curve.<br>
<b>Keys</b> (pointer over the viewport): <b>Tab</b> Orbit / Paint · <b>B</b> Brush · <b>M</b> Marquee ·
<b>L</b> Lasso · <b>[</b> <b>]</b> Radius · <b>1</b>–<b>4</b> Regions, Weights, Blend, Deformed · <b>F</b> frame the
deformer · <b>X</b> Symmetry · <b>Ctrl+Z</b> Undo · <b>Ctrl+Shift+Z</b> Redo.
</div>
"""


class OpeningBar:
    """A progress bar shown in the notebook while a mesh file is read (before the editor exists)."""

    def __init__(self, label: str) -> None:
        self.bar = None
        try:
            if get_ipython() is not None and hasattr(get_ipython(), "kernel"):
                self.bar = W.FloatProgress(
                    value=0.1, min=0.0, max=1.0, description=label, bar_style="info",
                    style={"description_width": "initial"}, layout=W.Layout(width="420px"),
                )  # fmt: skip
                self.handle = display(self.bar, display_id=True)
        except Exception:  # noqa: BLE001 - no notebook: no bar
            self.bar = None

    def step(self, value: float) -> None:
        """Move the bar to ``value`` in [0, 1]."""
        if self.bar is not None:
            self.bar.value = value

    def close(self) -> None:
        """Remove the bar (blanking its output first)."""
        if self.bar is not None:
            # Blank the output first: Voila draws outputs after the cell ran, and a closed widget left
            # in them shows as "Error displaying widget: model not found".
            self.handle.update(HTML(""))
            self.bar.close()


def _button(label: str, icon: str, tip: str, fn: Any, cls: str, width: str = "78px") -> W.Button:
    b = W.Button(description=label, icon=icon, tooltip=tip, layout=W.Layout(width=width))
    b.add_class(cls)
    b.on_click(lambda _: fn())
    return b


def _toggles(options: Any, tips: list[str], cls: str, width: str, value: str) -> W.ToggleButtons:
    t = W.ToggleButtons(options=options, value=value, tooltips=tips, style={"button_width": width})
    t.add_class(cls)
    return t


def build(ed: WeightEditor) -> list[W.Widget]:
    """Make the editor's widgets (as attributes of ``ed``) and return its children."""
    vp = ed.viewport
    scale = float(ed.mesh.scale) or 1.0
    name = ed.mesh.name or "mesh"
    ed.title = W.HTML(
        f"{CSS}<span class='falloff-title'>falloff · Weight Editor</span>"
        f"&nbsp;&nbsp;<span style='color:#666'>{name} — {ed.size_text()}</span>"
    )
    ed.mode_buttons = _toggles(
        (("Orbit", "orbit"), ("Paint", "paint")),
        ["Drag to orbit, wheel to zoom (never paints) [Tab]", "Drag to paint / select (orbit is off) [Tab]"],
        "falloff-mode",
        "58px",
        "orbit",
    )
    ed.tool_buttons = _toggles(
        TOOLS,
        [
            "Paint vertices within the radius, measured over the surface [B]",
            "Drag a rectangle: selects the visible vertices inside [M]",
            "Draw a free shape: selects the visible vertices inside [L]",
            "Click the surface: selects the vertices inside a ball of the radius",
            "Click the surface: selects the vertices inside a cube of the radius",
            "Click a limb: the joint's pivot goes to its middle, under the click",
        ],
        "falloff-tool",
        "66px",
        "brush",
    )
    ed.radius = W.FloatSlider(
        value=round(0.05 * scale, 4),
        min=round(0.005 * scale, 5),
        max=round(0.3 * scale, 4),
        step=round(0.001 * scale, 6),
        description="Radius",
        readout_format=".3g",
        continuous_update=False,
        style={"description_width": "46px"},
        layout=W.Layout(width="210px"),
        tooltip="Brush radius in mesh units ([ and ] change it)",
    )
    ed.radius.add_class("falloff-radius")
    ed.radius_label = W.HTML(layout=W.Layout(width="190px"))
    ed.radius_label.add_class("falloff-radius-label")
    ed.brush_buttons = _toggles(
        BRUSHES,
        [
            "Paint the focal / falloff regions",
            "Paint an explicit weight (Value), by Strength",
            "Offset the weight by the Value (Add raises, Subtract lowers), by Strength",
            "Relax the weights towards their neighbours' average, by Strength",
        ],
        "falloff-brush",
        "62px",
        "regions",
    )
    ed.target_buttons = _toggles(
        (("Focal", "focal"), ("Falloff", "falloff"), ("Erase", "erase")),
        ["Full weight (1)", "Weight falls from 1 to 0 across it", "Back to unaffected"],
        "falloff-target",
        "58px",
        "focal",
    )
    ed.op_buttons = _toggles(
        (("Add", "add"), ("Subtract", "subtract")),
        ["Add the selection to the target region (or add weight)", "Remove it from the region (or take weight away)"],
        "falloff-op",
        "68px",
        "add",
    )
    ed.value_slider = W.FloatSlider(
        value=1.0, min=0.0, max=1.0, step=0.01, description="Value", continuous_update=False,
        style={"description_width": "40px"}, layout=W.Layout(width="190px"),
    )  # fmt: skip
    ed.value_slider.add_class("falloff-brush-value")
    ed.strength_slider = W.FloatSlider(
        value=0.5, min=0.0, max=1.0, step=0.01, description="Strength", continuous_update=False,
        style={"description_width": "54px"}, layout=W.Layout(width="200px"),
    )  # fmt: skip
    ed.strength_slider.add_class("falloff-brush-strength")
    ed.softness_slider = W.FloatSlider(
        value=0.5, min=0.0, max=1.0, step=0.05, description="Soft", continuous_update=False,
        style={"description_width": "34px"}, layout=W.Layout(width="170px"),
        tooltip="How much of the radius fades out (0: a hard edge)",
    )  # fmt: skip
    ed.flood_button = _button(
        "Flood", "tint", "Apply the weight brush to the whole target region", ed.flood, "falloff-flood"
    )
    ed.clear_corrections_button = _button(
        "Clear corrections", "times", "Remove the active deformer's weight corrections", ed.clear_corrections,
        "falloff-clear-corrections", width="146px",
    )  # fmt: skip
    ed.grow_button = _button("Grow", "expand", "Grow the target region by one ring", ed.grow, "falloff-grow")
    ed.shrink_button = _button(
        "Shrink", "compress", "Shrink the target region by one ring", ed.shrink, "falloff-shrink"
    )
    ed.invert_button = _button("Invert", "adjust", "Invert the target region", ed.invert, "falloff-invert")
    ed.clear_button = _button("Clear", "eraser", "Empty the target region", ed.clear, "falloff-clear")
    ed.symmetry_button = W.ToggleButton(
        value=False,
        description="Symmetry X",
        icon="arrows-h",
        tooltip="Every edit also acts at the mirror image across the mesh's centre plane [X]",
        layout=W.Layout(width="128px"),
    )
    ed.symmetry_button.add_class("falloff-symmetry")
    ed.mirror_button = _button(
        "Mirror deformer", "clone", "Copy the active deformer to the other side", ed.mirror_deformer,
        "falloff-mirror", width="140px",
    )  # fmt: skip
    ed.undo_button = _button("Undo", "undo", "Undo the last edit [Ctrl+Z]", ed.undo, "falloff-undo")
    ed.redo_button = _button("Redo", "repeat", "Redo [Ctrl+Shift+Z]", ed.redo, "falloff-redo")
    ed.display_buttons = _toggles(
        DISPLAYS,
        [
            "Focal region red, falloff amber, unaffected gray [1]",
            "The active deformer's weight: 0 lightest, 1 darkest; corrected vertices teal [2]",
            "Every deformer in its colour, shaded by its weight, mixed where they overlap [3]",
            "Move the active deformer's control with the sliders and see the deformation [4]",
        ],
        "falloff-display",
        "76px",
        "regions",
    )
    ed.gradations_box = W.Checkbox(
        value=True,
        description="Gradations",
        indent=False,
        layout=W.Layout(width="100px"),
        tooltip="Off: flat colours show where influences overlap",
    )
    ed.wire_box = W.Checkbox(value=False, description="Wireframe", indent=False, layout=W.Layout(width="96px"))
    ed.reset_button = _button(
        "Reset view", "crosshairs", "Frame the whole mesh", ed.reset_view, "falloff-reset", width="108px"
    )
    ed.grip = W.HTML("<span title='Drag to resize the viewport'>◢ drag to resize</span>")
    ed.grip.add_class("falloff-grip")
    ed.readout = W.HTML("<span style='color:#888'>hover the mesh to read D_focal, D_falloff and W</span>")
    ed.readout.add_class("falloff-readout")
    ed.status = W.HTML()
    ed.status.add_class("falloff-status")
    ed.progress = W.FloatProgress(
        value=0.0,
        min=0.0,
        max=1.0,
        bar_style="info",
        style={"description_width": "initial"},
        layout=W.Layout(width="220px", visibility="hidden"),
    )
    ed.progress.add_class("falloff-progress")
    ed.legend = W.HTML(layout=W.Layout(margin="0 0 0 6px"))
    ed.legend.add_class("falloff-legend")

    wrap = W.Layout(flex_flow="row wrap", align_items="center")
    sep = W.HTML("<span style='color:#bbb;margin:0 3px'>|</span>")
    toolbar1 = W.HBox([ed.mode_buttons, sep, ed.tool_buttons, ed.radius, ed.radius_label], layout=wrap)
    ed.weight_row = W.HBox(
        [ed.value_slider, ed.strength_slider, ed.softness_slider, ed.flood_button, ed.clear_corrections_button],
        layout=W.Layout(flex_flow="row wrap", align_items="center", display="none"),
    )
    toolbar2 = W.HBox([ed.brush_buttons, W.HTML("&nbsp;"), ed.target_buttons, ed.op_buttons], layout=wrap)
    toolbar3 = W.HBox(
        [
            ed.grow_button,
            ed.shrink_button,
            ed.invert_button,
            ed.clear_button,
            W.HTML("&nbsp;"),
            ed.symmetry_button,
            ed.mirror_button,
            W.HTML("&nbsp;"),
            ed.undo_button,
            ed.redo_button,
        ],
        layout=wrap,
    )
    viewbar = W.HBox([W.HTML("<b>Show</b>&nbsp;"), ed.display_buttons, ed.gradations_box], layout=wrap)
    underbar = W.HBox([ed.wire_box, ed.reset_button, ed.grip, ed.legend], layout=wrap)
    ed.left = W.VBox(
        [viewbar, vp.renderer, underbar, ed.readout, ed.pose.widget],
        layout=W.Layout(width=f"{vp.width + 8}px", flex="0 0 auto", margin="0 10px 0 0"),
    )
    right = W.VBox(
        [ed.panel.widget, W.HTML("<hr style='margin:6px 0'>"), ed.curve.widget],
        layout=W.Layout(flex="1 1 330px", min_width="320px", max_width="460px"),
    )
    statusbar = W.HBox(
        [ed.status, ed.progress],
        layout=W.Layout(
            flex_flow="row wrap",
            align_items="center",
            justify_content="space-between",
            border_top="1px solid #dde",
            padding="3px 0 0 0",
        ),
    )
    ed.help = W.Accordion(children=[W.HTML(HELP)], selected_index=None)
    ed.help.set_title(0, "How to use (and keys)")
    ed.help.add_class("falloff-help")
    main = W.HBox([ed.left, right], layout=W.Layout(flex_flow="row wrap", align_items="flex-start"))
    main.add_class("falloff-main")
    return [ed.title, toolbar1, toolbar2, ed.weight_row, toolbar3, main, statusbar, ed.help]
