"""falloff.widget: the JupyterLab editor for focal/falloff deformation weights.

>>> from falloff.widget import WeightEditor
>>> WeightEditor("../shared/meshes/homer.obj")      # or a Rig, or a Mesh

The editor is a view and a controller of a :class:`falloff.engine.Rig`; it holds no math.
"""

from __future__ import annotations

from .editor import WeightEditor
from .state import EditorStateError

__all__ = ["EditorStateError", "WeightEditor"]
