"""Exports and imports of deformation weights: glTF 2.0 skins, .npz, JSON, Maya deformerWeights XML.

The public import path of :mod:`falloff.engine.io.gltf` and :mod:`falloff.engine.io.weightfiles`,
where the code lives.

All writers are atomic (a temporary file in the same folder, then ``os.replace``), and all
readers validate what they read and raise :class:`~falloff.engine.errors.ExportError` (or, for
unreadable files, :class:`~falloff.engine.errors.WeightsFileError` and
:class:`~falloff.engine.errors.GltfFileError`) naming the problem.
No pickle: ``.npz`` is read with ``allow_pickle=False``.

glTF layout (:func:`write_gltf`): one skinned mesh node and a joint hierarchy
``falloff_root -> one joint per deformer`` (named after it, placed at its control position).
The root joint carries the rest weight (``1 - sum w`` where positive; all of it on vertices no
deformer touches), so an "anchor" rig skins correctly; JOINTS_0 / WEIGHTS_0 hold each vertex's
top 4 influences, renormalized to sum to 1.
"""

from __future__ import annotations

from ._files import file_mode
from .io.gltf import ROOT_JOINT, read_gltf_weights, skin_influences, write_gltf
from .io.weightfiles import (
    read_json,
    read_maya,
    read_npz,
    read_weights,
    weights_format,
    write_json,
    write_maya,
    write_npz,
    write_weights,
)

__all__ = [
    "ROOT_JOINT",
    "file_mode",
    "read_gltf_weights",
    "read_json",
    "read_maya",
    "read_npz",
    "read_weights",
    "skin_influences",
    "weights_format",
    "write_gltf",
    "write_json",
    "write_maya",
    "write_npz",
    "write_weights",
]
