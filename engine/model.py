"""What a Rig can hold: a triangle mesh, or a parametric model weighed on its control points.

- :class:`~falloff.engine.mesh.Mesh`: the points are its vertices, the metrics are the mesh's.
- :class:`~falloff.engine.nurbs.NurbsSurface` and :class:`~falloff.engine.spline.SplineCurve`: the
  points are the control points (``model.net``, a :class:`~falloff.engine.cvnet.ControlNet`), the
  metrics are those of ``docs/PARAMETRIC.md``.
"""

from __future__ import annotations

import os
from typing import Any

from .errors import NurbsError, NurbsFileError
from .mesh import Mesh
from .nurbs import NurbsSurface
from .spline import SplineCurve

#: A model a Rig holds.
Model = Mesh | NurbsSurface | SplineCurve

PARAMETRIC = (NurbsSurface, SplineCurve)


def is_parametric(model: Any) -> bool:
    """True for a NURBS surface or spline curve."""
    return isinstance(model, PARAMETRIC)


def coerce_model(obj: Any) -> Model | None:
    """``obj`` as a model: a Mesh or parametric model itself; a path (``.3dm``: its first surface,
    else its first curve; any other extension: a mesh file); a trimesh-like object. None otherwise."""
    if isinstance(obj, PARAMETRIC):
        return obj
    if isinstance(obj, str | os.PathLike) and os.fspath(obj).lower().endswith(".3dm"):
        try:
            return NurbsSurface.load(obj)
        except NurbsFileError as exc:
            if "has no surface" not in str(exc):
                raise
            return SplineCurve.load(obj)
    return Mesh.coerce(obj)


def model_from_dict(d: Any) -> NurbsSurface | SplineCurve:
    """A parametric model from its :meth:`to_dict` form."""
    kind = d.get("kind") if isinstance(d, dict) else None
    if kind == "nurbs_surface":
        return NurbsSurface.from_dict(d)
    if kind == "spline_curve":
        return SplineCurve.from_dict(d)
    raise NurbsError(f"unknown parametric model kind {kind!r}; expected 'nurbs_surface' or 'spline_curve'")
