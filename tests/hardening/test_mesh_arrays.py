"""Meshes given as broken arrays: every one is a clear FalloffError naming the fix.

Errors are :class:`FalloffError` subclasses whose message names the problem and the fix, and
also the built-in error a caller would catch (``ValueError``, ``IndexError``, ``OSError``).
"""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, EmptyMeshError, Mesh, MeshError


@pytest.mark.parametrize(
    "vertices, faces, error, words",
    [
        ([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]], MeshError, ("nan", "fix or remove", "[2]")),
        ([[0, 0, 0], [1, 0, 0], [0, np.inf, 0]], [[0, 1, 2]], MeshError, ("infinite", "fix or remove")),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 3]], MeshError, ("vertex 3", "0..2", "does not match")),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, -1]], MeshError, ("vertex -1", "0..2")),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2.5]], MeshError, ("integer",)),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1]], MeshError, ("(m, 3)",)),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2], [1, 2]], MeshError, ("2 vertices", "at least 3")),
        (np.zeros((0, 3)), [], EmptyMeshError, ("no vertices",)),
        ([], [], EmptyMeshError, ("no vertices",)),
        ([[0, 0], [1, 0]], [], MeshError, ("(n, 3)",)),
        ([["a", "b", "c"]], [], MeshError, ("numbers",)),
        (np.eye(3) * 1e41, [[0, 1, 2]], MeshError, ("rescale",)),
        (np.eye(3) * 1e-31, [[0, 1, 2]], MeshError, ("rescale",)),
        # issue 14 item 24: complex coordinates lost their imaginary part silently
        ([[0, 0, 0], [1, 0, 0], [0, 1 + 2j, 0]], [[0, 1, 2]], MeshError, ("complex",)),
    ],
    ids=[
        "nan-coordinates",
        "inf-coordinates",
        "face-index-too-large",
        "face-index-negative",
        "face-index-fractional",
        "faces-two-columns",
        "ngon-with-two-vertices",
        "empty-mesh",
        "empty-lists",
        "vertices-2d",
        "vertices-not-numbers",
        "coordinates-1e41",
        "mesh-1e-31-across",
        "complex-coordinates",
    ],
)
def test_bad_geometry_is_a_clear_error(vertices, faces, error, words, raises):
    with raises(error, *words):
        Mesh(vertices, faces)


def test_errors_are_also_builtin_errors():
    with pytest.raises(ValueError):
        Mesh([[np.nan, 0, 0]])
    with pytest.raises(IndexError):
        Deformer("d", focal=[5]).weights(Mesh([[0.0, 0, 0]]))
    with pytest.raises(OSError):
        Mesh.load("/nonexistent/x.obj")
