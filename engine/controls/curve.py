"""The curve (wire) control: points follow their closest point on a rest polyline."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ControlError
from .base import BLOCK, MovedPoints, as_points


def closest_points_on_polyline(points: Any, polyline: Any) -> tuple[np.ndarray, np.ndarray]:
    """Find each point's closest point on a polyline.

    Parameters
    ----------
    points : (n, 3) array_like
    polyline : (k, 3) array_like, k >= 2

    Returns
    -------
    segment : (n,) int64
        Index s of the closest segment (between polyline[s] and polyline[s + 1]).
    t : (n,) float64
        Parameter in [0, 1] along that segment.
    """
    p = as_points(points)
    c = as_points(polyline, "polyline")
    a = c[:-1]
    d = c[1:] - a
    dd = np.einsum("ij,ij->i", d, d)
    safe = np.where(dd > 0.0, dd, 1.0)
    seg = np.empty(len(p), dtype=np.int64)
    tt = np.empty(len(p), dtype=np.float64)
    for start in range(0, len(p), BLOCK):
        q = p[start : start + BLOCK]
        rel = q[:, None, :] - a[None, :, :]
        t = np.clip(np.einsum("psc,sc->ps", rel, d) / safe, 0.0, 1.0)
        t[:, dd == 0.0] = 0.0
        diff = rel - t[:, :, None] * d[None, :, :]
        dist = np.einsum("psc,psc->ps", diff, diff)
        best = np.argmin(dist, axis=1)
        seg[start : start + len(q)] = best
        tt[start : start + len(q)] = t[np.arange(len(q)), best]
    return seg, tt


class CurveControl(MovedPoints):
    """A wire-like control: each point follows the displacement of its closest rest-curve point.

    The closest point on the rest polyline (segment s, parameter t) is found for each point; the
    point moves by ``(1 - t) * (deformed[s] - rest[s]) + t * (deformed[s+1] - rest[s+1])``. The
    falloff with distance from the wire comes from the deformer's weights.

    Parameters
    ----------
    rest : (k, 3) array_like, k >= 2
        The control polyline at rest.
    deformed : (k, 3) array_like, optional
        The moved polyline; the rest polyline when omitted.
    """

    kind = "curve"

    @classmethod
    def from_dict(cls, d: dict) -> CurveControl:
        """Rebuild from :meth:`to_dict` output."""
        return cls(d["rest"], d.get("deformed"))
    _rest = "rest"
    _what = "polyline"

    def __init__(self, rest: Any, deformed: Any = None) -> None:
        r = as_points(rest, "rest polyline")
        if len(r) < 2:
            raise ControlError(f"a curve control needs at least 2 points, got {len(r)}")
        self.rest = r
        self.deformed = r.copy() if deformed is None else deformed

    @property
    def position(self) -> np.ndarray:
        """The midpoint (by arc length) of the rest polyline, (3,) float64."""
        seg = np.linalg.norm(np.diff(self.rest, axis=0), axis=1)
        total = float(seg.sum())
        if total == 0.0:
            return self.rest[0].copy()
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        half = total / 2.0
        s = int(np.clip(np.searchsorted(cum, half, side="right") - 1, 0, len(seg) - 1))
        t = (half - cum[s]) / seg[s] if seg[s] > 0 else 0.0
        return self.rest[s] + t * (self.rest[s + 1] - self.rest[s])

    def deform(self, points: Any) -> np.ndarray:
        """Move ``points`` (n, 3) with the closest point of the rest polyline (a wire deformer).

        Returns
        -------
        (n, 3) float64
        """
        p = as_points(points)
        if len(p) == 0:
            return p.copy()
        seg, t = closest_points_on_polyline(p, self.rest)
        disp = self._deformed - self.rest
        return p + (1.0 - t)[:, None] * disp[seg] + t[:, None] * disp[seg + 1]

    def to_dict(self) -> dict:
        """Plain data for :func:`control_from_dict` (JSON-safe)."""
        return {"kind": self.kind, "rest": self.rest.tolist(), "deformed": self._deformed.tolist()}
