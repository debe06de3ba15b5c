"""Errors a user can cause, each naming the problem and the fix.

Every error raised on purpose by falloff is a :class:`FalloffError`. The subclasses also derive
from the matching built-in (``ValueError``, ``OSError``, ``IndexError``) so code written against
generic Python errors keeps working.
"""

from __future__ import annotations


class FalloffError(Exception):
    """Base class of every error falloff raises on purpose."""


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
