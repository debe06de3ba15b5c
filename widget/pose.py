"""Pose sliders for the active deformer's control: they always show the control's actual state.

The sliders are a *view* of the control (:func:`falloff.engine.paint.control_pose` reads a
joint's translation and XYZ Euler angles back from its matrix), refreshed after every change
however it came (a drag, Undo, Redo, ``rig.edit_control`` from code). Moving a slider or typing a
number sets the control to that absolute pose (:func:`falloff.engine.paint.posed`); *Rest pose*
puts the control at rest. Holding Shift with the pointer over the sliders (or ticking *Fine*)
narrows each slider to a small range round its value: 0.07 degrees per pixel instead of 1.2.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import ipywidgets as W
import numpy as np
from falloff.engine import paint as P
from ipyevents import Event

LABELS = ("Move X", "Move Y", "Move Z", "Rotate X", "Rotate Y", "Rotate Z")
#: Half the range of a slider in fine mode: degrees, and a share of the full move range.
FINE_DEGREES = 10.0
FINE_SHARE = 0.05


class PosePanel:
    """Six sliders (move X/Y/Z, rotate X/Y/Z) with number fields, Rest pose and a fine mode.

    Parameters
    ----------
    scale : float
        Mesh size; moves range over +- scale / 4.
    on_pose : callable(translate (3,), rotate (3,))
        Called when the user sets a pose.
    on_rest : callable()
        Called by the Rest pose button.
    """

    def __init__(self, scale: float, on_pose: Callable[[np.ndarray, np.ndarray], Any], on_rest: Callable) -> None:
        self.on_pose = on_pose
        self._syncing = False
        self._shown: tuple | None = None
        self.fine = False
        lim = scale / 4
        self._full = [(-lim, lim, scale / 1000)] * 3 + [(-180.0, 180.0, 0.5)] * 3
        self.sliders: list[W.FloatSlider] = []
        self.fields: list[W.FloatText] = []
        for k, label in enumerate(LABELS):
            lo, hi, step = self._full[k]
            s = W.FloatSlider(
                value=0.0,
                min=lo,
                max=hi,
                step=step,
                description=label,
                readout=False,
                continuous_update=True,
                style={"description_width": "60px"},
                layout=W.Layout(width="220px"),
            )
            t = W.FloatText(
                value=0.0,
                step=step if k < 3 else 0.1,
                layout=W.Layout(width="78px"),
                tooltip="Type a value" + (" in degrees" if k >= 3 else " in mesh units"),
            )
            t.add_class(f"falloff-pose-field-{k}")
            s.add_class(f"falloff-pose-slider-{k}")
            s.observe(self._on_slider, names="value")
            t.observe(self._on_field(k), names="value")
            self.sliders.append(s)
            self.fields.append(t)
        # sliders and number fields in separate columns: the Shift watcher sits on the sliders only,
        # since ipyevents swallows every key while the pointer is over its widget (typing included)
        self.slider_columns = [W.VBox(self.sliders[:3]), W.VBox(self.sliders[3:])]
        columns = [
            self.slider_columns[0],
            W.VBox(self.fields[:3]),
            self.slider_columns[1],
            W.VBox(self.fields[3:]),
        ]
        self.rest_button = W.Button(
            description="Rest pose", icon="home", tooltip="Put the control back at rest", layout=W.Layout(width="104px")
        )
        self.rest_button.add_class("falloff-rest")
        self.rest_button.on_click(lambda _: on_rest())
        self.fine_box = W.Checkbox(
            value=False,
            description="Fine (hold Shift)",
            indent=False,
            layout=W.Layout(width="140px"),
            tooltip="Narrow each slider to a small range round its value, for fine turns",
        )
        self.fine_box.add_class("falloff-fine")
        self.fine_box.observe(lambda c: self.set_fine(c["new"]), names="value")
        self.hint = W.HTML()
        self.widget = W.VBox(
            [
                W.HTML("<b>Control</b> <span style='color:#666'>(the active deformer's)</span>"),
                self.hint,
                W.HBox(
                    [W.HBox(columns[:2]), W.HBox(columns[2:])],
                    layout=W.Layout(flex_flow="row wrap"),
                ),
                W.HBox([self.rest_button, self.fine_box], layout=W.Layout(align_items="center")),
            ],
            layout=W.Layout(display="none", border="1px solid #dde", padding="4px", margin="4px 0"),
        )
        self.widget.add_class("falloff-pose")
        # Shift held with the pointer over the sliders: fine mode while it is down
        self.keys = [Event(source=c, watched_events=["keydown", "keyup"]) for c in self.slider_columns]
        for e in self.keys:
            e.on_dom_event(self._on_key)

    # ------------------------------------------------------------------ view
    @property
    def values(self) -> np.ndarray:
        """The six values shown, (6,)."""
        return np.array([s.value for s in self.sliders], dtype=np.float64)

    def show(self, control: Any) -> None:
        """Show ``control``'s current pose (None: zeros, disabled) without calling back."""
        kind = getattr(control, "kind", None)
        if control is None:
            t, r = np.zeros(3), np.zeros(3)
            self.hint.value = (
                "<span style='color:#a60'>This deformer has no control: pick one under "
                "<b>Control</b> in the deformer panel (a joint is the usual choice), or use "
                "<b>Pivot</b> to place a joint.</span>"
            )
        else:
            t, r = P.control_pose(control)
            self.hint.value = f"<span style='color:#555'>{kind} control: move it, see the skin follow</span>"
        key = (kind, tuple(np.round(np.r_[t, r], 9)))
        if key == self._shown:  # nothing changed: send nothing (this runs after every rig change)
            return
        self._shown = key
        self._set_values(np.r_[t, r])
        for k, (s, f) in enumerate(zip(self.sliders, self.fields, strict=True)):
            off = control is None or (k >= 3 and kind != "matrix")
            if s.disabled != off:
                s.disabled = f.disabled = off
        self.rest_button.disabled = control is None

    def _set_values(self, values: np.ndarray) -> None:
        self._syncing = True
        try:
            for k, (s, f) in enumerate(zip(self.sliders, self.fields, strict=True)):
                v = float(values[k])
                self._fit_range(k, v)
                s.value = v
                f.value = self._shown_number(k, v)
        finally:
            self._syncing = False

    def _shown_number(self, k: int, v: float) -> float:
        """What a number field shows: degrees to 0.001, moves to a millionth of the mesh size."""
        lo, hi, _ = self._full[k]
        digits = 3 if k >= 3 else max(3, 6 - int(np.floor(np.log10(max(hi - lo, 1e-12)))))
        return round(v, digits)

    def _fit_range(self, k: int, v: float) -> None:
        s = self.sliders[k]
        lo, hi, step = self._full[k]
        if self.fine:
            half = FINE_DEGREES if k >= 3 else FINE_SHARE * (hi - lo) / 2
            lo, hi, step = v - half, v + half, step / 20
        else:
            lo, hi = min(lo, v), max(hi, v)  # a pose set from code outside the range still shows
        if (s.min, s.max, s.step) == (lo, hi, step):
            return
        if lo > s.max:  # set the side that keeps min <= max first
            s.max, s.min = hi, lo
        else:
            s.min, s.max = lo, hi
        s.step = step

    def set_fine(self, on: bool) -> None:
        """Fine mode: each slider spans a small range round its current value."""
        self.fine = bool(on)
        self._shown = None
        if self.fine_box.value != self.fine:
            self.fine_box.value = self.fine
        self._set_values(self.values)

    # ------------------------------------------------------------------ user input
    def _on_slider(self, _change: dict) -> None:
        if self._syncing:
            return
        v = self.values
        self._shown = None
        self._syncing = True
        try:
            for k, (f, x) in enumerate(zip(self.fields, v, strict=True)):
                f.value = self._shown_number(k, float(x))
        finally:
            self._syncing = False
        self.on_pose(v[:3], v[3:])

    def _on_field(self, k: int) -> Callable[[dict], None]:
        def run(change: dict) -> None:
            if self._syncing:
                return
            v = self.values
            v[k] = float(change["new"])
            self._shown = None
            self._set_values(v)
            self.on_pose(v[:3], v[3:])

        return run

    def _on_key(self, event: dict) -> None:
        if event.get("key") != "Shift":
            return
        down = event.get("type") == "keydown"
        if down != self.fine:
            self.set_fine(down)
