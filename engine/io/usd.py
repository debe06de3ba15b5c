"""USD export of a rig's skinning: a UsdSkel ``.usda`` text file (no ``pxr`` needed to write it).

Layout: ``/Rig`` (SkelRoot) holds ``Skel`` (a Skeleton: ``falloff_root`` and one joint per
deformer under it, at the deformers' joint positions, as in the glTF skin) and the mesh, bound to
it with ``primvars:skel:jointIndices`` / ``jointWeights`` (4 influences per vertex, the rest
weight on the root joint; :func:`falloff.engine.io.gltf.skin_influences`). The tests open it with
Pixar's USD (``usd-core``) and skin it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence

import numpy as np

from .._files import atomic_write
from ..errors import ExportError
from ..mesh import Mesh
from .gltf import ROOT_JOINT, check_skin, skin_influences

__all__ = ["write_usda"]


def _usd_name(name: str, used: set[str]) -> str:
    """An ASCII identifier for ``name``, unique among ``used`` (which it joins).

    ASCII only: older USD releases reject other identifiers, and ``json.dumps`` would write
    ``\\u00e9`` escapes that USD reads as the letters ``u00e9``, so ``"é"`` and a deformer named
    ``"u00e9"`` would share a joint. The deformers' real names are kept beside the joints.
    """
    s = "".join(c if c.isascii() and (c.isalnum() or c == "_") else "_" for c in name) or "_"
    if s[0].isdigit():
        s = "_" + s
    base, k = s, 1
    while s in used:
        k += 1
        s = f"{base}_{k}"
    used.add(s)
    return s


def write_usda(
    path: str | os.PathLike[str], mesh: Mesh, weights: np.ndarray, names: Sequence[str], pivots: np.ndarray
) -> None:
    """A UsdSkel ``.usda``: the rest mesh, a skeleton (root + one joint per deformer) and skinning.

    ``Rig.export_usd`` passes :meth:`Rig.skin_mesh` (on a NURBS surface or spline curve, its
    tessellation or tube) and :meth:`Rig.joint_positions`, as for the glTF skin.

    Parameters
    ----------
    path : path
        The ``.usda`` file, written as text (no ``pxr`` needed), atomically.
    mesh : Mesh
        The skinned mesh, n vertices.
    weights : (n, k) float64
        Blended weights in [0, 1]; the joint indices and weights are the same top-4 influences as
        the glTF skin (rest weight on joint 0, :func:`falloff.engine.io.gltf.skin_influences`).
    names : sequence of str
        (k,) deformer names, one joint each.
    pivots : (k, 3) float64
        Where each joint sits.
    """
    w, names, pivots = check_skin(mesh, weights, names, pivots)
    joints, top = skin_influences(w, 4)
    used: set[str] = set()
    root = _usd_name(ROOT_JOINT, used)
    joint_names = [f"{root}/{_usd_name(n, used)}" for n in names]
    mname = _usd_name(mesh.name or "mesh", {"Skel"})

    def arr(a: np.ndarray, fmt: str, group: int = 1) -> str:
        flat = np.asarray(a).reshape(-1, group)
        if group == 1:
            return "[" + ", ".join(fmt % v for v in flat[:, 0]) + "]"
        return "[" + ", ".join("(" + ", ".join(fmt % v for v in row) + ")" for row in flat) + "]"

    def mat(t: np.ndarray) -> str:
        x, y, z = (float(c) for c in t)
        return f"( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), ({x!r}, {y!r}, {z!r}, 1) )"

    rest = [mat(np.zeros(3))] + [mat(p) for p in pivots]
    bind = rest
    lines = [
        "#usda 1.0",
        "(",
        '    defaultPrim = "Rig"',
        '    upAxis = "Y"',
        '    doc = "falloff bake"',
        ")",
        "",
        'def SkelRoot "Rig" (',
        '    prepend apiSchemas = ["SkelBindingAPI"]',
        ")",
        "{",
        "    rel skel:skeleton = </Rig/Skel>",
        '    def Skeleton "Skel"',
        "    {",
        "        uniform token[] joints = [" + ", ".join(json.dumps(j) for j in [root, *joint_names]) + "]",
        "        custom string[] falloff:deformerNames = ["
        + ", ".join(json.dumps(n, ensure_ascii=False) for n in names)
        + "]",
        "        uniform matrix4d[] bindTransforms = [" + ", ".join(bind) + "]",
        "        uniform matrix4d[] restTransforms = [" + ", ".join(rest) + "]",
        "    }",
        f'    def Mesh "{mname}" (',
        '        prepend apiSchemas = ["SkelBindingAPI"]',
        "    )",
        "    {",
        "        point3f[] points = " + arr(mesh.vertices, "%.9g", 3),
        "        int[] faceVertexCounts = " + arr(np.full(mesh.n_faces, 3), "%d"),
        "        int[] faceVertexIndices = " + arr(mesh.faces, "%d"),
        '        uniform token subdivisionScheme = "none"',
        "        int[] primvars:skel:jointIndices = " + arr(joints, "%d") + " (",
        '            interpolation = "vertex"',
        "            elementSize = 4",
        "        )",
        "        float[] primvars:skel:jointWeights = " + arr(top, "%.9g") + " (",
        '            interpolation = "vertex"',
        "            elementSize = 4",
        "        )",
        "        rel skel:skeleton = </Rig/Skel>",
        "    }",
        "}",
        "",
    ]
    atomic_write(path, "\n".join(lines).encode("utf-8"), ExportError)
