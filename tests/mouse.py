"""The mouse as the browser reports it to a WeightEditor (no browser): screen positions and gestures.

- :func:`project`: where world points land on the screen (NDC), for a view-projection matrix.
- :func:`ndc_of`: the same through an editor's camera; :func:`ndc_of_vertex` for one mesh vertex.
- :func:`uv_of`: the screen-plane uv the pickers report for a mouse at an NDC position.
- :func:`gesture`: mouse down, moves, up, as the pickers report them.
"""

from __future__ import annotations

import numpy as np
from falloff.engine import selection as S
from falloff.widget import WeightEditor
from falloff.widget.viewport import PLANE_OVERSIZE


def project(points: np.ndarray, vpm: np.ndarray) -> np.ndarray:
    """NDC (k, 2) of world points (k, 3) under the 4 x 4 view-projection matrix ``vpm``."""
    h = np.c_[points, np.ones(len(points))] @ vpm.T
    return h[:, :2] / h[:, 3:4]


def ndc_of(ed: WeightEditor, points: np.ndarray) -> np.ndarray:
    """NDC (k, 2) of world points (k, 3) through the editor's camera."""
    return project(points, ed.viewport.view_projection())


def ndc_of_vertex(ed: WeightEditor, i: int) -> np.ndarray:
    """NDC (2,) of the editor mesh's vertex ``i`` (the engine's own projection)."""
    ndc, _ = S.project(ed.mesh, ed.viewport.view_projection())
    return ndc[i, :2]


def uv_of(ndc) -> list[float]:
    """The screen-plane uv the browser reports for a mouse at ``ndc`` (2,)."""
    x, y = ndc
    return [(x / PLANE_OVERSIZE + 1) / 2, (y / PLANE_OVERSIZE + 1) / 2]


def gesture(ed: WeightEditor, points_ndc) -> None:
    """Mouse down at the first point, moves through the rest, up at the last (as pickers report)."""
    vp = ed.viewport
    vp.screen_down.uv = uv_of(points_ndc[0])
    for p in points_ndc[1:]:
        vp.screen_move.uv = uv_of(p)
    vp.screen_up.uv = uv_of(points_ndc[-1])
    ed.wait()
