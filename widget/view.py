"""Model -> view: the colours of each display, the hover readout and the status line.

Everything here reads the Rig and returns what to draw; nothing edits the model. The Regions
display needs only the resolved regions (masks, no distances), so Undo and Redo of a stroke
redraw from masks; the weights come from the Rig's cache.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import TYPE_CHECKING, Any

import numpy as np
from falloff.engine import FalloffError, resolve_regions
from falloff.engine import paint as P

from . import colors as C

if TYPE_CHECKING:
    from .editor import WeightEditor

#: How long an action's note (undid ..., autosaved ...) stays in the status line, seconds.
NOTE_S = 4.0
#: Evaluations (for the readout) and resolved regions kept per deformer.
_CACHE = 6


def _lru_get(cache: OrderedDict, key: Any, make: Any) -> Any:
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    value = cache[key] = make()
    while len(cache) > _CACHE:
        cache.popitem(last=False)
    return value


class View:
    """What the editor shows, computed from its Rig."""

    def __init__(self, editor: WeightEditor) -> None:
        self.ed = editor
        self._evals: dict[str, OrderedDict] = {}
        self._regions: dict[str, OrderedDict] = {}
        self.note: str | None = None
        self._note_until = 0.0

    # ------------------------------------------------------------------ engine reads (cached)
    def evaluation(self, name: str) -> Any:
        """The engine's :class:`Evaluation` of a deformer (cached by its fingerprint)."""
        d = self.ed.rig[name]
        cache = self._evals.setdefault(name, OrderedDict())
        return _lru_get(cache, d.fingerprint(), lambda: d.evaluate(self.ed.mesh))

    def regions(self, name: str) -> Any:
        """The resolved regions of a deformer (masks and stand-ins; no distance fields needed)."""
        d = self.ed.rig[name]
        pos = d.control_position
        key = (d.focal.tobytes(), d.falloff.tobytes(), d.metric, None if pos is None else pos.tobytes())
        cache = self._regions.setdefault(name, OrderedDict())
        return _lru_get(
            cache, key, lambda: resolve_regions(self.ed.mesh, d.focal, d.falloff, metric=d.metric, position=pos)
        )

    # ------------------------------------------------------------------ colours
    def colors_for(self, display: str) -> tuple[np.ndarray, np.ndarray | None]:
        """Vertex colours (and deformed positions for "deformed") of a display mode."""
        ed = self.ed
        n = ed.mesh.n_vertices
        rig = ed.rig
        active = ed.active if ed.active in rig else None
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
                    reg = self.regions(active)
                    inf_focal = reg.focal_boundary & reg.falloff
                    inf_edge = reg.falloff_boundary & reg.falloff
                except FalloffError:
                    pass
            return C.regions_colors(n, focal, fall, inferred_focal=inf_focal, inferred_unaffected=inf_edge), None
        if display == "weights":
            if active is None:
                return C.weights_colors(np.zeros(n)), None
            corrected = P.corrected_mask(rig[active], n)
            return C.weights_colors(rig.deformer_weights(active), corrected=corrected), None
        # each deformer shaded by its own weight; the blend mode shows in the deformation
        visible = [not h for h in rig.hidden]
        rgb = C.blend_colors(rig.raw_weights(), rig.colors, gradations=ed.gradations, visible=visible)
        if display == "blend":
            return rgb, None
        if display == "deformed":
            return rgb, rig.deform()
        raise ValueError(f"unknown display {display!r}; use regions, weights, blend or deformed")

    # ------------------------------------------------------------------ readout
    def readout_values(self, vertex: int) -> dict[str, float]:
        """The numbers the hover readout shows for a vertex of the active deformer."""
        ed = self.ed
        ev = self.evaluation(ed.active)
        w = ed.rig.weights()
        return {
            "vertex": int(vertex),
            "d_focal": float(ev.d_focal[vertex]),
            "d_falloff": float(ev.d_falloff[vertex]),
            "raw": float(ev.raw[vertex]),
            "warped": float(ev.warped[vertex]),
            "weight": float(ev.weights[vertex]),
            "blended": float(w[vertex, ed.rig.index(ed.active)]),
        }

    def readout_html(self, vertex: int) -> str:
        """The hover readout for ``vertex``: the active deformer's region, distances and weight there (HTML)."""
        ed = self.ed
        try:
            r = self.readout_values(vertex)
        except FalloffError as exc:
            return f"<span style='color:#a33'>{ed.point_name(vertex)}: {exc}</span>"

        def f(x: float) -> str:
            return "—" if not np.isfinite(x) else f"{x:.4g}"

        region = "focal" if r["raw"] >= 1 and r["d_focal"] == 0 else ("unaffected" if r["raw"] <= 0 else "falloff")
        corrected = P.corrected_mask(ed.rig[ed.active], ed.mesh.n_vertices)[vertex]
        return (
            f"<b>{ed.point_name(r['vertex'])}</b> ({region}{', corrected' if corrected else ''}) &nbsp; "
            f"D_focal <b>{f(r['d_focal'])}</b> &nbsp; D_falloff <b>{f(r['d_falloff'])}</b> &nbsp; "
            f"raw W <b>{f(r['raw'])}</b><br>"
            # the second line, so the first fits a narrow viewport's width without being cut
            f"warped W <b>{f(r['warped'])}</b> &nbsp; "
            f"<span style='color:#666'>final weight {f(r['weight'])} &nbsp; blended {f(r['blended'])}"
            f" &nbsp; [{ed.active}]</span>"
        )

    # ------------------------------------------------------------------ status
    def set_note(self, note: str) -> None:
        """Show ``note`` in the status line for :data:`NOTE_S` seconds (redraws keep it)."""
        self.note = note
        self._note_until = time.monotonic() + NOTE_S

    def tip(self) -> str:
        """A one-line hint for the next step, for people new to focal/falloff weighting."""
        ed = self.ed
        if ed.active is None or ed.active not in ed.rig:
            return "add a deformer to start"
        d = ed.rig[ed.active]
        if not len(d.focal) and not len(d.falloff):
            return "tip: choose Paint, then brush a Focal region (full weight)"
        if not len(d.falloff):
            return "tip: paint a Falloff region around the focal one: the weight fades across it"
        return ""

    def status_html(self) -> str:
        """The status line: mode, tool and target (or brush), symmetry, the point count and more (HTML)."""
        ed = self.ed
        tools = dict((v, k) for k, v in ed.TOOLS)
        mode = "Paint" if ed.mode == "paint" else "Orbit"
        parts = [f"<b>{mode}</b>"]
        if ed.mode == "paint":
            tool = tools.get(ed.tool, ed.tool)
            if ed.tool == "pivot":
                parts.append("Pivot: click the limb where the joint goes")
            elif ed.brush != "regions" and ed.tool == "brush":
                parts.append(f"{ed.brush.capitalize()} weights (strength {ed.brush_strength:.2g})")
            else:
                parts.append(f"{tool} → {ed.target}" + ("" if ed.target == "erase" else f" ({ed.op})"))
        if ed.symmetry:
            parts.append(f"symmetry {ed.symmetry.upper()}")
        parts.append(f"{ed.mesh.n_vertices:,} " + ("vertices" if ed.net_view is None else "control points"))
        lod = ed.viewport.lod
        if lod.reduced:  # say so: the wireframe shows the drawn triangles, not the model's
            parts.append(
                f"<span title='draw_faces=None draws every face'>drawn with {len(lod.faces):,} of "
                f"{lod.n_model_faces:,} faces</span>"
            )
        if ed.active is not None:
            lock = " <span style='color:#c00'>(locked)</span>" if ed.active_locked() else ""
            parts.append(f"editing <b>{ed.active}</b>{lock}")
        if ed.last_recompute_ms is not None:
            ms = ed.last_recompute_ms
            parts.append(f"recompute {ms:.1f} ms" if ms < 10 else f"recompute {ms:.0f} ms")
        if self.note and time.monotonic() < self._note_until:
            parts.append(f"<b>{self.note}</b>")
        tip = self.tip()
        if tip:
            parts.append(f"<span style='color:#777'>{tip}</span>")
        html = " · ".join(parts)
        if ed.last_error:
            html += f" · <span style='color:#c00'>⚠ {ed.last_error}</span>"
        return html
