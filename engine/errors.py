"""Errors a user can cause, each naming the problem and the fix.

Every error raised on purpose by falloff is a :class:`FalloffError`. The subclasses also derive
from the matching built-in (``ValueError``, ``OSError``, ``IndexError``) so code written against
generic Python errors keeps working.
"""

from __future__ import annotations

#: Longest message a FalloffError carries; longer ones (a 50 MB name quoted back) are cut in the middle.
MAX_MESSAGE = 2000


def clip(value: object, limit: int = 200) -> str:
    """``str(value)`` cut in the middle to at most ``limit`` characters, saying how long it was.

    For repeating user values (names, paths, fields of a file) in messages: a 50 MB field must
    not make a 50 MB message. Both ends are kept (at least 8 characters each, so a ``limit``
    under about 50 gives a little more).
    """
    s = value if isinstance(value, str) else str(value)
    if len(s) <= limit:
        return s
    middle = f"...[{len(s)} characters]..."
    keep = max((limit - len(middle)) // 2, 8)
    return f"{s[:keep]}{middle}{s[-keep:]}"


def qclip(value: object, limit: int = 200) -> str:
    """``repr(value)`` cut like :func:`clip` (for quoting a bad value)."""
    try:
        r = repr(value) if not isinstance(value, str) or len(value) <= 4 * limit else repr(value[: 4 * limit])
    except Exception:  # a hostile __repr__
        r = f"<{type(value).__name__}>"
    if isinstance(value, str) and len(value) > 4 * limit:
        r = f"{r[:-1]}...[{len(value)} characters]'"
    return clip(r, limit)


class FalloffError(Exception):
    """Base class of every error falloff raises on purpose (its message is at most ``MAX_MESSAGE`` long)."""

    def __init__(self, *args: object) -> None:
        if args and isinstance(args[0], str) and len(args[0]) > MAX_MESSAGE:
            args = (clip(args[0], MAX_MESSAGE), *args[1:])
        super().__init__(*args)


class MeshError(FalloffError, ValueError):
    """The mesh geometry cannot be used (NaN coordinates, faces out of range, wrong shapes)."""


class EmptyMeshError(MeshError):
    """The mesh has no vertices."""


class MeshFileError(FalloffError, OSError):
    """A mesh file cannot be read (missing, unknown format, not a mesh)."""


class NurbsError(FalloffError, ValueError):
    """A spline curve or NURBS surface is malformed (shapes, degree, knot vector, rational weights)."""


class NurbsFileError(FalloffError, OSError):
    """A ``.3dm`` file cannot be read or written (missing, not OpenNURBS, no curve or surface in it)."""


class RegionError(FalloffError, IndexError, ValueError):
    """A region selection is invalid (index out of range, mask of the wrong length)."""


class MetricError(FalloffError, ValueError):
    """An unknown distance metric, or one the mesh cannot support."""


class WarpError(FalloffError, ValueError):
    """A warp curve is malformed (points outside [0, 1], x not increasing)."""


class ControlError(FalloffError, ValueError):
    """A deformation control is malformed."""


class ProjectFileError(FalloffError, OSError):
    """A project file is missing, corrupt, not a falloff project, or from a newer version."""


class WeightsFileError(FalloffError, OSError):
    """A weights file (``.npz``, JSON or Maya deformerWeights XML) cannot be read: missing, not a
    regular file, too large, truncated or not what its extension says."""


class GltfFileError(FalloffError, OSError):
    """A glTF file (``.glb`` / ``.gltf``) cannot be read: missing, not a regular file, too large or damaged."""


class ExportError(FalloffError, ValueError):
    """An export cannot be written as asked."""


class BlendError(FalloffError, ValueError):
    """An unknown blend mode or a malformed weight matrix / lock list."""


class RigError(FalloffError, ValueError):
    """A rig operation that cannot be done as asked (duplicate name, locked deformer, ...)."""


class UnknownDeformerError(RigError, KeyError):
    """No deformer of that name (or index) in the rig."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else ""


class SymmetryError(FalloffError, ValueError):
    """A mirrored edit on a mesh (or a part of it) that is not symmetric, or a bad symmetry axis."""
