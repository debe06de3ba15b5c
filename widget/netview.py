"""The editor's view of a parametric model: the evaluated surface with its control net drawn over it.

A NURBS surface shows as its tessellation (a spline curve as a thin tube around it, so the mouse
can pick it), and its control points (CVs) as points coloured by their region, weight or blend,
joined by the hull lines of the control net. The weights live on the CVs; the surface is coloured
by the CVs' colours carried by the rational basis, and in the Deformed display it is the surface
evaluated from the deformed CVs. Brush, marquee and lasso select CVs
(:meth:`falloff.engine.nurbs.NurbsSurface.cvs_near`, and the selection module's screen tests on
the CVs), hovering names the nearest CV. Everything here is drawing: the math is the engine's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pythreejs as p3
from falloff.engine import Mesh, NurbsSurface, Rig

#: CV point size on screen, pixels; each sits on a dark square this much larger (an outline that
#: shows a light CV on a light surface).
POINT_SIZE = 8.0
OUTLINE = 3.0
HULL_COLOR = "#1a1a1a"


class NetView:
    """Display geometry and CV selection for a rig on a NURBS surface or spline curve.

    Parameters
    ----------
    rig : Rig
        A rig whose ``model`` is parametric.
    resolution : int
        Quads per knot span of the displayed surface (segments per span of a curve).
    """

    def __init__(self, rig: Rig, resolution: int = 8) -> None:
        self.rig = rig
        self.model = rig.model
        self.is_surface = isinstance(self.model, NurbsSurface)
        if self.is_surface:
            self.tess = self.model.tessellation(resolution)
        else:
            self.tess = self.model.tube(radius=0.01 * rig.mesh.scale, sides=10, resolution=2 * resolution)
        #: the triangle mesh the viewport draws and the mouse picks
        self.mesh: Mesh = self.tess.mesh
        self._rest = np.asarray(self.mesh.vertices, dtype=np.float64)
        cvs = np.asarray(self.model.points, dtype=np.float32)
        self.point_attr = p3.BufferAttribute(array=cvs)
        self.point_color = p3.BufferAttribute(array=np.full((len(cvs), 3), 0.5, dtype=np.float32))
        self.points = p3.Points(
            geometry=p3.BufferGeometry(attributes={"position": self.point_attr, "color": self.point_color}),
            material=p3.PointsMaterial(vertexColors="VertexColors", size=POINT_SIZE, sizeAttenuation=False,
                                       depthTest=False, transparent=True),
            name="cvs",
        )
        self.outline = p3.Points(
            geometry=p3.BufferGeometry(attributes={"position": self.point_attr}),
            material=p3.PointsMaterial(color=HULL_COLOR, size=POINT_SIZE + OUTLINE, sizeAttenuation=False,
                                       depthTest=False, transparent=True),
            name="cv-outlines",
        )
        self._edges = np.asarray(rig.mesh.edges, dtype=np.int64)
        self.hull_attr = p3.BufferAttribute(array=self._segments(cvs))
        self.hull = p3.LineSegments(
            geometry=p3.BufferGeometry(attributes={"position": self.hull_attr}),
            material=p3.LineBasicMaterial(color=HULL_COLOR, transparent=True, opacity=0.9, depthTest=False),
            name="hull",
        )
        #: the CV colours last drawn, (n, 3)
        self.cv_colors = np.full((len(cvs), 3), 0.5, dtype=np.float32)
        self._shown_cvs = Mesh(self.model.points, name="cvs")

    def _segments(self, cvs: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(cvs[self._edges].reshape(-1, 3), dtype=np.float32)

    def attach(self, viewport: Any) -> None:
        """Draw the control net in ``viewport`` (over the surface, in the mesh's coordinates)."""
        viewport.content.children = (*viewport.content.children, self.hull, self.outline, self.points)

    def show(self, cv_rgb: np.ndarray, cv_positions: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        """Colour the CVs (and move them, in the Deformed display); return the surface's colours
        and, when posed, its positions (the surface evaluated from the posed CVs)."""
        rgb = np.clip(np.asarray(cv_rgb, dtype=np.float64), 0.0, 1.0)
        self.cv_colors = rgb.astype(np.float32)
        self.point_color.array = np.ascontiguousarray(self.cv_colors)
        surface_rgb = np.clip(self.tess.interpolate(rgb), 0.0, 1.0)
        cvs = self.model.points if cv_positions is None else np.asarray(cv_positions, dtype=np.float64)
        if not np.array_equal(cvs, self._shown_cvs.vertices):
            self._shown_cvs = Mesh(cvs, name="cvs")
        with self.points.geometry.hold_sync():
            self.point_attr.array = np.ascontiguousarray(cvs, dtype=np.float32)
        self.hull_attr.array = self._segments(np.asarray(cvs, dtype=np.float32))
        if cv_positions is None:
            return surface_rgb, None
        # the basis is linear in the CVs: the rest tessellation plus the carried CV displacement
        moved = self._rest + self.tess.interpolate(cvs - self.model.points)
        return surface_rgb, moved

    def shown_cvs(self) -> Mesh:
        """The CVs where they are drawn now (posed in the Deformed display), as a point cloud."""
        return self._shown_cvs

    def brush(self, point: Any, radius: float) -> np.ndarray:
        """(n,) bool: the CVs a brush dab at a surface point selects."""
        return self.model.cvs_near(point, radius)

    def nearest(self, point: Any) -> int:
        """The CV the hover readout describes at a picked surface point."""
        return self.model.nearest_cv(point)

    def label(self, cv: int) -> str:
        """'CV (i, j)' on a surface, 'CV i' on a curve."""
        if self.is_surface:
            i, j = divmod(int(cv), self.model.shape[1])
            return f"CV ({i}, {j})"
        return f"CV {int(cv)}"
