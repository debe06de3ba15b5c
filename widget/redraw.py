"""Model -> view for ``WeightEditor`` (a mixin): redraws on the worker, the control marker, the readout.

The Rig reports a change; ``_on_rig_change`` brings the panels up to date and asks the worker
(:class:`.scheduler.Coalescer`) for a redraw, which takes the colours (and, deformed, the positions)
from :class:`.view.View` and hands them to the viewport; the gestures then pick on what is shown.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from falloff.engine import paint as P
from falloff.engine import selection as S


class Redraw:
    """What the editor draws, and when."""

    def _on_rig_change(self, change: Any) -> None:
        if self.active not in self.rig:
            self.active = self.rig.names[0] if len(self.rig) else None
        self.last_error = None  # the model changed as asked: an earlier refusal is old news
        self._sync_from_rig()
        self.request_recompute()
        self._refresh_readout()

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
        for b in (self.grow_button, self.shrink_button, self.invert_button, self.clear_button, self.mirror_button):
            b.disabled = not has
        self._sync_pose()
        self.viewport.set_marker_locked(self.active_locked())
        self._update_status()

    def request_recompute(self, first: bool = False) -> None:
        """Ask the worker to redraw from the newest state (older pending redraws are dropped)."""
        self.worker.request(lambda: self._recompute(first))

    def colors_for(self, display: str) -> tuple[np.ndarray, np.ndarray | None]:
        """Vertex colours (and deformed positions for "deformed") of a display mode, from the Rig."""
        return self.view.colors_for(display)

    def _recompute(self, first: bool = False) -> None:
        t0 = time.perf_counter()
        if first:
            self._warm_up()
        rgb, positions = self.colors_for(self.display)
        if self.net_view is not None:  # CV colours on the net; the surface carries them
            rgb, positions = self.net_view.show(rgb, positions)
        vp = self.viewport
        self._show_control_marker(positions is not None or self.tool == "pivot")
        shown = self.gestures._shown
        if positions is not None:
            with vp.geometry.hold_sync():
                vp.set_positions(positions)
                vp.set_colors(rgb)
            self.gestures.set_shown(positions)
        elif shown is not None:
            with vp.geometry.hold_sync():
                vp.set_positions(None)
                vp.set_colors(rgb)
            self.gestures.set_shown(None)
        else:
            vp.set_colors(rgb)
        self.draws += 1
        self.events.append((time.perf_counter(), f"draw {self.display}"))
        self.last_recompute_ms = (time.perf_counter() - t0) * 1000.0
        self._progress(None)
        self._update_status()

    def _warm_up(self) -> None:
        self._progress(0.0, "Preparing")
        S.pick(self.display_mesh, self.viewport.view_projection(), [0.0, 0.0])  # builds the ray-casting scene
        if self.net_view is None and self.mesh.n_faces:  # compiles the brush's distance front before the first dab
            S.brush(self.mesh, self.mesh.vertices[self.mesh.faces[0, 0]], 1e-9, face=0)
        self._progress(0.3)
        k = len(self.rig)
        for i in range(k):  # warm the per-deformer caches, one step of the bar each
            self.rig.deformer_weights(i)
            self._progress(0.3 + 0.7 * (i + 1) / k)

    def _show_control_marker(self, on: bool) -> None:
        """Mark where the active deformer's control (its pivot) is now."""
        d = self.rig[self.active] if on and self.active in self.rig else None
        ctl = getattr(d, "control", None)
        if ctl is None:
            self.viewport.show_control(None)
            return
        pos = np.asarray(ctl.deform(np.asarray(ctl.position, dtype=np.float64)[None]), dtype=np.float64)[0]
        self.viewport.show_control(pos)

    def _hover(self, point: Any, face: int | None) -> None:
        if self.net_view is not None:  # the CV whose Greville point is nearest, marked where it is drawn
            shown = self.gestures._shown
            rest = point if shown is None or face is None else P.to_rest(self.display_mesh, shown, face, point)
            v = self.net_view.nearest(rest)
            self._hover_vertex = v
            self.viewport.show_hover(self.net_view.shown_cvs().vertices[v])
            self._refresh_readout()
            return
        mesh = self.gestures.shown_mesh()
        v = S.nearest_vertex(mesh, point, face)
        self._hover_vertex = v
        self.viewport.show_hover(mesh.vertices[v])
        self._refresh_readout()

    @property
    def hovered_vertex(self) -> int | None:
        """The vertex under the pointer whose numbers the readout shows (None when none is hovered)."""
        return self._hover_vertex

    def _refresh_readout(self) -> None:
        v = self._hover_vertex
        if v is not None and self.active is not None:
            self.worker.request(lambda: self._show_readout(v), slot="hover")

    def evaluation(self, name: str | None = None) -> Any:
        """The engine's :class:`Evaluation` of a deformer (cached by its fingerprint)."""
        return self.view.evaluation(name or self.active)

    def readout_values(self, vertex: int) -> dict[str, float]:
        """The numbers the hover readout shows for a vertex of the active deformer."""
        return self.view.readout_values(vertex)

    def _show_readout(self, vertex: int) -> None:
        if self.active is None or self._hover_vertex != vertex:
            return
        self.readout.value = self.view.readout_html(vertex)
