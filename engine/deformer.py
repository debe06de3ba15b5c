"""A deformer: the plain description of where one deformation acts.

Its regions, metric, warp, limits, corrections (offsets and overrides, parsed and checked by
:mod:`falloff.engine.corrections`), control and position; a ``revision`` that grows on every
change, a content ``fingerprint()`` and a JSON-able ``to_dict()``. The weights themselves are
computed by the patent's pipeline in :mod:`falloff.engine.weights` (``Deformer.weights`` and
``Deformer.evaluate`` call it), which keeps each deformer's last distances.
"""

from __future__ import annotations

import hashlib
import json
import weakref
from typing import TYPE_CHECKING, Any

import numpy as np

from ._checks import vertex_indices
from .controls import control_from_dict
from .corrections import correction_pairs, without
from .cvnet import points_of
from .distance import metric_name
from .errors import ControlError, RegionError, WarpError, qclip
from .warp import KINDS as WARP_KINDS
from .warp import Warp
from .weights import Evaluation, evaluate, weigh

if TYPE_CHECKING:
    from .mesh import Mesh


class Deformer:
    """Where one deformation acts: focal and falloff regions, metric, warp, limits, corrections.

    Parameters
    ----------
    name : str
        Display name (also the glTF joint name).
    focal, falloff : indices, bool mask or None
        Painted regions. Either may be empty: the missing region is inferred (see
        :mod:`falloff.engine.regions`). Overlap: focal wins.
    metric : {"surface", "edges", "space", "exact"}
        Across surface (geodesic, fast marching), along edges, through space, or across surface
        exactly (window propagation: exact, slower; for baking and checking).
    warp : Warp or str, optional
        Reshapes W; default :meth:`Warp.cubic` (smooth at both ends). A kind's name
        (``"linear"``, ``"cubic"``, ...) stands for that kind with its default points.
    max_weight, min_weight : float
        Weight of the focal region and of the falloff boundary (claims 5 and 6), 0 <= min <= max <= 1.
    offsets, overrides : dict or (indices, values), optional
        Weight corrections: added after the warp, or replacing the computed weight.
    control : object, optional
        The deformation control (see :mod:`falloff.engine.controls`); its ``position`` is used
        when neither a focal nor an unaffected region exists.
    position : (3,) array_like, optional
        Explicit control position for that case (wins over ``control.position``).
    """

    def __init__(
        self,
        name: str,
        focal: Any = None,
        falloff: Any = None,
        metric: str = "surface",
        warp: Warp | None = None,
        max_weight: float = 1.0,
        min_weight: float = 0.0,
        offsets: Any = None,
        overrides: Any = None,
        control: Any = None,
        position: Any = None,
    ) -> None:
        self.revision = 0
        object.__setattr__(self, "_rigs", weakref.WeakSet())  # filled by Rig.add
        self.name = name
        self._focal = self._selection(focal, "focal")
        self._falloff = self._selection(falloff, "falloff")
        self.metric = metric
        self.warp = Warp.cubic() if warp is None else warp
        self._max = 1.0
        self._min = 0.0
        self.set_limits(max_weight, min_weight)
        self._offsets = correction_pairs(offsets, "offsets")
        self._overrides = correction_pairs(overrides, "overrides")
        if self._overrides[1].size and ((self._overrides[1] < 0) | (self._overrides[1] > 1)).any():
            raise RegionError("override values must lie in [0, 1]")
        self.control = control
        self.position = position

    # ------------------------------------------------------------------ inputs
    @staticmethod
    def _selection(sel: Any, what: str) -> np.ndarray | tuple[str, np.ndarray]:
        """Indices (mesh-independent) or, for a bool mask, the mask kept to check its length later."""
        if sel is None:
            return np.zeros(0, dtype=np.int64)
        try:
            arr = np.asarray(sel if not isinstance(sel, range | set | frozenset) else sorted(sel))
        except (TypeError, ValueError):  # ragged nesting, unsortable sets
            raise RegionError(f"{what} must be a flat list of vertex indices or a bool mask") from None
        if arr.dtype == bool:
            if arr.ndim != 1:
                raise RegionError(f"{what} mask must be one-dimensional")
            return vertex_indices(arr, None, what), len(arr)  # type: ignore[return-value]
        # Checked against the mesh at evaluation (check()); here that they are valid indices.
        return vertex_indices(arr, None, what)

    def _touch(self) -> None:
        self.revision += 1

    def __setattr__(self, key: str, value: Any) -> None:
        if key == "metric":
            value = metric_name(value)
        elif key == "warp":
            if isinstance(value, str):  # a warp kind by name: Deformer(warp="cubic")
                if value not in WARP_KINDS:
                    raise WarpError(f"unknown warp {qclip(value, 40)}; choose one of {', '.join(WARP_KINDS)}")
                value = Warp(value)
            if not isinstance(value, Warp):
                raise WarpError(
                    f"warp must be a falloff.engine.Warp (e.g. Warp.cubic()) or one of {', '.join(WARP_KINDS)}, "
                    f"got {type(value).__name__}"
                )
        elif key == "name":
            if not isinstance(value, str) or not value.strip():
                raise RegionError("a deformer needs a non-empty name (a str)")
            try:
                value.encode("utf-8")
            except UnicodeEncodeError:
                raise RegionError(
                    f"deformer name {qclip(value, 60)} holds a lone surrogate, which no file can store; rename it"
                ) from None
            for rig in list(self.__dict__.get("_rigs", ())):  # the rigs holding it keep names unique
                rig._check_name(self, value)
        elif key == "position" and value is not None:
            try:
                p = np.asarray(value, dtype=np.float64).ravel()
            except (TypeError, ValueError):
                p = np.zeros(0)
            if p.shape != (3,) or not np.isfinite(p).all():
                raise ControlError("position must be three finite numbers (x, y, z)")
            value = p
        object.__setattr__(self, key, value)
        if key in ("metric", "warp", "position", "control", "name") and "revision" in self.__dict__:
            self._touch()

    @property
    def focal(self) -> np.ndarray:
        """Sorted unique int64 indices of the painted focal region."""
        return self._indices(self._focal)

    @focal.setter
    def focal(self, sel: Any) -> None:
        self._focal = self._selection(sel, "focal")
        self._touch()

    @property
    def falloff(self) -> np.ndarray:
        """Sorted unique int64 indices of the painted falloff region."""
        return self._indices(self._falloff)

    @falloff.setter
    def falloff(self, sel: Any) -> None:
        self._falloff = self._selection(sel, "falloff")
        self._touch()

    @staticmethod
    def _indices(sel: Any) -> np.ndarray:
        return sel[0] if isinstance(sel, tuple) else sel

    @property
    def max_weight(self) -> float:
        """The upper limit applied after the warp (the patent's maximum), in [0, 1]."""
        return self._max

    @max_weight.setter
    def max_weight(self, value: float) -> None:
        self.set_limits(value, self._min)

    @property
    def min_weight(self) -> float:
        """The lower limit applied after the warp (the patent's minimum), in [0, 1]."""
        return self._min

    @min_weight.setter
    def min_weight(self, value: float) -> None:
        self.set_limits(self._max, value)

    def set_limits(self, max_weight: float, min_weight: float) -> None:
        """Set both weight limits at once (claims 5 and 6): 0 <= min_weight <= max_weight <= 1."""
        try:
            hi, lo = float(max_weight), float(min_weight)
        except (TypeError, ValueError):
            raise RegionError(f"weight limits must be numbers, got {max_weight!r} and {min_weight!r}") from None
        if not (np.isfinite(hi) and np.isfinite(lo)) or not 0.0 <= lo <= hi <= 1.0:
            raise RegionError(
                f"weight limits need 0 <= min_weight <= max_weight <= 1, got min {lo}, max {hi}"
            )
        self._max, self._min = hi, lo
        self._touch()

    @property
    def offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """(indices, values) added to the computed weights."""
        return self._offsets

    @property
    def overrides(self) -> tuple[np.ndarray, np.ndarray]:
        """(indices, values) that replace the computed weights."""
        return self._overrides

    def set_offsets(self, indices: Any, values: Any) -> None:
        """Add ``values`` to the weights of ``indices`` (merged with earlier offsets)."""
        new = correction_pairs((indices, values), "offsets")
        self._offsets = correction_pairs(self._merge(self._offsets, new), "offsets")
        self._touch()

    def set_overrides(self, indices: Any, values: Any) -> None:
        """Fix the weights of ``indices`` to ``values`` in [0, 1] (merged with earlier overrides)."""
        new = correction_pairs((indices, values), "overrides")
        if ((new[1] < 0) | (new[1] > 1)).any():
            raise RegionError("override values must lie in [0, 1]")
        self._overrides = correction_pairs(self._merge(self._overrides, new), "overrides")
        self._touch()

    @staticmethod
    def _merge(old: tuple[np.ndarray, np.ndarray], new: tuple[np.ndarray, np.ndarray]):
        return np.r_[old[0], new[0]], np.r_[old[1], new[1]]

    def clear_offsets(self, indices: Any = None) -> None:
        """Remove offsets (all, or those of ``indices``)."""
        self._offsets = without(self._offsets, indices)
        self._touch()

    def clear_overrides(self, indices: Any = None) -> None:
        """Remove overrides (all, or those of ``indices``)."""
        self._overrides = without(self._overrides, indices)
        self._touch()

    @property
    def control_position(self) -> np.ndarray | None:
        """The position used when neither focal nor unaffected region exists, or None."""
        if self.position is not None:
            return self.position
        pos = getattr(self.control, "position", None)
        if pos is None:
            return None
        try:
            p = np.asarray(pos, dtype=np.float64).reshape(3)
        except (TypeError, ValueError):
            p = np.full(3, np.nan)
        if not np.all(np.isfinite(p)):
            raise ControlError(
                f"{self.name}: its control's position is {qclip(pos, 60)}, not three finite numbers (x, y, z); "
                "fix the control"
            )
        return p

    # ------------------------------------------------------------------ evaluation
    def validate(self, mesh: Mesh) -> None:
        """Raise :class:`RegionError` if a selection or correction does not fit ``mesh``."""
        mesh = points_of(mesh)
        n = mesh.n_vertices
        for what, sel in (("focal", self._focal), ("falloff", self._falloff)):
            if isinstance(sel, tuple):
                if sel[1] != n:
                    raise RegionError(
                        f"{self.name}: {what} mask has {sel[1]} entries but {mesh.name} has {n} vertices; "
                        "the region was painted on another mesh: repaint it on this one"
                    )
            elif len(sel) and sel[-1] >= n:
                raise RegionError(
                    f"{self.name}: {what} index {int(sel[-1])} is out of range: {mesh.name} has vertices 0..{n - 1}; "
                    "the region was painted on another mesh: repaint it on this one"
                )
        for what, (idx, _) in (("offsets", self._offsets), ("overrides", self._overrides)):
            if len(idx) and idx[-1] >= n:
                raise RegionError(f"{self.name}: {what} index {int(idx[-1])} is out of range (0..{n - 1})")

    def evaluate(self, mesh: Mesh) -> Evaluation:
        """All intermediate quantities of :meth:`weights` (distances, raw and warped W).

        See :func:`falloff.engine.weights.evaluate`, where the patent's pipeline lives.

        Parameters
        ----------
        mesh : Mesh, NurbsSurface or SplineCurve
            A parametric model is weighed on its control points (n = its number of CVs).

        Returns
        -------
        Evaluation
        """
        return evaluate(self, mesh)

    def weights(self, mesh: Mesh) -> np.ndarray:
        """Deformation weights of every vertex (:func:`falloff.engine.weights.weigh`).

        Parameters
        ----------
        mesh : Mesh, NurbsSurface or SplineCurve
            A parametric model is weighed on its control points (n = its number of CVs).

        Returns
        -------
        (n,) float64
            In [0, 1]: ``max_weight`` on focal vertices, 0 on unaffected ones.
        """
        return weigh(self, mesh)

    # ------------------------------------------------------------------ identity and saving
    def fingerprint(self) -> str:
        """A content hash of everything that affects the weights (for caches and resumable bakes)."""
        h = hashlib.sha256()
        for arr in (self.focal, self.falloff, *self._offsets, *self._overrides):
            h.update(np.ascontiguousarray(arr).tobytes())
            h.update(b"|")
        extra = {
            "metric": self.metric,
            "warp": self.warp.to_dict(),
            "limits": [self._max, self._min],
            "position": None if self.control_position is None else self.control_position.tolist(),
        }
        h.update(json.dumps(extra, sort_keys=True).encode())
        return h.hexdigest()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able description (regions as index lists)."""
        d: dict[str, Any] = {
            "name": self.name,
            "focal": self.focal.tolist(),
            "falloff": self.falloff.tolist(),
            "metric": self.metric,
            "warp": self.warp.to_dict(),
            "max_weight": self._max,
            "min_weight": self._min,
            "offsets": [self._offsets[0].tolist(), self._offsets[1].tolist()],
            "overrides": [self._overrides[0].tolist(), self._overrides[1].tolist()],
            "position": None if self.position is None else self.position.tolist(),
        }
        if self.control is not None and hasattr(self.control, "to_dict"):
            d["control"] = self.control.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: Any) -> Deformer:
        """Rebuild a deformer from :meth:`to_dict` output (validated; raises FalloffError subclasses)."""
        if not isinstance(d, dict) or not isinstance(d.get("name"), str):
            raise RegionError("a saved deformer must be a dict with a 'name' string")
        control = None
        if d.get("control") is not None:
            control = control_from_dict(d["control"])
        return cls(
            d["name"],
            focal=d.get("focal") or None,
            falloff=d.get("falloff") or None,
            metric=d.get("metric", "surface"),
            warp=Warp.from_dict(d["warp"]) if d.get("warp") is not None else None,
            max_weight=d.get("max_weight", 1.0),
            min_weight=d.get("min_weight", 0.0),
            # _pairs validates whatever is stored there (a pair of lists, a mapping, or junk)
            offsets=d.get("offsets") or None,
            overrides=d.get("overrides") or None,
            control=control,
            position=d.get("position"),
        )

    def copy(self, name: str | None = None) -> Deformer:
        """An independent copy (the control object is shared unless it has ``copy()``)."""
        new = Deformer.from_dict({**self.to_dict(), "control": None})
        ctl = self.control
        new.control = ctl.copy() if hasattr(ctl, "copy") else ctl
        if name is not None:
            new.name = name
        return new

    def __repr__(self) -> str:
        return (
            f"Deformer({self.name!r}, focal={len(self.focal)} vertices, falloff={len(self.falloff)} vertices, "
            f"metric={self.metric!r}, warp={self.warp!r})"
        )
