"""Skinning: the points moved by the deformers' controls, weighted, and what skinned exports write.

``P + sum_i w_i * (control_i(P) - P)`` with the blended weights (:func:`deform`): in "normalize"
mode (the weights sum to 1 where any is non-zero) this is the weighted sum of the controls'
results, linear blend skinning for matrix controls; in "anchor" mode the remainder ``1 - sum w``
keeps the rest position. :func:`skin_mesh` gives the triangle mesh and per-vertex weights that
glTF and USD write (a parametric model's tessellation, weighted through its rational basis);
:func:`joint_pivots` and :func:`joint_matrices` place and pose one joint per deformer.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import RigError
from .mesh import Mesh
from .model import Model, is_parametric

__all__ = ["deform", "deformed_model", "joint_matrices", "joint_pivots", "skin_mesh"]


def deform(rest: np.ndarray, weights: Any, controls: Sequence[Any]) -> np.ndarray:
    """The rest points moved by each control, weighted: ``P + sum_i w_i * (control_i(P) - P)``.

    Parameters
    ----------
    rest : (n, 3) float64
    weights : (n, k) array_like
        Blended weights, one column per control.
    controls : sequence of k controls or None
        Each with ``deform(points) -> points``; None (or an identity) moves nothing. Only the
        rows with a non-zero weight are passed to a control.

    Returns
    -------
    (n, 3) float64
        A new array.
    """
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (len(rest), len(controls)):
        raise RigError(f"weights must have shape {(len(rest), len(controls))}, got {w.shape}")
    out = np.array(rest, dtype=np.float64, copy=True)
    for j, ctl in enumerate(controls):
        if ctl is None or _is_identity(ctl):
            continue
        col = w[:, j]
        rows = np.flatnonzero(col != 0.0)
        if not len(rows):
            continue
        moved = np.asarray(ctl.deform(rest[rows]), dtype=np.float64)
        out[rows] += col[rows, None] * (moved - rest[rows])
    return out


def _is_identity(ctl: Any) -> bool:
    """True for a control that says it moves nothing (one that cannot tell is asked to deform)."""
    if not hasattr(ctl, "is_identity"):
        return False
    try:
        return bool(ctl.is_identity())
    except NotImplementedError:
        return False


def deformed_model(model: Model, moved: np.ndarray) -> Model:
    """The model posed: a Mesh with ``moved`` as its vertices, or a NurbsSurface / SplineCurve with
    ``moved`` (n, 3) as its control points (same degree, knots and rational weights)."""
    if is_parametric(model):
        return model.with_points(moved)
    return Mesh(moved, model.faces, name=model.name)


def skin_mesh(model: Model, weights: np.ndarray, resolution: int = 8) -> tuple[Mesh, np.ndarray]:
    """The triangle mesh and per-vertex weights that skinned exports (glTF, USD) write.

    Parameters
    ----------
    model : Mesh, NurbsSurface or SplineCurve
    weights : (n, k) float64
        Blended weights on the model's points (a parametric model's control points).
    resolution : int
        Quads per knot span of a NURBS surface's tessellation.

    Returns
    -------
    mesh : Mesh
        The mesh itself; a NURBS surface's tessellation; a spline curve's thin tube.
    weights : (m, k) float64
        ``weights`` on a mesh; else the CV weights interpolated with the rational basis (clipped
        to [0, 1]), so the skin moves the tessellation as the posed CVs move the surface under
        translations.
    """
    if not is_parametric(model):
        return model, weights
    tess = model.tessellation(resolution) if hasattr(model, "shape") else model.tube()
    return tess.mesh, np.clip(tess.interpolate(weights), 0.0, 1.0)


def joint_pivots(positions: Sequence[Any], raw: np.ndarray | None, points: Mesh) -> np.ndarray:
    """Where each deformer's joint sits: its control position, else its weight-weighted centroid.

    Parameters
    ----------
    positions : sequence of k (3,) arrays or None
        Each deformer's ``control_position``.
    raw : (n, k) float64 or None
        Each deformer's own weights (needed only where a position is None).
    points : Mesh or ControlNet
        What the weights live on; its centroid stands in for a deformer that weighs nothing.

    Returns
    -------
    (k, 3) float64
    """
    out = []
    for j, p in enumerate(positions):
        if p is None:
            if raw is None:
                raise RigError("joint_pivots needs the deformers' own weights where a position is missing")
            w = raw[:, j]
            tot = float(w.sum())
            p = (w @ points.vertices) / tot if tot > 0 else points.centroid
        out.append(np.asarray(p, dtype=np.float64))
    return np.array(out, dtype=np.float64).reshape(-1, 3)


def joint_matrices(controls: Sequence[Any]) -> list[np.ndarray | None]:
    """The posed 4x4 of each matrix control (a joint), None for other controls and none."""
    return [c.matrix if getattr(c, "kind", None) == "matrix" else None for c in controls]
