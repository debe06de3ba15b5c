"""The editor's state as traitlets: mode, tool, target, op, display, brush, its values and symmetry.

``WeightEditor`` links each trait to its toolbar buttons (``traitlets.link``), so the buttons and
the code never disagree: ``editor.mode = "paint"`` presses Paint, a click on Weights sets
``editor.display``. A value the editor does not have is refused with an
:class:`EditorStateError` that names the choices, before any button or observer sees it.
"""

from __future__ import annotations

from typing import Any

import traitlets as T
from falloff.engine import FalloffError
from falloff.engine import paint as P

from .layout import DISPLAYS, TOOLS

#: The values each choice trait takes (the toolbar's buttons).
CHOICES: dict[str, tuple[str, ...]] = {
    "mode": ("orbit", "paint"),
    "tool": tuple(v for _, v in TOOLS),
    "target": ("focal", "falloff", "erase"),
    "op": ("add", "subtract"),
    "display": tuple(v for _, v in DISPLAYS),
    "brush": tuple(P.BRUSHES),
}
AXES = ("x", "y", "z")


class EditorStateError(FalloffError, T.TraitError):
    """An editor state set to a value it does not have; the message lists the ones it has."""


class EditorState(T.HasTraits):
    """The traits of the editor's state (a mixin of ``WeightEditor``, which links them to buttons).

    ``symmetry`` builds the mesh's mirror map for the axis (``self.rig.mirror(axis)``, cached), so
    an error there is raised when it is set, not in the middle of a stroke.
    """

    mode = T.Unicode("orbit")
    tool = T.Unicode("brush")
    target = T.Unicode("focal")
    op = T.Unicode("add")
    display = T.Unicode("regions")
    brush = T.Unicode("regions")
    brush_value = T.Float(1.0)
    brush_strength = T.Float(0.5)
    brush_softness = T.Float(0.5)
    symmetry = T.Unicode(None, allow_none=True)

    @T.validate(*CHOICES)
    def _check_choice(self, proposal: Any) -> str:
        name, value = proposal["trait"].name, proposal["value"]
        if value not in CHOICES[name]:
            raise EditorStateError(f"{name} must be one of {', '.join(map(repr, CHOICES[name]))}, got {value!r}")
        return value

    @T.validate("brush_value", "brush_strength", "brush_softness")
    def _check_share(self, proposal: Any) -> float:
        name, value = proposal["trait"].name, float(proposal["value"])
        if not 0.0 <= value <= 1.0:
            raise EditorStateError(f"{name} is a share in [0, 1], got {value}")
        return value

    @T.validate("symmetry")
    def _check_symmetry(self, proposal: Any) -> str | None:
        axis = proposal["value"] or None
        if axis is None:
            return None
        axis = str(axis).lower()
        if axis not in AXES:
            raise EditorStateError(f"symmetry is an axis 'x', 'y' or 'z' (or None: off), got {proposal['value']!r}")
        self.rig.mirror(axis)  # the mirror map, built now (an engine error surfaces here)
        return axis
