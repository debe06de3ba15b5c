"""``cvnet.py``: control points as the point set a deformer weighs: their net, welds and fronts.

Expected values are hand geometry on small nets (a 3 x 3 grid of unit-spaced points, a path).
"""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine.cvnet import (
    ControlNet,
    coincident_pairs,
    grid_edges,
    path_marcher,
    points_of,
    polygon_edges,
    weld_labels,
)


def test_grid_edges_of_a_2_by_3_net():
    # 0 1 2
    # 3 4 5
    assert grid_edges(2, 3).tolist() == [[0, 3], [1, 4], [2, 5], [0, 1], [1, 2], [3, 4], [4, 5]]
    assert len(grid_edges(5, 4)) == 4 * 4 + 5 * 3


def test_polygon_edges():
    assert polygon_edges(4).tolist() == [[0, 1], [1, 2], [2, 3]]
    assert polygon_edges(1).shape == (0, 2)


def test_coincident_points_are_paired_and_welded():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [2, 0, 0], [1, 0, 1e-12], [0, 0, 0]], dtype=float)
    pairs = {tuple(sorted(x)) for x in coincident_pairs(p).tolist()}
    assert pairs == {(0, 2), (0, 5), (2, 5), (1, 4)}  # 1e-12 is within 1e-9 of the 2.0 size
    labels = weld_labels(p)
    assert labels[0] == labels[2] == labels[5] and labels[1] == labels[4]
    assert len(set(labels.tolist())) == 3 and labels.max() == 2
    np.testing.assert_array_equal(weld_labels(np.eye(3)), [0, 1, 2])  # nothing to weld


@pytest.fixture
def net():
    """3 x 3 control points 1 apart in x and 2 apart in y, with a counter on the surface front."""
    i, j = np.meshgrid(np.arange(3.0), np.arange(3.0), indexing="ij")
    pts = np.stack([i.ravel(), 2 * j.ravel(), np.zeros(9)], axis=1)
    built: list[int] = []

    def surface():
        built.append(1)
        return "the surface front"

    return ControlNet(pts, grid_edges(3, 3), cells=4, surface_marcher=surface, name="net"), built


def test_a_control_net_looks_like_a_mesh(net):
    cn, _ = net
    assert cn.n_vertices == 9 and cn.n_faces == 4 and len(cn.edges) == 12 and cn.name == "net"
    assert not cn.vertices.flags.writeable
    np.testing.assert_array_equal(np.sort(cn.edge_lengths), [1] * 6 + [2] * 6)
    g = cn.graph
    assert (g != g.T).nnz == 0 and g[0, 3] == 1.0 and g[0, 1] == 2.0 and g[0, 4] == 0
    assert cn.scale == pytest.approx(np.hypot(2, 4))
    np.testing.assert_array_equal(cn.centroid, [1, 2, 0])
    np.testing.assert_array_equal(cn.bounds, [[0, 0, 0], [2, 4, 0]])
    assert cn.kdtree.query([1.9, 3.9, 0])[1] == 8
    assert sorted(cn.neighbors(4).tolist()) == [1, 3, 5, 7] and cn.n_components == 1


def test_the_edges_front_walks_the_net(net):
    cn, _ = net
    d = cn.edge_marcher.field(np.array([0]))
    i, j = np.divmod(np.arange(9), 3)
    np.testing.assert_allclose(d, i * 1.0 + j * 2.0)  # along rows and columns, never across


def test_the_surface_front_is_built_once_on_first_use(net):
    cn, built = net
    assert built == []
    assert cn.marcher == "the surface front" and cn.marcher == "the surface front"
    assert built == [1]


def test_every_net_has_its_own_negative_uid(net):
    cn, _ = net
    other = ControlNet(cn.vertices, cn.edges, 4, lambda: None)
    assert cn.uid < 0 and other.uid < 0 and cn.uid != other.uid


def test_path_marcher_measures_arc_length_and_keeps_zero_steps():
    d = path_marcher(4, np.array([1.0, 0.0, 2.0])).field(np.array([0]))
    np.testing.assert_allclose(d, [0, 1, 1, 3])
    d = path_marcher(4, np.array([1.0, 0.0, 2.0])).field(np.array([3]))
    np.testing.assert_allclose(d, [3, 2, 2, 0])


def test_points_of_a_parametric_model_is_its_net(net):
    cn, _ = net

    class Model:
        pass

    m = Model()
    assert points_of(m) is m  # a mesh (anything without a net) is weighed itself
    m.net = cn
    assert points_of(m) is cn
    m.net = "not a net"
    assert points_of(m) is m
