"""The matrix control: a rigid or affine transform about a pivot."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ControlError
from .base import Control, as_points, as_vec3


def rotation_matrix(angle: float, axis: Any, *, degrees: bool = True) -> np.ndarray:
    """Return the 3x3 rotation by ``angle`` about ``axis`` (right-handed, Rodrigues' formula)."""
    a = as_vec3(axis, "rotation axis")
    norm = float(np.linalg.norm(a))
    if norm == 0.0:
        raise ControlError("rotation axis must not be the zero vector; pass e.g. (0, 0, 1)")
    x, y, z = a / norm
    theta = math.radians(angle) if degrees else float(angle)
    c, s = math.cos(theta), math.sin(theta)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


class MatrixControl(Control):
    """A joint: a 4x4 affine transform applied about a pivot.

    A point ``p`` goes to ``pivot + A (p - pivot) + t`` where ``matrix = [[A, t], [0, 1]]``; so
    the identity matrix leaves every point in place and a pure translation moves every point by
    ``t``. ``world_matrix()`` is the same map as one 4x4 (``T(pivot) @ matrix @ T(-pivot)``), the
    skinning matrix of linear blend skinning.

    Parameters
    ----------
    matrix : (4, 4) array_like, optional
        Local transform about the pivot; identity when omitted. The last row must be (0, 0, 0, 1).
    pivot : (3,) array_like, optional
        The joint's rest position (``.position``); the origin when omitted.
    """

    kind = "matrix"

    @classmethod
    def from_dict(cls, d: dict) -> MatrixControl:
        """Rebuild from :meth:`to_dict` output."""
        return cls(d.get("matrix"), d.get("pivot", (0.0, 0.0, 0.0)))

    def __init__(self, matrix: Any = None, pivot: Any = (0.0, 0.0, 0.0)) -> None:
        self.pivot = pivot
        self.matrix = np.eye(4) if matrix is None else matrix

    @property
    def pivot(self) -> np.ndarray:
        """The joint's rest position, (3,) float64 (checked on every assignment)."""
        return self._pivot

    @pivot.setter
    def pivot(self, value: Any) -> None:
        self._pivot = as_vec3(value, "pivot")

    @property
    def matrix(self) -> np.ndarray:
        """The (4, 4) local transform about the pivot (a copy; assign to change it)."""
        return self._matrix.copy()

    @matrix.setter
    def matrix(self, value: Any) -> None:
        try:
            m = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ControlError(f"matrix must be a 4x4 array of numbers: {exc}") from None
        if m.shape != (4, 4):
            raise ControlError(f"matrix must have shape (4, 4), got {m.shape}")
        if not np.all(np.isfinite(m)):
            raise ControlError("matrix contains NaN or infinite entries")
        if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
            raise ControlError("matrix must be affine: its last row must be (0, 0, 0, 1)")
        self._matrix = m.copy()

    @property
    def position(self) -> np.ndarray:
        """The pivot, (3,) float64."""
        return self.pivot.copy()

    def world_matrix(self) -> np.ndarray:
        """Return the 4x4 map from rest to deformed positions, ``T(pivot) @ matrix @ T(-pivot)``."""
        t = np.eye(4)
        t[:3, 3] = self.pivot
        ti = np.eye(4)
        ti[:3, 3] = -self.pivot
        return t @ self._matrix @ ti

    def _compose(self, m3: np.ndarray | None = None, t: np.ndarray | None = None) -> MatrixControl:
        step = np.eye(4)
        if m3 is not None:
            step[:3, :3] = m3
        if t is not None:
            step[:3, 3] = t
        self._matrix = step @ self._matrix
        return self

    def translate(self, offset: Any) -> MatrixControl:
        """Move by ``offset`` (applied after the current transform); returns self."""
        return self._compose(t=as_vec3(offset, "translation"))

    def rotate(self, angle: float, axis: Any = (0.0, 0.0, 1.0), *, degrees: bool = True) -> MatrixControl:
        """Rotate about the pivot by ``angle`` around ``axis`` (after the current transform)."""
        return self._compose(m3=rotation_matrix(angle, axis, degrees=degrees))

    def scale(self, factor: float | Sequence[float]) -> MatrixControl:
        """Scale about the pivot by a number or per-axis (sx, sy, sz) factors; returns self."""
        f = np.broadcast_to(np.asarray(factor, dtype=np.float64), (3,))
        if not np.all(np.isfinite(f)):
            raise ControlError(f"scale factors must be finite, got {f.tolist()}")
        return self._compose(m3=np.diag(f))

    def reset(self) -> MatrixControl:
        """Back to the identity transform; returns self."""
        self._matrix = np.eye(4)
        return self

    def is_identity(self) -> bool:
        """True when the matrix is exactly the identity (the control is at rest)."""
        return bool(np.array_equal(self._matrix, np.eye(4)))

    def deform(self, points: Any) -> np.ndarray:
        """Move ``points`` (n, 3) by the matrix about the pivot: ``pivot + A (p - pivot) + t``.

        Returns
        -------
        (n, 3) float64
            A new array (a copy at rest).
        """
        p = as_points(points)
        if self.is_identity():
            return p.copy()
        a = self._matrix[:3, :3]
        return self.pivot + (p - self.pivot) @ a.T + self._matrix[:3, 3]

    def to_dict(self) -> dict:
        """Plain data for :func:`control_from_dict` (JSON-safe)."""
        return {"kind": self.kind, "matrix": self._matrix.tolist(), "pivot": self.pivot.tolist()}
