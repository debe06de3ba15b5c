"""What the editor's buttons do: deformer, painting and pose actions (mixins of ``WeightEditor``).

Each action calls the Rig or :mod:`falloff.engine.paint` (so it is undoable and scriptable) under
the editor's lock; a user error goes to the status line (``_guard``). The mixins use the editor's
state (``rig``, ``active``, ``span``, ``gestures``, the state traits) and hold no math.
"""

from __future__ import annotations

from typing import Any

import ipywidgets as W
import numpy as np
from falloff.engine import ControlError, Deformer, Warp
from falloff.engine import controls as CT
from falloff.engine import paint as P
from falloff.engine import selection as S

#: A slider edit of a control stays one undo step while the user keeps moving it (seconds).
IDLE_COMMIT_S = 1.0


class DeformerActions:
    """Select, add, remove, rename, mirror deformers; their colour, visibility, lock and settings."""

    def select_deformer(self, name: str) -> None:
        """Make ``name`` the deformer that the tools and the curve editor act on."""
        self.span.commit()
        if name not in self.rig:
            self._show_error(KeyError(f"no deformer named {name!r}"))
            return
        self.active = name
        self._hover_vertex = None
        self.readout.value = "<span style='color:#888'>hover the mesh to read D_focal, D_falloff and W</span>"
        self._sync_from_rig()
        self.request_recompute()

    def add_deformer(self, name: str | None = None) -> str:
        """Add an empty deformer (named deformerN unless given) and make it active."""
        self.span.commit()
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
        self.span.commit()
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
        self.span.commit()
        old = self.active
        if old is None or not new_name or new_name == old:
            return
        self.active = new_name  # before the rig reports the change, so the view follows the new name
        with self.lock:
            self._guard(lambda: self.rig.rename(old, new_name))
        if old in self.rig:  # refused (a taken or bad name): keep editing the deformer the user had
            self.active = old
        self._sync_from_rig()

    def mirror_deformer(self, axis: str | None = None) -> str | None:
        """Copy the active deformer to the other side (:meth:`Rig.mirror_deformer`) and select the copy."""
        self.span.commit()
        if self.active is None:
            return None
        with self.lock:
            name = self._guard(lambda: self.rig.mirror_deformer(self.active, axis=axis or self.symmetry or "x"))
        if name:
            self.select_deformer(name)
        return name

    def set_color(self, name: str, color: str) -> None:
        """Set deformer ``name``'s colour (one undo step; a bad colour shows in the status line)."""
        with self.lock:
            self._guard(lambda: self.rig.set_color(name, color))

    def set_hidden(self, name: str, hidden: bool) -> None:
        """Hide or show deformer ``name`` (one undo step)."""
        with self.lock:
            self._guard(lambda: self.rig.set_hidden(name, hidden))

    def set_locked(self, name: str, locked: bool) -> None:
        """Lock or unlock deformer ``name`` (one undo step)."""
        with self.lock:
            self._guard(lambda: self.rig.set_locked(name, locked))

    def set_metric(self, metric: str) -> None:
        """Set the active deformer's distance metric ("space", "edges", "surface" or "exact")."""
        if self.active is not None:
            with self.lock:
                self._guard(lambda: self.rig.set_metric(self.active, metric))

    def set_limits(self, max_weight: float | None = None, min_weight: float | None = None) -> None:
        """Set the active deformer's maximum and/or minimum weight (None keeps one)."""
        if self.active is not None:
            with self.lock:
                self._guard(lambda: self.rig.set_limits(self.active, max_weight, min_weight))

    def set_blend(self, blend_mode: str) -> None:
        """Set how the rig blends its deformers (:data:`falloff.engine.blend.BLEND_MODES`; not the
        editor's ``mode``, orbit or paint, nor its Blend display)."""
        with self.lock:
            self._guard(lambda: setattr(self.rig, "blend", blend_mode))

    def set_control_kind(self, kind: str) -> None:
        """Give the active deformer a fresh control of ``kind`` (see :func:`paint.default_control`)."""
        if self.active is None:
            return
        self.span.commit()
        with self.lock:
            self._guard(lambda: self.rig.set_control(self.active, P.default_control(self.rig, self.active, kind)))
        self._sync_pose()


