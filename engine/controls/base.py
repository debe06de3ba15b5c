"""What every control is: the :class:`Control` base (each kind registers itself), the moved-points
base of the curve and surface controls, :func:`control_from_dict`, and the checks of the points and
vectors the controls are given."""

from __future__ import annotations

from typing import Any, Self

import numpy as np

from ..errors import ControlError

CONTROL_KINDS = ("matrix", "lattice", "curve", "surface")

# Points processed per block in the brute-force closest-point searches (memory ~ block * items).
BLOCK = 2048


def as_points(points: Any, what: str = "points") -> np.ndarray:
    """Validate an (n, 3) array of finite coordinates and return it as float64."""
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ControlError(f"{what} must be an (n, 3) array of numbers: {exc}") from None
    if arr.ndim == 1 and arr.shape[0] == 3:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ControlError(f"{what} must have shape (n, 3), got {arr.shape}; pass one row per point")
    if not np.all(np.isfinite(arr)):
        raise ControlError(f"{what} contain NaN or infinite coordinates; fix or drop those rows")
    return arr


def as_vec3(value: Any, what: str) -> np.ndarray:
    """Validate a finite 3-vector and return it as (3,) float64."""
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ControlError(f"{what} must be 3 numbers: {exc}") from None
    if arr.shape != (3,):
        raise ControlError(f"{what} must be 3 numbers (x, y, z), got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ControlError(f"{what} must be finite, got {arr.tolist()}")
    return arr


# kind -> its class, filled in by Control.__init_subclass__.
_KINDS: dict[str, type[Control]] = {}


class Control:
    """Base class of the deformation controls (see :mod:`falloff.engine.controls`).

    A subclass with a ``kind`` registers itself, so :func:`control_from_dict` finds its
    :meth:`from_dict` without this module importing the kinds.
    """

    kind: str = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.kind:
            _KINDS[cls.kind] = cls

    @classmethod
    def from_dict(cls, d: dict) -> Control:  # pragma: no cover - overridden
        """Rebuild this kind from its ``to_dict()`` (use :func:`control_from_dict`, which checks ``d``)."""
        raise NotImplementedError

    @property
    def position(self) -> np.ndarray:  # pragma: no cover - overridden
        """Where the control sits at rest, (3,) float64 (each kind says which point: pivot, box centre, midpoint)."""
        raise NotImplementedError

    def deform(self, points: Any) -> np.ndarray:  # pragma: no cover - overridden
        """Return where each point goes when fully weighted, (n, 3) float64."""
        raise NotImplementedError

    def to_dict(self) -> dict:  # pragma: no cover - overridden
        """Return a JSON-able description; :func:`control_from_dict` reads it back."""
        raise NotImplementedError

    def copy(self) -> Control:
        """Return an independent copy."""
        return control_from_dict(self.to_dict())

    def is_identity(self) -> bool:
        """True when the control leaves every point where it is."""
        raise NotImplementedError  # pragma: no cover

    def assign(self, other: Control) -> None:
        """Take over ``other``'s state in place (same kind), so references to ``self`` stay valid."""
        if type(other) is not type(self):
            raise ControlError(f"cannot assign a {other.kind} control to a {self.kind} control")
        fresh = other.copy()
        self.__dict__.clear()
        self.__dict__.update(fresh.__dict__)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Control):
            return NotImplemented
        return type(self) is type(other) and self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __repr__(self) -> str:
        p = ", ".join(f"{v:.4g}" for v in self.position)
        return f"{type(self).__name__}(position=({p}))"


class MovedPoints(Control):
    """A control given by rest points and their moved copy (a wire's polyline, a patch's vertices).

    Subclasses set ``_rest`` (the name of the rest-points attribute) and ``_what`` (how messages
    name the moved points).
    """

    _rest = ""
    _what = ""

    @property
    def deformed(self) -> np.ndarray:
        """The moved points, (k, 3) (a copy; assign to change them)."""
        return self._deformed.copy()

    @deformed.setter
    def deformed(self, value: Any) -> None:
        rest = getattr(self, self._rest)
        d = as_points(value, f"deformed {self._what}")
        if d.shape != rest.shape:
            raise ControlError(f"deformed {self._what} must have shape {rest.shape}, got {d.shape}")
        self._deformed = d.copy()

    def translate(self, offset: Any) -> Self:
        """Move all the moved points by ``offset`` (3,); returns ``self``."""
        self._deformed = self._deformed + as_vec3(offset, "translation")
        return self

    def reset(self) -> Self:
        """Put the moved points back at rest; returns ``self``."""
        self._deformed = getattr(self, self._rest).copy()
        return self

    def is_identity(self) -> bool:
        """True when the moved points equal the rest points."""
        return bool(np.array_equal(self._deformed, getattr(self, self._rest)))


def control_from_dict(d: Any) -> Control:
    """Rebuild a control from its ``to_dict()``.

    Raises
    ------
    ControlError
        When ``d`` is not a dict, names an unknown kind, or holds malformed values.
    """
    if isinstance(d, Control):
        return d.copy()
    if not isinstance(d, dict):
        raise ControlError(f"a control description must be a dict, got {type(d).__name__}")
    kind = d.get("kind")
    cls = _KINDS.get(kind) if isinstance(kind, str) else None
    try:
        if cls is not None:
            return cls.from_dict(d)
    except ControlError:
        raise
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise ControlError(f"malformed {kind} control description ({type(exc).__name__}: {exc})") from None
    raise ControlError(f"unknown control kind {kind!r}; expected one of {', '.join(CONTROL_KINDS)}")
