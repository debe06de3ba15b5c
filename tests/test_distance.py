"""Distances by all four metrics against closed forms and peer libraries."""

from __future__ import annotations

import numpy as np
import pygeodesic.geodesic as geodesic
import pytest
import scipy.sparse.csgraph as csgraph
from falloff.engine import Mesh, MetricError, RegionError, distance_field
from falloff.engine.distance import distances_at, metric_name
from falloff.engine.regions import boundary_mask

from .geometry import cylinder_strip, great_circle, grid, icosphere, jittered_square, strip


@pytest.fixture(scope="module")
def sphere40k():
    V, F = icosphere(6)
    return Mesh(V, F)


@pytest.mark.parametrize("metric", ["space", "edges", "surface", "exact"])
def test_flat_strip_distance_to_a_row(metric):
    V, F, col, row = strip()
    m = Mesh(V, F)
    d = distance_field(m, row == 0, metric)
    assert np.allclose(d, V[:, 1], atol=1e-12)


def test_surface_cuts_through_triangles_edges_do_not():
    # From one corner of a flat grid, the exact distance is Euclidean in the plane.
    V, F, col, row = grid(21, 21)
    m = Mesh(V, F)
    exact = np.linalg.norm(V - V[0], axis=1)
    far = exact > 0.3
    d_surface = distance_field(m, [0], "surface")
    d_edges = distance_field(m, [0], "edges")
    assert np.allclose(d_surface, exact, atol=1e-9)  # flat and a point source: exact
    # Paths along edges zigzag; with this diagonal they can be up to ~8% longer.
    assert (d_edges[far] >= exact[far] - 1e-12).all()
    assert (d_edges[far] / exact[far]).max() > 1.05


def test_edges_matches_scipy_dijkstra(real_mesh):
    m = real_mesh("homer")
    ours = distance_field(m, [5, 500, 3000], "edges")
    peer = csgraph.dijkstra(m.graph, indices=[5, 500, 3000], min_only=True)
    assert np.allclose(ours, peer)


def test_surface_on_a_sphere_follows_great_circles(sphere40k):
    V = sphere40k.vertices
    exact = great_circle(V, 0)
    d = distance_field(sphere40k, [0], "surface")
    ok = exact > 0
    rel = np.abs(d[ok] - exact[ok]) / exact[ok]
    assert rel.mean() <= 0.01  # the bound; measured ~0.07%
    # the polyhedral sphere is inscribed: geodesics on it are a little shorter than great circles
    assert np.abs(d[ok] - exact[ok]).max() < 0.02


def test_surface_from_a_cap_boundary_on_a_sphere(sphere40k):
    V = sphere40k.vertices
    polar = great_circle(V, 0)
    cap = polar < 0.5

    b = boundary_mask(sphere40k, cap, ~cap)
    d = distance_field(sphere40k, b, "surface")
    exact = np.abs(polar - polar[b].mean())
    out = ~cap & (exact > 0.05)
    assert (np.abs(d[out] - exact[out]) / exact[out]).mean() <= 0.01


def test_surface_on_an_irregular_scan_matches_exact_geodesics(real_mesh):
    m = real_mesh("stanford-bunny")
    src = np.array([0])
    exact, _ = geodesic.PyGeodesicAlgorithmExact(m.vertices, m.faces).geodesicDistances(src, None)
    d = distance_field(m, src, "surface")
    ok = np.isfinite(d) & (exact > 0) & (exact < 1e30)
    assert ok.sum() > 30000
    rel = np.abs(d[ok] - exact[ok]) / exact[ok]
    assert rel.mean() <= 0.01  # measured ~0.2%


def test_space_measures_to_the_boundary_polyline_not_only_its_vertices():
    # Boundary: the bottom row of a coarse grid. A point above the middle of a boundary edge is
    # at its height from the edge, but farther from both edge ends.
    V, F, col, row = grid(3, 3)
    m = Mesh(V, F)
    d = distance_field(m, row == 0, "space")
    assert np.allclose(d, V[:, 1])
    # Against a vertex set only, the top-middle vertex (0.5, 1) would be 1.0 from (0.5, 0): same.
    # A point off the vertex columns shows the difference: add one and compare.
    V2 = np.vstack([V, [[0.25, 0.5, 0.0]]])
    F2 = np.vstack([F, [[0, 3, 9]]])
    m2 = Mesh(V2, F2)
    d2 = distance_field(m2, np.r_[row == 0, False], "space")
    assert np.isclose(d2[9], 0.5)  # to the segment; the nearest boundary vertex is sqrt(0.5^2+0.25^2) away


def test_curved_strip_surface_follows_arc_space_follows_chord():
    V, F, theta = cylinder_strip(radius=2.0, angle=np.pi, sections=181)
    m = Mesh(V, F)
    src = np.isclose(theta, 0.0)
    d_surface = distance_field(m, src, "surface")
    d_space = distance_field(m, src, "space")
    polygon_arc = np.round(theta / (np.pi / 180)) * 2 * 2.0 * np.sin(np.pi / 360)  # k chords of the 180-gon
    assert np.allclose(d_surface, polygon_arc, rtol=1e-9, atol=1e-9)
    assert np.allclose(d_space, 2 * 2.0 * np.sin(theta / 2), atol=1e-9)  # the chord