class PaintActions:
    """Brush dabs, selections, weight brushes, flood, region buttons, undo and redo."""

    def paint_at(self, point: Any, face: int | None = None) -> int:
        """One brush dab at a rest-mesh surface point (what a mouse event does; also for scripts)."""
        if self.active is None:
            return 0
        r = float(self.radius.value)
        with self.lock:
            nv = self.net_view
            if self.brush == "regions":
                return self._apply(S.brush(self.mesh, point, r, face=face) if nv is None else nv.brush(point, r))

            def dab() -> int:
                if nv is not None:  # control points around the dab, by their Greville points
                    idx, f = self.rig.model.cv_profile(point, r, softness=self.brush_softness)
                else:
                    idx, f = P.brush_profile(self.mesh, point, r, face=face, softness=self.brush_softness)
                return P.weight_dab(
                    self.rig, self.active, self.brush, idx, f, value=self.brush_value,
                    strength=self.brush_strength, sign=-1.0 if self.op == "subtract" else 1.0, mirror=self.mirror(),
                )  # fmt: skip

            count = self._edit(dab, "weight brush")
        return count or 0

    def select_primitive(self, kind: str, center: Any, size: float | None = None) -> int:
        """Apply a sphere or box (half size ``size``, the radius by default) at ``center``."""
        r = float(self.radius.value if size is None else size)
        sel = S.sphere(self.mesh, center, r) if kind == "sphere" else S.box(self.mesh, center, r)
        with self.lock:
            return self._apply(sel, label=f"{kind} selection")

    def select_marquee(self, corner_a: Any, corner_b: Any) -> int:
        """Apply a screen rectangle (NDC corners), visible vertices of the surface as displayed."""
        with self.lock:
            if self.net_view is not None:  # CVs are drawn over the surface: every CV inside is seen
                sel = S.marquee(self.net_view.shown_cvs(), self.viewport.view_projection(), corner_a, corner_b,
                                visible_only=False)
            else:
                sel = S.marquee(self.gestures.shown_mesh(), self.viewport.view_projection(), corner_a, corner_b)
            return self._apply(sel, label="marquee selection")

    def select_lasso(self, polygon: Any) -> int:
        """Apply a screen polygon (NDC), visible vertices of the surface as displayed."""
        with self.lock:
            if self.net_view is not None:
                sel = S.lasso(self.net_view.shown_cvs(), self.viewport.view_projection(), polygon, visible_only=False)
            else:
                sel = S.lasso(self.gestures.shown_mesh(), self.viewport.view_projection(), polygon)
            return self._apply(sel, label="lasso selection")

    def _apply(self, sel: np.ndarray, label: str | None = None) -> int:
        """A selection edits the regions; with a weight brush (Value, Add, Smooth) it floods the selection."""
        if self.brush != "regions" and label:
            return self._edit(lambda: self._flood_mask(self.brush, np.asarray(sel, dtype=bool)), label) or 0
        fn = lambda: P.apply_selection(self.rig, self.active, sel, self.target, self.op, mirror=self.mirror())  # noqa: E731
        return self._edit(fn, label) or 0

    def _edit(self, fn: Any, label: str | None) -> Any:
        """Run an edit: inside the open stroke, or as its own undo step ``label``."""

        def run() -> Any:
            if label and not self.span.active:
                with self.rig.transaction(label):
                    return fn()
            return fn()

        result = self._guard(run, default=0)
        if self.span.active:  # inside a stroke: the rig emits on commit, redraw now
            self.request_recompute()
        return result

    def flood(self) -> int:
        """Apply the weight brush (Value when painting regions) at full strength profile to the target region."""
        self.span.commit()
        if self.active is None:
            return 0
        brush = self.brush if self.brush != "regions" else "value"
        with self.lock:
            return self._guard(
                lambda: self._flood(brush),
                default=0,
            )

    def _flood(self, brush: str) -> int:
        with self.rig.transaction(f"flood {brush}"):
            return self._flood_mask(brush, P.region_mask(self.rig, self.active, self.target))

    def _flood_mask(self, brush: str, mask: np.ndarray) -> int:
        """The weight brush at full profile on every vertex of ``mask`` (and its mirror image)."""
        mirror = self.mirror()
        if mirror is not None:
            mask = mirror.mirror_mask(mask)
        return P.flood(
            self.rig, self.active, brush, self.target, value=self.brush_value, strength=self.brush_strength,
            sign=-1.0 if self.op == "subtract" else 1.0, selection=mask,
        )  # fmt: skip

    def clear_corrections(self) -> None:
        """Remove the active deformer's weight corrections (offsets and overrides)."""
        self.span.commit()
        if self.active is not None:
            with self.lock:
                self._guard(lambda: self.rig.clear_edits(self.active))

    def _region_op(self, fn: Any, mirrored: bool = False) -> None:
        self.span.commit()
        if self.active is None:
            return
        kw = {"mirror": self.mirror()} if mirrored else {}
        with self.lock:
            self._guard(lambda: fn(self.rig, self.active, self.target, **kw))

    def grow(self) -> None:
        """Grow the target region by one ring (and its mirror image with symmetry on)."""
        self._region_op(P.grow, mirrored=True)

    def shrink(self) -> None:
        """Shrink the target region by one ring (and its mirror image with symmetry on)."""
        self._region_op(P.shrink, mirrored=True)

    def invert(self) -> None:
        """Invert the target region."""
        self._region_op(P.invert)

    def clear(self) -> None:
        """Empty the target region."""
        self._region_op(P.clear)

    def undo(self) -> str | None:
        """Undo the last edit (a whole brush stroke, a whole curve drag)."""
        self.span.commit()
        with self.lock:
            label = self._guard(self.rig.undo)
        self._note(f"undid {label}" if label else "nothing to undo")
        return label

    def redo(self) -> str | None:
        """Redo the last undone edit."""
        self.span.commit()
        with self.lock:
            label = self._guard(self.rig.redo)
        self._note(f"redid {label}" if label else "nothing to redo")
        return label


