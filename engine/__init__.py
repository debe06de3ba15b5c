"""falloff.engine: focal/falloff deformation weights (US patent 5,892,691) on triangle meshes and
on the control points of NURBS surfaces and spline curves.

The engine is plain numpy/scipy/trimesh (+ numba for the surface metric's front, open3d for mesh
checks and ray casting, imported on first use). It never imports Jupyter.

>>> from falloff.engine import Mesh, Deformer, Warp
>>> mesh = Mesh.example("spot")
>>> w = Deformer("ear", focal=[0], falloff=range(1, 400), metric="surface").weights(mesh)
"""

from __future__ import annotations

from .deformer import Deformer
from .distance import METRICS, distance_field
from .errors import (
    BlendError,
    ControlError,
    EmptyMeshError,
    ExportError,
    FalloffError,
    GltfFileError,
    MeshError,
    MeshFileError,
    MetricError,
    NurbsError,
    NurbsFileError,
    ProjectFileError,
    RegionError,
    RigError,
    UnknownDeformerError,
    WarpError,
    WeightsFileError,
)
from .mesh import Mesh
from .nurbs import NurbsSurface
from .regions import Regions, resolve_regions
from .rig import Rig
from .spline import SplineCurve
from .warp import Warp
from .weights import Evaluation

__all__ = [
    "METRICS",
    "BlendError",
    "ControlError",
    "Deformer",
    "EmptyMeshError",
    "Evaluation",
    "ExportError",
    "FalloffError",
    "GltfFileError",
    "Mesh",
    "MeshError",
    "MeshFileError",
    "MetricError",
    "NurbsError",
    "NurbsFileError",
    "NurbsSurface",
    "ProjectFileError",
    "RegionError",
    "Regions",
    "Rig",
    "RigError",
    "SplineCurve",
    "UnknownDeformerError",
    "Warp",
    "WarpError",
    "WeightsFileError",
    "distance_field",
    "resolve_regions",
]