def test_two_components_the_other_is_unreachable():
    V, F, _, _ = grid(4, 4)
    V2 = np.vstack([V, V + [5, 0, 0]])
    F2 = np.vstack([F, F + len(V)])
    m = Mesh(V2, F2)
    for metric in ("edges", "surface"):
        d = distance_field(m, [0], metric)
        assert np.isfinite(d[: len(V)]).all() and np.isinf(d[len(V) :]).all()
    assert np.isfinite(distance_field(m, [0], "space")).all()  # through space everything is reachable


def test_limit_stops_the_front():
    V, F, col, row = strip()
    m = Mesh(V, F)
    for metric in ("space", "edges", "surface"):
        d = distance_field(m, row == 0, metric, limit=0.25)
        assert np.allclose(d[V[:, 1] <= 0.249], V[V[:, 1] <= 0.249, 1])
        assert np.isinf(d[V[:, 1] > 0.26]).all()


def test_initial_distances_offset_the_sources():
    V, F, col, row = grid(11, 11)
    m = Mesh(V, F)
    for metric in ("space", "edges", "surface"):
        d = distance_field(m, [0, 120], metric, initial=[0.5, 0.0])
        plain = distance_field(m, [120], metric)
        assert np.isclose(d[0], min(0.5, plain[0]))
        assert np.isclose(d[120], 0.0)
    with pytest.raises(RegionError, match="initial"):
        distance_field(m, [0, 1], "surface", initial=[0.1])


def test_distances_at_targets_equal_the_full_field(real_mesh):
    m = real_mesh("fandisk")
    targets = np.arange(0, m.n_vertices, 7)
    for metric in ("space", "edges", "surface", "exact"):
        full = distance_field(m, [10, 20], metric)
        part = distances_at(m, np.array([10, 20]), targets, metric)
        assert np.allclose(part, full[targets])


def test_metric_errors():
    V, F, _, _ = grid(3, 3)
    m = Mesh(V, F)
    with pytest.raises(MetricError, match="'space'") as err:
        distance_field(m, [0], "manhattan")
    for name in ("'space'", "'edges'", "'surface'", "'exact'"):  # the message names every choice
        assert name in str(err.value)
    with pytest.raises(MetricError, match="point cloud"):
        distance_field(Mesh(V), [0], "exact")
    cloud = Mesh(V)
    with pytest.raises(MetricError, match="point cloud"):
        distance_field(cloud, [0], "surface")
    assert np.allclose(distance_field(cloud, [0], "space"), np.linalg.norm(V - V[0], axis=1))
    with pytest.raises(RegionError, match="out of range"):
        distance_field(m, [9], "surface")
    # the patent's own names work too
    assert np.allclose(distance_field(m, [0], "across surface"), distance_field(m, [0], "surface"))


def test_exact_equals_pygeodesic_exact_on_a_shared_mesh(real_mesh):
    m = real_mesh("spot")
    src = np.array([5, 1200, 2500])
    part = np.flatnonzero(np.isin(m.components, m.components[src])).astype(np.int32)
    peer = np.full(m.n_vertices, np.inf)
    peer[part], _ = geodesic.PyGeodesicAlgorithmExact(m.vertices, m.faces).geodesicDistances(
        src.astype(np.int32), part)
    d = distance_field(m, src, "exact")
    assert np.array_equal(np.isfinite(d), np.isfinite(peer))
    ok = np.isfinite(peer)
    np.testing.assert_allclose(d[ok], peer[ok], rtol=1e-9, atol=1e-12 * m.scale)
    # the fast front is close but not equal: the two metrics are different solvers
    fast = distance_field(m, src, "surface")
    assert 0 < np.abs(fast[ok] - peer[ok]).max()


def test_exact_on_a_flat_jittered_mesh_is_the_straight_line_to_a_painted_region():
    # flat and convex: the shortest path over the faces is the straight line to the region's
    # boundary polyline (its vertices and the edges joining them), measured here by hand
    m = Mesh(*jittered_square(0.05, 0.35, 4))
    inside = np.linalg.norm(m.vertices[:, :2] - [0.45, 0.55], axis=1) < 0.22
    line = np.flatnonzero(boundary_mask(m, inside, ~inside))
    on = np.zeros(m.n_vertices, dtype=bool)
    on[line] = True
    seg = m.edges[on[m.edges[:, 0]] & on[m.edges[:, 1]]]
    assert len(seg) >= len(line) - 1
    A, B = m.vertices[seg[:, 0]], m.vertices[seg[:, 1]]
    P = m.vertices[:, None, :]
    t = np.clip(np.einsum("nki,ki->nk", P - A, B - A) / np.einsum("ki,ki->k", B - A, B - A), 0, 1)
    want = np.linalg.norm(P - (A + t[..., None] * (B - A)), axis=2).min(axis=1)
    d = distance_field(m, line, "exact")
    np.testing.assert_allclose(d, want, rtol=1e-9, atol=1e-12)
    part = distances_at(m, line, np.arange(0, m.n_vertices, 5), "exact", limit=0.1)
    np.testing.assert_allclose(part, np.where(want[::5] <= 0.1, want[::5], np.inf), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("spelling", ["exact", "Exact Geodesic", " exact surface ", "across surface, exact"])
def test_the_exact_metric_spellings(spelling):
    assert metric_name(spelling) == "exact"
    assert metric_name("geodesic") == "surface"  # geodesic stays the fast front
