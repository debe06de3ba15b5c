"""Awkward but valid geometry: every shape gives weights equal to numbers derived independently.

Point clouds, quads and n-gons, non-manifold fins and bowties, duplicated vertices, zero-area
faces, many parts, extreme scales and real scanned meshes (holes, 44 parts). Expected weights are
the patent's FIG. 5C strip (W is the distance fraction row / 60) or scipy's Dijkstra for the
"along edges" metric, never the code's own output. No case may give NaN weights or hang.
"""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, MetricError, Warp
from falloff.engine.mesh import DegenerateFacesWarning
from scipy.sparse.csgraph import dijkstra

from ..geometry import MESHES
from ..processes import deadline

METRICS = ("space", "edges", "surface", "exact")
LIN = Warp.linear()

pytestmark = pytest.mark.watchdog(120)


def fig5c(V, F, row, metric="surface", **kw):
    """Weights of the FIG. 5C deformer on a strip: focal row 60, unaffected row 0, linear warp."""
    d = Deformer("fig5c", focal=row >= 60, falloff=(row > 0) & (row < 60), metric=metric, warp=LIN, **kw)
    return d.weights(Mesh(V, F))


@pytest.fixture(scope="module")
def strip61(fig5c_strip):
    """The FIG. 5C strip as arrays to edit: 61 rows, y = row / 60, 3 columns."""
    mesh, row = fig5c_strip
    return mesh.vertices, mesh.faces, row


@pytest.mark.parametrize("metric", METRICS)
def test_point_cloud_space_weights_are_the_distance_fraction(metric, raises, valid):
    # 11 points on a line: focal {0}, falloff 1..9, unaffected {10}; W = 1 - x / 10 through space.
    V = np.c_[np.arange(11.0), np.zeros(11), np.zeros(11)]
    m = Mesh(V)
    d = Deformer("d", focal=[0], falloff=range(1, 10), metric=metric, warp=LIN)
    if metric != "space":
        with raises(MetricError, "no faces", "point cloud", "metric='space'"):
            d.weights(m)
        return
    assert np.allclose(valid(d.weights(m), 11), 1 - np.arange(11) / 10)
    # falloff only: the point farthest from the unaffected points (x = 5) stands in for the focal
    d2 = Deformer("d", falloff=range(1, 10), metric="space", warp=LIN)
    assert np.allclose(valid(d2.weights(m), 11), 1 - np.abs(np.arange(11) - 5) / 5)


@pytest.mark.parametrize("metric", METRICS)
def test_quads_give_the_same_weights_as_triangles(strip61, metric, valid):
    V, F, row = strip61
    rows, cols = 61, 3
    quads = [
        (c * rows + r, (c + 1) * rows + r, (c + 1) * rows + r + 1, c * rows + r + 1)
        for c in range(cols - 1)
        for r in range(rows - 1)
    ]
    assert np.allclose(valid(fig5c(V, quads, row, metric), len(V)), row / 60)


def test_ngons_are_fan_triangulated(valid):
    # A regular hexagon around a centre vertex given as one hexagon + one ragged triangle list.
    t = np.linspace(0, 2 * np.pi, 7)[:-1]
    V = np.r_[np.c_[np.cos(t), np.sin(t), np.zeros(6)], [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]]
    m = Mesh(V, [[0, 1, 2, 3, 4, 5], [0, 7, 1]])
    assert m.n_faces == 5  # 4 fan triangles + 1
    w = valid(Deformer("d", focal=[7], falloff=[0, 1], metric="edges", warp=LIN).weights(m), 8)
    # vertex 0: 1 from the focal vertex 7, |0 - 5| = 1 from the falloff boundary (5 is unaffected)
    assert w[0] == pytest.approx(0.5)


