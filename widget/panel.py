"""The deformer panel: the list of deformers (select, color, hide, lock) and the active one's settings.

The panel only shows the Rig's state and forwards what the user does to callbacks on the editor;
``refresh`` brings it up to date after any change (an edit, undo, redo, a script).
"""

from __future__ import annotations

from typing import Any

import ipywidgets as W

METRICS = (
    ("Across surface", "surface"),
    ("Exact surface (slow)", "exact"),
    ("Along edges", "edges"),
    ("Through space", "space"),
)
#: What the metric chooser's tooltip says about each choice.
METRIC_TIPS = (
    "Distance: across surface (fast marching, a fraction of a percent from exact on average); "
    "across surface, exact (the exact shortest path over the faces, several times slower: for "
    "baking or checking the weights); along edges; through space"
)
CONTROLS = (
    ("None", "none"),
    ("Joint (matrix)", "matrix"),
    ("Lattice", "lattice"),
    ("Curve", "curve"),
    ("Surface", "surface"),
)
BLENDS = (("Normalize", "normalize"), ("Anchor to rest", "anchor"), ("None (raw)", "none"))

_LABEL = {"description_width": "84px"}


class DeformerPanel:
    """Widgets for the rig's deformers.

    Parameters
    ----------
    editor : WeightEditor
        Receives ``select_deformer(name)``, ``add_deformer()``, ``remove_deformer()``,
        ``rename_deformer(new)``, ``set_color(name, c)``, ``set_hidden(name, b)``,
        ``set_locked(name, b)``, ``set_metric(m)``, ``set_limits(hi, lo)``, ``set_control_kind(k)``,
        ``set_blend(blend_mode)``.
    """

    def __init__(self, editor: Any) -> None:
        self.editor = editor
        self._syncing = False
        self._rows_key: tuple | None = None
        self.rows = W.VBox(layout=W.Layout(max_height="168px", overflow="hidden auto", margin="2px 0"))
        self.rows.add_class("falloff-deformer-list")
        self.add_button = W.Button(
            description="Add", icon="plus", tooltip="Add a deformer", layout=W.Layout(width="72px")
        )
        self.remove_button = W.Button(
            description="Remove", icon="trash", tooltip="Remove the active deformer", layout=W.Layout(width="92px")
        )
        self.name = W.Text(placeholder="name", layout=W.Layout(width="120px"), continuous_update=False)
        self.rename_button = W.Button(
            description="Rename", tooltip="Rename the active deformer", layout=W.Layout(width="76px")
        )
        self.add_button.add_class("falloff-add-deformer")
        self.add_button.on_click(lambda _: editor.add_deformer())
        self.remove_button.on_click(lambda _: editor.remove_deformer())
        self.rename_button.on_click(lambda _: editor.rename_deformer(self.name.value))
        self.name.observe(self._on_name, names="value")

        self.metric = W.Dropdown(
            options=METRICS,
            value="surface",
            description="Distance",
            tooltip=METRIC_TIPS,
            style=_LABEL,
            layout=W.Layout(width="260px"),
        )
        self.max_weight = W.FloatSlider(
            value=1.0,
            min=0.0,
            max=1.0,
            step=0.01,
            description="Max weight",
            continuous_update=False,
            style=_LABEL,
            layout=W.Layout(width="300px"),
        )
        self.min_weight = W.FloatSlider(
            value=0.0,
            min=0.0,
            max=1.0,
            step=0.01,
            description="Min weight",
            continuous_update=False,
            style=_LABEL,
            layout=W.Layout(width="300px"),
        )
        self.control = W.Dropdown(
            options=CONTROLS, value="none", description="Control", style=_LABEL, layout=W.Layout(width="260px")
        )
        self.blend = W.Dropdown(
            options=BLENDS,
            value="normalize",
            description="Combine",
            style=_LABEL,
            layout=W.Layout(width="260px"),
            tooltip="How the deformers' weights combine (whole rig); the Blend display shows them all",
        )
        self.metric.observe(lambda c: self._forward(editor.set_metric, c["new"]), names="value")
        self.max_weight.observe(lambda c: self._forward(editor.set_limits, c["new"], None), names="value")
        self.min_weight.observe(lambda c: self._forward(editor.set_limits, None, c["new"]), names="value")
        self.control.observe(lambda c: self._forward(editor.set_control_kind, c["new"]), names="value")
        self.blend.observe(lambda c: self._forward(editor.set_blend, c["new"]), names="value")
        self.settings = W.VBox([self.metric, self.max_weight, self.min_weight, self.control])
        self.widget = W.VBox(
            [
                W.HTML("<b>Deformers</b>"),
                self.rows,
                W.HBox([self.add_button, self.remove_button]),
                W.HBox([self.name, self.rename_button]),
                self.settings,
                self.blend,
            ],
            layout=W.Layout(width="100%"),
        )
        self.widget.add_class("falloff-deformers")

    def _forward(self, fn: Any, *args: Any) -> None:
        if not self._syncing:
            fn(*args)

    def _on_name(self, change: dict) -> None:
        # Enter in the name box renames too
        if not self._syncing and change["new"] and change["new"] != self.editor.active:
            self.editor.rename_deformer(change["new"])

    # ------------------------------------------------------------------ view
    def refresh(self, rig: Any, active: str | None) -> None:
        """Show ``rig``'s deformers with ``active`` highlighted and its settings in the fields."""
        self._syncing = True
        try:
            key = (tuple(rig.names), tuple(rig.colors), tuple(rig.hidden), tuple(rig.locked), active)
            if key != self._rows_key:
                self._rows_key = key
                self.rows.children = [
                    self._row(name, color, hidden, locked, name == active)
                    for name, color, hidden, locked in zip(rig.names, rig.colors, rig.hidden, rig.locked, strict=True)
                ]
            has = active is not None and active in rig
            for w in (
                self.remove_button,
                self.rename_button,
                self.name,
                self.metric,
                self.max_weight,
                self.min_weight,
                self.control,
            ):
                w.disabled = not has
            self.blend.value = rig.blend
            if not has:
                self.name.value = ""
                return
            d = rig[active]
            locked = rig.is_locked(active)
            for w in (self.metric, self.max_weight, self.min_weight):
                w.disabled = locked
            self.name.value = active
            self.metric.value = d.metric
            self.max_weight.value = float(d.max_weight)
            self.min_weight.value = float(d.min_weight)
            kind = getattr(d.control, "kind", None) or "none"
            self.control.value = kind if kind in dict((v, v) for _, v in CONTROLS) else "none"
        finally:
            self._syncing = False

    def _row(self, name: str, color: str, hidden: bool, locked: bool, active: bool) -> W.HBox:
        ed = self.editor
        pick = W.Button(
            description=name,
            tooltip=f"Edit {name}",
            button_style="info" if active else "",
            layout=W.Layout(width="150px"),
        )
        pick.add_class("falloff-deformer-name")
        pick.on_click(lambda _: ed.select_deformer(name))
        swatch = W.ColorPicker(value=color, concise=True, layout=W.Layout(width="34px"))
        swatch.observe(lambda c: self._forward(ed.set_color, name, c["new"]), names="value")
        eye = W.ToggleButton(
            value=hidden,
            icon="eye-slash" if hidden else "eye",
            tooltip="Hide / show in the blend view",
            layout=W.Layout(width="44px"),
        )
        eye.observe(lambda c: self._forward(ed.set_hidden, name, c["new"]), names="value")
        lock = W.ToggleButton(
            value=locked,
            icon="lock" if locked else "unlock",
            tooltip="Lock / unlock its weights",
            layout=W.Layout(width="44px"),
        )
        lock.observe(lambda c: self._forward(ed.set_locked, name, c["new"]), names="value")
        return W.HBox([pick, swatch, eye, lock], layout=W.Layout(align_items="center"))
