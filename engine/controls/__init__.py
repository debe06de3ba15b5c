"""Deformation controls: the things that move (the patent's FIG. 6: matrix, lattice, curve, surface).

A control maps rest positions to fully-weighted deformed positions: ``control.deform(points)``
is where each point would go with weight 1. The Rig blends those results with the deformers'
weights (``P + sum_i w_i * (control_i(P) - P)``).

Every control has

- ``kind``: ``"matrix"``, ``"lattice"``, ``"curve"`` or ``"surface"``;
- ``position``: a (3,) float64 point, the place the control sits at rest; a Deformer with neither
  a focal nor an unaffected region grows its focal region from the vertices closest to it;
- ``deform(points) -> (n, 3)``;
- ``to_dict()`` (JSON-able) and the module function :func:`control_from_dict`;
- ``copy()`` and equality by value.

No pickle: a control is saved as its ``to_dict()``.
"""

from __future__ import annotations

from .base import CONTROL_KINDS, Control, control_from_dict
from .curve import CurveControl, closest_points_on_polyline
from .lattice import LatticeControl
from .matrix import MatrixControl, rotation_matrix
from .surface import SurfaceControl, closest_points_on_triangles

__all__ = [
    "CONTROL_KINDS",
    "Control",
    "CurveControl",
    "LatticeControl",
    "MatrixControl",
    "SurfaceControl",
    "closest_points_on_polyline",
    "closest_points_on_triangles",
    "control_from_dict",
    "rotation_matrix",
]