@pytest.mark.parametrize("metric", METRICS)
def test_nonmanifold_edge_fin_leaves_the_strip_weights_exact(strip61, metric, valid):
    # A fin: two extra triangles standing up on an interior edge make it shared by 3 and 4 faces.
    V, F, row = strip61
    e = F[len(F) // 2][:2]
    top = V[e].mean(axis=0) + [0, 0, 0.3]
    V2 = np.r_[V, [top, top + [0, 0, 0.1]]]
    F2 = np.r_[F, [[e[0], e[1], len(V)], [e[1], e[0], len(V) + 1]]]
    m = Mesh(V2, F2)
    assert len(m.nonmanifold_edges) == 1
    row2 = np.r_[row, [-1, -1]]  # fin vertices: unaffected
    d = Deformer("fig5c", focal=row2 >= 60, falloff=(row2 > 0) & (row2 < 60), metric=metric, warp=LIN)
    w = valid(d.weights(m), len(V2))
    assert np.allclose(w[: len(V)], row / 60)


@pytest.mark.parametrize("metric", METRICS)
def test_nonmanifold_vertex_bowtie_joins_two_strips(strip61, metric, valid):
    # Two strips that touch at a single vertex (a bowtie): distances pass through the pinch.
    V, F, row = strip61
    pinch = np.flatnonzero((row == 0) & (np.isclose(V[:, 0], 0.1)))[0]
    V2 = np.r_[V, V * [1, -1, 1]]  # mirror below y = 0
    F2 = np.r_[F, F[:, ::-1] + len(V)]
    F2 = np.where(F2 == pinch + len(V), pinch, F2)  # weld only the middle vertex of row 0
    m = Mesh(V2, F2)
    assert m.n_components == 2  # the mirror copy of the pinch vertex is now isolated
    row2 = np.r_[row, -row]
    d = Deformer("d", focal=row2 >= 60, falloff=(row2 > -60) & (row2 < 60), metric=metric)
    w = valid(d.weights(m), len(V2))
    assert w[row2 >= 60].min() == 1.0 and w[(row2 <= -60)].max() == 0.0
    if metric == "edges":  # independent check: scipy's Dijkstra over the same edge graph
        g = m.graph
        dfc = dijkstra(g, indices=np.flatnonzero(row2 == 60), min_only=True)
        dfo = dijkstra(g, indices=np.flatnonzero(row2 == -60), min_only=True)
        fo = (row2 > -60) & (row2 < 60) & np.isfinite(dfc)
        lin = Deformer("d", focal=row2 >= 60, falloff=(row2 > -60) & (row2 < 60), metric="edges", warp=LIN)
        fo &= np.isfinite(dfo) & (dfc + dfo > 0)
        assert np.allclose(lin.weights(m)[fo], dfo[fo] / (dfc[fo] + dfo[fo]))


@pytest.mark.parametrize("metric", METRICS)
def test_duplicated_vertices_split_the_surface_until_cleaned(strip61, metric, valid):
    # The strip cut along row 30 by duplicating its vertices (a UV seam): two parts.
    V, F, row = strip61
    seam = np.flatnonzero(row == 30)
    dup = {int(s): len(V) + k for k, s in enumerate(seam)}
    upper = np.isin(F, np.flatnonzero(row > 30)).any(axis=1)
    F2 = F.copy()
    for s, t in dup.items():
        F2[upper & (F2 == s).any(axis=1)] = np.where(
            F2[upper & (F2 == s).any(axis=1)] == s, t, F2[upper & (F2 == s).any(axis=1)]
        )
    V2 = np.r_[V, V[seam]]
    row2 = np.r_[row, row[seam]]
    m = Mesh(V2, F2)
    assert m.n_components == 2 and m.report()["duplicated_vertices"] == len(seam)
    d = Deformer("fig5c", focal=row2 >= 60, falloff=(row2 > 0) & (row2 < 60), metric=metric, warp=LIN)
    ev = d.evaluate(m)
    valid(ev.weights, len(V2))
    # Documented: each part is resolved on its own; the lower part (no focal) infers its focal
    # stand-in, the upper part (no unaffected) its falloff boundary stand-in.
    lower, upper = m.components[0], m.components[-1]
    assert ev.regions.inferred == {int(lower): "focal", int(upper): "unaffected"}
    # Documented: mesh.cleaned() merges the duplicates and gives the weights of the intact strip.
    mc, index = m.cleaned()
    assert mc.n_components == 1
    dc = Deformer("fig5c", focal=index[row2 >= 60], falloff=index[(row2 > 0) & (row2 < 60)], metric=metric, warp=LIN)
    wc = valid(dc.weights(mc), mc.n_vertices)
    assert np.allclose(wc[index], row2 / 60)


@pytest.mark.parametrize("metric", METRICS)
@pytest.mark.parametrize("kind", ["repeated-index", "collinear", "coincident-corners"])
def test_zero_area_faces_keep_the_weights_exact_and_warn(strip61, metric, kind, valid):
    V, F, row = strip61
    col0 = np.flatnonzero(np.isclose(V[:, 0], 0.0))  # the left edge, rows in order
    extra = {
        "repeated-index": [F[10][0], F[10][0], F[10][1]],
        "collinear": [col0[5], col0[6], col0[7]],  # three points on a line: zero area
        "coincident-corners": [col0[5], col0[5], col0[5]],
    }[kind]
    with pytest.warns(DegenerateFacesWarning, match="zero-area"):
        w = fig5c(V, np.r_[F, [extra]], row, metric)
    assert np.allclose(valid(w, len(V)), row / 60)


@pytest.mark.parametrize("metric", METRICS)
def test_a_mesh_of_only_degenerate_faces(metric, valid):
    V = np.c_[np.arange(5.0), np.zeros(5), np.zeros(5)]  # all faces on a line
    with pytest.warns(DegenerateFacesWarning):
        m = Mesh(V, [[0, 1, 2], [2, 3, 4]])
    w = valid(Deformer("d", focal=[0], falloff=[1, 2, 3], metric=metric, warp=LIN).weights(m), 5)
    assert np.allclose(w, [1, 0.75, 0.5, 0.25, 0])  # the distance fraction along the line


@pytest.mark.parametrize("metric", METRICS)
def test_all_vertices_at_one_point(metric, valid):
    with pytest.warns(DegenerateFacesWarning):
        m = Mesh(np.zeros((4, 3)), [[0, 1, 2], [0, 2, 3]])
    w = valid(Deformer("d", focal=[0], falloff=[1, 2], metric=metric).weights(m), 4)
    assert w[0] == 1.0 and w[3] == 0.0


@pytest.mark.parametrize("metric", METRICS)
def test_many_components_each_weighed_on_its_own(strip61, metric, valid):
    # Three copies of the strip side by side; a deformer painted on copy 1 leaves copies 0 and 2 at 0.
    V, F, row = strip61
    n = len(V)
    V3 = np.r_[V, V + [1, 0, 0], V + [2, 0, 0]]
    F3 = np.r_[F, F + n, F + 2 * n]
    row3 = np.r_[row, row, row]
    on1 = np.r_[np.zeros(n, bool), np.ones(n, bool), np.zeros(n, bool)]
    m = Mesh(V3, F3)
    assert m.n_components == 3
    d = Deformer("d", focal=on1 & (row3 >= 60), falloff=on1 & (row3 > 0) & (row3 < 60), metric=metric, warp=LIN)
    w = valid(d.weights(m), 3 * n)
    assert np.allclose(w[on1], row / 60) and not w[~on1].any()


@pytest.mark.parametrize("metric", METRICS)
def test_focal_on_one_component_falloff_on_another(strip61, metric, valid):
    # Documented: regions are resolved per part; a part with falloff but no focal infers its focal
    # stand-in: the falloff vertices farthest from its falloff boundary (claim 11).
    V, F, row = strip61
    n = len(V)
    m = Mesh(np.r_[V, V + [1, 0, 0]], np.r_[F, F + n])
    focal = np.flatnonzero(row >= 60)  # on part 0
    falloff = n + np.flatnonzero((row > 0) & (row < 60))  # on part 1, unaffected: its rows 0 and 60
    ev = Deformer("d", focal=focal, falloff=falloff, metric=metric, warp=LIN).evaluate(m)
    w = valid(ev.weights, 2 * n)
    assert ev.regions.inferred == {1: "focal"}
    assert np.allclose(w[:n], (row >= 60).astype(float))
    # On part 1 the stand-in is row 30 (farthest from rows 0 and 60): W = 1 - |row - 30| / 30.
    assert np.allclose(w[n:], np.clip(1 - np.abs(row - 30) / 30, 0, 1) * ((row > 0) & (row < 60)))


# ---------------------------------------------------------------------------------- real meshes


@pytest.fixture(scope="module")
def ogre():
    with pytest.warns(DegenerateFacesWarning, match="4 zero-area faces"):
        return Mesh.load(MESHES / "ogre.obj")


@pytest.fixture(scope="module")
def bunny(real_mesh):
    return real_mesh("stanford-bunny")


def _ball(m: Mesh, centre: int, r_focal: float, r_falloff: float):
    d = np.linalg.norm(m.vertices - m.vertices[centre], axis=1)
    return np.flatnonzero(d < r_focal * m.scale), np.flatnonzero((d >= r_focal * m.scale) & (d < r_falloff * m.scale))


def test_ogre_44_parts_and_zero_area_faces(ogre, valid):
    assert ogre.n_components == 44 and len(ogre.degenerate_faces) == 4
    bad = ogre.faces[ogre.degenerate_faces].ravel()
    # A deformer centred on a zero-area face's corner, with the falloff crossing parts.
    fc, fo = _ball(ogre, int(bad[0]), 0.03, 0.25)
    ev = {}
    for metric in METRICS:
        with deadline(20):
            e = Deformer("d", focal=fc, falloff=fo, metric=metric).evaluate(ogre)
        w = valid(e.weights, ogre.n_vertices)
        assert (w[fc] == 1).all()
        assert not w[e.regions.unaffected].any()
        ev[metric] = e
    # On the focal's own part (no inference there): across the surface is never longer than along
    # edges, and shorter than through space by at most one edge length (first-order fronts).
    part = ogre.components == ogre.components[bad[0]]
    fo_mask = ev["surface"].regions.falloff & part
    ds, de, dp = (ev[k].d_focal[fo_mask] for k in ("surface", "edges", "space"))
    assert np.isfinite(ds).all()
    assert (ds <= de * (1 + 1e-9)).all()
    assert (ds >= dp - np.median(ogre.edge_lengths)).all()


def test_bunny_holes(bunny, valid):
    assert len(bunny.boundary_edges) > 0  # scanned: open boundaries
    hole = int(bunny.boundary_edges[0, 0])
    fc, fo = _ball(bunny, hole, 0.02, 0.2)
    for metric in METRICS:
        e = Deformer("d", focal=fc, falloff=fo, metric=metric).evaluate(bunny)
        w = valid(e.weights, bunny.n_vertices)
        assert (w[fc] == 1).all() and not w[e.regions.unaffected].any()
        assert np.isfinite(e.d_focal[e.regions.falloff & (bunny.components == bunny.components[hole])]).all()


# ---------------------------------------------------------------------------------------- scale


@pytest.mark.parametrize("scale", [1e6, 1e-6, 1e30, 1e-25])
@pytest.mark.parametrize("metric", METRICS)
def test_weights_do_not_depend_on_the_mesh_scale(strip61, metric, scale):
    V, F, row = strip61
    assert np.allclose(fig5c(V * scale, F, row, metric), row / 60, atol=1e-12, rtol=0)


@pytest.mark.parametrize("scale", [1e6, 1e-6])
def test_real_mesh_weights_are_scale_free(scale, real_mesh):
    m = real_mesh("woody")
    fc, fo = _ball(m, 0, 0.05, 0.4)
    ms = Mesh(m.vertices * scale, m.faces)
    for metric in METRICS:
        a = Deformer("d", focal=fc, falloff=fo, metric=metric).weights(m)
        b = Deformer("d", focal=fc, falloff=fo, metric=metric).weights(ms)
        assert np.abs(a - b).max() < 1e-12
