"""The editor's tools applied to a Rig without a browser: region edits, grow/shrink/invert/clear, controls."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, Rig
from falloff.widget import tools

from .geometry import grid


@pytest.fixture
def rig():
    v, f, col, row = grid(9, 9)
    r = Rig(Mesh(v, f), [Deformer("d")])
    r.clear_history()
    r.col, r.row = col, row
    return r


def mask(n, idx):
    m = np.zeros(n, bool)
    m[list(idx)] = True
    return m


def test_add_subtract_erase(rig):
    n = rig.mesh.n_vertices
    assert tools.apply_selection(rig, "d", mask(n, [0, 1, 2]), "focal") == 3
    assert rig["d"].focal.tolist() == [0, 1, 2]
    # a falloff stroke over the focal spot keeps the focal vertices focal
    tools.apply_selection(rig, "d", mask(n, [2, 3, 4, 5]), "falloff")
    assert rig["d"].focal.tolist() == [0, 1, 2]
    assert rig["d"].falloff.tolist() == [2, 3, 4, 5]
    # focal over falloff takes the vertices out of the falloff region
    tools.apply_selection(rig, "d", mask(n, [5]), "focal")
    assert rig["d"].falloff.tolist() == [2, 3, 4]
    tools.apply_selection(rig, "d", mask(n, [0, 4]), "focal", "subtract")
    assert rig["d"].focal.tolist() == [1, 2, 5]
    assert rig["d"].falloff.tolist() == [2, 3, 4]
    tools.apply_selection(rig, "d", mask(n, [2, 3]), "erase")
    assert rig["d"].focal.tolist() == [1, 5] and rig["d"].falloff.tolist() == [4]
    assert len(rig.history) == 5  # one undo step per tool use
    # an empty selection changes nothing and makes no undo step
    assert tools.apply_selection(rig, "d", np.zeros(n, bool), "focal") == 0
    assert len(rig.history) == 5
    rig.undo()
    assert rig["d"].focal.tolist() == [1, 2, 5]
    with pytest.raises(ValueError):
        tools.apply_selection(rig, "d", mask(n, [1]), "middle")


def test_grow_shrink_invert_clear(rig):
    n = rig.mesh.n_vertices
    center = 4 * 9 + 4
    rig.set_regions("d", focal=[center])
    tools.grow(rig, "d", "focal")
    # the grid's triangles split each quad along one diagonal: 6 neighbours
    assert len(rig["d"].focal) == 7
    tools.shrink(rig, "d", "focal")
    assert rig["d"].focal.tolist() == [center]
    tools.invert(rig, "d", "focal")
    assert len(rig["d"].focal) == n - 1 and center not in rig["d"].focal
    tools.clear(rig, "d", "focal")
    assert len(rig["d"].focal) == 0
    # falloff grows around the focal region without swallowing it
    rig.set_regions("d", focal=[center], falloff=[center - 1, center + 1])
    tools.grow(rig, "d", "falloff")
    assert rig["d"].focal.tolist() == [center]
    assert center not in rig["d"].falloff and len(rig["d"].falloff) > 2
    tools.clear(rig, "d", "erase")
    assert len(rig["d"].focal) == 0 and len(rig["d"].falloff) == 0


def test_default_and_posed_controls(rig):
    # a joint pivots where the focal part joins the rest: the focal rows 6-8 of the grid meet the
    # rest along row 6, so the pivot is row 6's middle (not the focal centroid, row 7)
    top = np.flatnonzero(rig.row >= 6)
    rig.set_regions("d", focal=top)
    j = tools.default_control(rig, "d", "matrix")
    row6 = rig.mesh.vertices[rig.row == 6]
    np.testing.assert_allclose(j.position, row6.mean(axis=0), atol=1e-12)
    assert abs(j.position[1] - 6 / 8) < 1e-12
    moved = tools.pose_control(j, [0.0, 0.5, 0.0])
    np.testing.assert_allclose(moved.deform(np.zeros((1, 3))), [[0.0, 0.5, 0.0]])
    assert j.is_identity()  # the rest control is not changed
    spun = tools.pose_control(j, [0, 0, 0], [0, 0, 90])
    p = j.position + np.array([1.0, 0, 0])
    np.testing.assert_allclose(spun.deform(p[None]), [j.position + [0, 1.0, 0]], atol=1e-12)
    for kind in ("lattice", "curve", "surface"):
        c = tools.default_control(rig, "d", kind)
        assert c.kind == kind
        np.testing.assert_allclose(
            tools.pose_control(c, [0, 0, 0.1]).deform(c.position[None]) - c.position, [[0, 0, 0.1]], atol=1e-9
        )
    assert tools.default_control(rig, "d", "none") is None