class PoseActions:
    """The Pivot tool and the pose sliders of the active deformer's control."""

    def place_pivot(self, ndc: Any) -> np.ndarray | None:
        """Put the active deformer's joint in the middle of the limb under ``ndc`` (front and back
        surface along the view ray, on the surface as displayed, mapped to rest); a deformer
        without a control gets a joint there. Returns the pivot, or None off the mesh."""
        if self.active is None:
            return None
        with self.lock:
            g = self.gestures
            hits = P.limb_hits(g.shown_mesh(), self.viewport.view_projection(), ndc)
            if not hits:
                return None
            shown = g._shown
            rest = [p if shown is None else P.to_rest(self.mesh, shown, f, p) for f, p in hits]
            pivot = 0.5 * (rest[0] + rest[-1])
            self._guard(lambda: self._set_pivot(pivot))
        return pivot

    def _set_pivot(self, pivot: np.ndarray) -> None:
        ctl = self.rig[self.active].control
        if ctl is None:
            self.rig.set_control(self.active, CT.MatrixControl(pivot=pivot))
        elif isinstance(ctl, CT.MatrixControl):
            with self.rig.edit_control(self.active) as joint:
                joint.pivot = np.asarray(pivot, dtype=np.float64)
        else:
            raise ControlError(
                f"Pivot places a joint; {self.active!r} has a {ctl.kind} control. Choose Joint (matrix) under Control"
            )

    def _on_pose(self, translate: np.ndarray, rotate: np.ndarray) -> None:
        if self.active is None or self.rig[self.active].control is None:
            return
        d = self.rig[self.active]
        self.span.open(f"move {self.active}")
        with self.lock:
            self._guard(lambda: d.control.assign(P.posed(d.control, translate, rotate)))
        self.span.commit_later(IDLE_COMMIT_S)
        self.request_recompute()

    def reset_pose(self) -> None:
        """Put the active deformer's control at rest (identity joint, undeformed lattice ...)."""
        if self.active is None or self.rig[self.active].control is None:
            return
        self.span.commit()
        d = self.rig[self.active]
        with self.lock, self.rig.transaction(f"rest {self.active}"):
            d.control.assign(P.rest_of(d.control))
        self._sync_pose()

    @property
    def pose_sliders(self) -> list[W.FloatSlider]:
        """Move X/Y/Z, Rotate X/Y/Z."""
        return self.pose.sliders

    def _sync_pose(self) -> None:
        d = self.rig[self.active] if self.active in self.rig else None
        self.pose.show(getattr(d, "control", None))
