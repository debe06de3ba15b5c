"""Hand-built NURBS test models whose geometry is known in closed form.

Each builder returns the model plus what a test needs to compute the exact answer (row index,
Greville angle, ...), so expected numbers never come from the code under test.
"""

from __future__ import annotations

import numpy as np
from falloff.engine import NurbsSurface, SplineCurve


def flat_plane(rows: int = 61, columns: int = 4, width: float = 0.3):
    """A flat bicubic plane whose control points form the FIG. 5C strip: y = row / (rows - 1).

    Control point (i, j) sits at x = width * i / (columns - 1), y = j / (rows - 1); u runs across
    the columns, v along the rows. Returns the surface and the row index of each control point
    (C order, ``i * rows + j``).
    """
    X, Y = np.meshgrid(np.linspace(0.0, width, columns), np.linspace(0.0, 1.0, rows), indexing="ij")
    P = np.stack([X, Y, np.zeros_like(X)], axis=-1)
    row = np.tile(np.arange(rows), columns)
    return NurbsSurface(P, degree=(3, 3), name="plane"), row


def half_cylinder(radius: float = 1.0, arcs: int = 4, length: float = 0.5, rows: int = 3):
    """An exact rational half cylinder: ``arcs`` rational quadratic arcs of pi / arcs each.

    The textbook construction (Piegl & Tiller, section 7.5): arc ends on the circle with weight
    1, each arc's middle control point at radius R / cos(a / 2), weight cos(a / 2), double
    interior knots. Along z it is linear with ``rows`` control points.

    Returns
    -------
    surface : NurbsSurface
    column : (n,) int
        The circle index k of each control point (0 .. 2 arcs).
    theta : (2 arcs + 1,) float
        Angle of each column's Greville point: k * a / 2 (an arc's middle control point pulls
        hardest at the arc's middle, by symmetry).
    """
    a = np.pi / arcs
    k = np.arange(2 * arcs + 1)
    ang = k * a / 2
    middle = k % 2 == 1
    rad = np.where(middle, radius / np.cos(a / 2), radius)
    w = np.where(middle, np.cos(a / 2), 1.0)
    zs = np.linspace(0.0, length, rows)
    P = np.stack(np.broadcast_arrays((rad * np.cos(ang))[:, None], (rad * np.sin(ang))[:, None], zs[None, :]), -1)
    ku = np.r_[0, 0, 0, np.repeat(np.arange(1, arcs), 2), arcs, arcs, arcs].astype(float)
    srf = NurbsSurface(P, degree=(2, 1), knots=(ku, None), weights=np.repeat(w[:, None], rows, axis=1), name="halfcyl")
    return srf, np.repeat(k, rows), ang


def circle_arc_curve(radius: float = 2.0, arcs: int = 3, angle: float = np.pi):
    """An exact rational circular arc of ``angle`` made of ``arcs`` quadratic pieces, in z = 0.

    Returns the curve and the angle of each control point's Greville point (k * angle / (2 arcs)).
    """
    a = angle / arcs
    k = np.arange(2 * arcs + 1)
    ang = k * a / 2
    middle = k % 2 == 1
    rad = np.where(middle, radius / np.cos(a / 2), radius)
    P = np.stack([rad * np.cos(ang), rad * np.sin(ang), np.zeros_like(ang)], axis=1)
    knots = np.r_[0, 0, 0, np.repeat(np.arange(1, arcs), 2), arcs, arcs, arcs].astype(float)
    w = np.where(middle, np.cos(a / 2), 1.0)
    return SplineCurve(P, degree=2, knots=knots, weights=w, name="arc"), ang
