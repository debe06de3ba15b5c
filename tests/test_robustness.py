"""Bad input from the wild: every case gives a correct, documented result or a clear FalloffError.

Each test is one row of docs/ROBUSTNESS.md. Results are checked against numbers derived
independently (the patent's FIG. 5C strip, where W is the distance fraction row / 60; scipy's
Dijkstra for the "along edges" metric), never against the code's own output. Errors must be a
:class:`FalloffError` subclass whose message names the problem and the fix. No case may give
NaN weights, hang (a watchdog ends the run) or crash.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest
from falloff.engine import (
    Deformer,
    EmptyMeshError,
    FalloffError,
    Mesh,
    MeshError,
    MeshFileError,
    MetricError,
    RegionError,
    Warp,
    WarpError,
)
from falloff.engine.mesh import DegenerateFacesWarning
from scipy.sparse.csgraph import dijkstra

from .geometry import MESHES, strip

METRICS = ("space", "edges", "surface")
LIN = Warp.linear()


pytestmark = [pytest.mark.usefixtures("watchdog"), pytest.mark.watchdog(120)]


def valid(w: np.ndarray, n: int) -> np.ndarray:
    """Assert weights are (n,) float64, finite and in [0, 1]."""
    w = np.asarray(w)
    assert w.shape == (n,) and w.dtype == np.float64
    assert np.isfinite(w).all(), "NaN or inf weights"
    assert w.min() >= 0.0 and w.max() <= 1.0
    return w


def fig5c(V, F, row, metric="surface", **kw):
    """Weights of the FIG. 5C deformer on a strip: focal row 60, unaffected row 0, linear warp."""
    d = Deformer("fig5c", focal=row >= 60, falloff=(row > 0) & (row < 60), metric=metric, warp=LIN, **kw)
    return d.weights(Mesh(V, F))


@pytest.fixture(scope="module")
def strip61():
    V, F, _, row = strip()  # 61 rows, y = row / 60, 3 columns
    return V, F, row


# ------------------------------------------------------------------------------------ geometry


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


@pytest.mark.parametrize("metric", METRICS)
def test_point_cloud_space_weights_are_the_distance_fraction(metric, raises):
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


def test_vertex_only_file_loads_as_a_point_cloud(tmp_path):
    p = tmp_path / "cloud.obj"
    p.write_text("".join(f"v {x} 0 0\n" for x in range(5)))
    m = Mesh.load(p)
    assert m.n_vertices == 5 and m.n_faces == 0


@pytest.mark.parametrize("metric", METRICS)
def test_quads_give_the_same_weights_as_triangles(strip61, metric):
    V, F, row = strip61
    rows, cols = 61, 3
    quads = [
        (c * rows + r, (c + 1) * rows + r, (c + 1) * rows + r + 1, c * rows + r + 1)
        for c in range(cols - 1)
        for r in range(rows - 1)
    ]
    assert np.allclose(valid(fig5c(V, quads, row, metric), len(V)), row / 60)


def test_ngons_are_fan_triangulated():
    # A regular hexagon around a centre vertex given as one hexagon + one ragged triangle list.
    t = np.linspace(0, 2 * np.pi, 7)[:-1]
    V = np.r_[np.c_[np.cos(t), np.sin(t), np.zeros(6)], [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]]
    m = Mesh(V, [[0, 1, 2, 3, 4, 5], [0, 7, 1]])
    assert m.n_faces == 5  # 4 fan triangles + 1
    w = valid(Deformer("d", focal=[7], falloff=[0, 1], metric="edges", warp=LIN).weights(m), 8)
    # vertex 0: 1 from the focal vertex 7, |0 - 5| = 1 from the falloff boundary (5 is unaffected)
    assert w[0] == pytest.approx(0.5)


@pytest.mark.parametrize("metric", METRICS)
def test_nonmanifold_edge_fin_leaves_the_strip_weights_exact(strip61, metric):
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
def test_nonmanifold_vertex_bowtie_joins_two_strips(strip61, metric):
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
def test_duplicated_vertices_split_the_surface_until_cleaned(strip61, metric):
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
    assert m.n_components == 2 and m.check()["duplicated_vertices"] == len(seam)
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
def test_zero_area_faces_keep_the_weights_exact_and_warn(strip61, metric, kind):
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
def test_a_mesh_of_only_degenerate_faces(metric):
    V = np.c_[np.arange(5.0), np.zeros(5), np.zeros(5)]  # all faces on a line
    with pytest.warns(DegenerateFacesWarning):
        m = Mesh(V, [[0, 1, 2], [2, 3, 4]])
    w = valid(Deformer("d", focal=[0], falloff=[1, 2, 3], metric=metric, warp=LIN).weights(m), 5)
    assert np.allclose(w, [1, 0.75, 0.5, 0.25, 0])  # the distance fraction along the line


@pytest.mark.parametrize("metric", METRICS)
def test_all_vertices_at_one_point(metric):
    with pytest.warns(DegenerateFacesWarning):
        m = Mesh(np.zeros((4, 3)), [[0, 1, 2], [0, 2, 3]])
    w = valid(Deformer("d", focal=[0], falloff=[1, 2], metric=metric).weights(m), 4)
    assert w[0] == 1.0 and w[3] == 0.0


@pytest.mark.parametrize("metric", METRICS)
def test_many_components_each_weighed_on_its_own(strip61, metric):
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
def test_focal_on_one_component_falloff_on_another(strip61, metric):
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


# -------------------------------------------------------------------------- real meshes


@pytest.fixture(scope="module")
def ogre():
    with pytest.warns(DegenerateFacesWarning, match="4 zero-area faces"):
        return Mesh.load(MESHES / "ogre.obj")


@pytest.fixture(scope="module")
def bunny():
    return Mesh.load(MESHES / "stanford-bunny.obj")


def _ball(m: Mesh, centre: int, r_focal: float, r_falloff: float):
    d = np.linalg.norm(m.vertices - m.vertices[centre], axis=1)
    return np.flatnonzero(d < r_focal * m.scale), np.flatnonzero((d >= r_focal * m.scale) & (d < r_falloff * m.scale))


def test_ogre_44_parts_and_zero_area_faces(ogre):
    assert ogre.n_components == 44 and len(ogre.degenerate_faces) == 4
    bad = ogre.faces[ogre.degenerate_faces].ravel()
    # A deformer centred on a zero-area face's corner, with the falloff crossing parts.
    fc, fo = _ball(ogre, int(bad[0]), 0.03, 0.25)
    ev = {}
    for metric in METRICS:
        t0 = time.perf_counter()
        e = Deformer("d", focal=fc, falloff=fo, metric=metric).evaluate(ogre)
        assert time.perf_counter() - t0 < 20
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


def test_bunny_holes(bunny):
    assert len(bunny.boundary_edges) > 0  # scanned: open boundaries
    hole = int(bunny.boundary_edges[0, 0])
    fc, fo = _ball(bunny, hole, 0.02, 0.2)
    for metric in METRICS:
        e = Deformer("d", focal=fc, falloff=fo, metric=metric).evaluate(bunny)
        w = valid(e.weights, bunny.n_vertices)
        assert (w[fc] == 1).all() and not w[e.regions.unaffected].any()
        assert np.isfinite(e.d_focal[e.regions.falloff & (bunny.components == bunny.components[hole])]).all()


@pytest.mark.parametrize("scale", [1e6, 1e-6, 1e30, 1e-25])
@pytest.mark.parametrize("metric", METRICS)
def test_weights_do_not_depend_on_the_mesh_scale(strip61, metric, scale):
    V, F, row = strip61
    assert np.allclose(fig5c(V * scale, F, row, metric), row / 60, atol=1e-12, rtol=0)


@pytest.mark.parametrize("scale", [1e6, 1e-6])
def test_real_mesh_weights_are_scale_free(scale):
    m = Mesh.load(MESHES / "woody.obj")
    fc, fo = _ball(m, 0, 0.05, 0.4)
    ms = Mesh(m.vertices * scale, m.faces)
    for metric in METRICS:
        a = Deformer("d", focal=fc, falloff=fo, metric=metric).weights(m)
        b = Deformer("d", focal=fc, falloff=fo, metric=metric).weights(ms)
        assert np.abs(a - b).max() < 1e-12


# ---------------------------------------------------------------------------- selections


@pytest.fixture(scope="module")
def small():
    V, F, _, row = strip(rows=11)
    return Mesh(V, F), row


@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        ({"focal": [100]}, RegionError, ("100", "out of range", "0..32")),
        ({"falloff": [0, 33]}, RegionError, ("33", "out of range")),
        ({"focal": [-1]}, RegionError, ("-1", "negative", "start at 0")),
        ({"focal": [0.5]}, RegionError, ("integers",)),
        ({"focal": [np.nan]}, RegionError, ("integers",)),
        ({"focal": ["a"]}, RegionError, ("integers",)),
        ({"focal": np.ones(5, bool)}, RegionError, ("5 entries", "33 vertices")),
        ({"focal": np.ones((2, 33), bool)}, RegionError, ("one-dimensional",)),
        ({"metric": "geodesik"}, MetricError, ("unknown metric", "surface")),
        (lambda: {"warp": Warp.custom([[0, 0], [0, 1]])}, WarpError, ("increasing",)),
        ({"max_weight": 2.0}, RegionError, ("0 <= min_weight <= max_weight <= 1",)),
        ({"min_weight": 0.8, "max_weight": 0.5}, RegionError, ("min_weight <= max_weight",)),
        ({"max_weight": np.nan}, RegionError, ("max_weight",)),
    ],
    ids=[
        "focal-out-of-range",
        "falloff-out-of-range",
        "negative-index",
        "fractional-index",
        "nan-index",
        "string-index",
        "mask-wrong-length",
        "mask-2d",
        "unknown-metric",
        "warp-x-not-increasing",
        "max-weight-above-1",
        "min-above-max",
        "nan-limit",
    ],
)
def test_bad_selections_are_clear_errors(small, kwargs, error, words, raises):
    mesh, _ = small
    with raises(error, *words):
        Deformer("d", **(kwargs() if callable(kwargs) else kwargs)).weights(mesh)


def test_empty_selection_gives_zero_weights(small):
    mesh, _ = small
    assert not valid(Deformer("d").weights(mesh), mesh.n_vertices).any()


def test_everything_focal_gives_max_weight(small):
    mesh, _ = small
    w = valid(Deformer("d", focal=range(33), max_weight=0.7).weights(mesh), 33)
    assert np.all(w == 0.7)


def test_everything_falloff_needs_a_position(small, raises):
    mesh, row = small
    with raises(RegionError, "control position", "position="):
        Deformer("d", falloff=range(33)).weights(mesh)
    # With a position at row 0: the nearest vertex is the focal stand-in, the far end (row 10) is 0.
    w = valid(Deformer("d", falloff=range(33), position=[0.1, 0.0, 0.0], metric="edges", warp=LIN).weights(mesh), 33)
    i0 = np.flatnonzero((row == 0) & np.isclose(mesh.vertices[:, 0], 0.1))[0]
    assert w[i0] == 1.0 and w[row == 10].min() == 0.0 and w.argmin() in np.flatnonzero(row == 10)


def test_overlapping_focal_and_falloff_focal_wins(small):
    mesh, row = small
    both = Deformer("d", focal=row >= 10, falloff=row >= 0, warp=LIN).weights(mesh)
    ref = Deformer("d", focal=row >= 10, falloff=(row > 0) & (row < 10), warp=LIN).weights(mesh)
    # falloff covering everything: no unaffected region is painted, so its stand-in (row 0) is inferred
    assert np.allclose(valid(both, 33), ref) and np.allclose(ref, row / 10)
    same = Deformer("d", focal=[0, 1, 2], falloff=[0, 1, 2]).weights(mesh)
    assert np.all(same[[0, 1, 2]] == 1.0) and same.sum() == 3.0


def test_selection_with_duplicates_and_unsorted(small):
    mesh, row = small
    d = Deformer("d", focal=[32, 32, 31, 30], falloff=list(range(29, 2, -1)) * 2)
    assert list(d.focal) == [30, 31, 32] and list(d.falloff) == list(range(3, 30))
    valid(d.weights(mesh), 33)


# ------------------------------------------------------------------------------- mesh files


@pytest.mark.parametrize(
    "name, content, error, words",
    [
        ("none.obj", None, MeshFileError, ("no mesh file", "check the path")),
        ("x.fbx", b"", MeshFileError, ("unknown mesh format", ".obj")),
        ("empty.obj", b"", FalloffError, ("empty",)),
        ("garbage.ply", b"\x00\xff" * 100, MeshFileError, ("cannot be read",)),
        ("nan.obj", b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", MeshError, ("nan.obj", "nan")),
        ("oor.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", MeshFileError, ("oor.obj", "cannot be read")),
        (
            "huge.ply",
            b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
            b"property float y\nproperty float z\nend_header\n" + b"\0" * 24,
            MeshFileError,
            ("cannot be read",),
        ),
        (
            "bad.stl",
            b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0\nendloop\nendfacet\nendsolid\n",
            FalloffError,
            ("bad.stl",),
        ),
        ("bad.glb", b"glTF\x02\x00\x00\x00" + b"\xff" * 40, MeshFileError, ("bad.glb",)),
    ],
    ids=[
        "missing",
        "unknown-format",
        "empty-file",
        "garbage",
        "nan-vertex",
        "face-out-of-range",
        "declares-4e9-vertices",
        "broken-stl",
        "broken-glb",
    ],
)
def test_bad_mesh_files(tmp_path, name, content, error, words, raises):
    p = tmp_path / name
    if content is not None:
        p.write_bytes(content)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        with raises(error, *words):
            Mesh.load(p)
    assert time.perf_counter() - t0 < 20


def test_a_folder_is_not_a_mesh(tmp_path, raises):
    (tmp_path / "d.obj").mkdir()
    with raises(MeshFileError, "no mesh file"):
        Mesh.load(tmp_path / "d.obj")
