"""Deformer weights against the patent's figures and hand-computed geometry."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, RegionError, Warp, distance_field, resolve_regions
from falloff.engine.errors import WarpError
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from .geometry import cylinder_strip, grid, point_to_polyline, strip, thin_disk

METRICS = ("space", "edges", "surface", "exact")


@pytest.mark.parametrize("metric", METRICS)
def test_fig5c_weights_are_the_distance_fraction(fig5c_strip, metric):
    mesh, row = fig5c_strip
    d = Deformer("fig5c_strip", focal=row >= 60, falloff=(row > 0) & (row < 60), metric=metric, warp=Warp.linear())
    w = d.weights(mesh)
    # FIG. 5C: a third of the way from the falloff boundary 0.33, half way 0.50, 3/4 of the way 0.75
    assert np.allclose(w[row == 20], 1 / 3)
    assert np.allclose(w[row == 30], 0.50)
    assert np.allclose(w[row == 45], 0.75)
    assert np.allclose(w[row == 60], 1.0) and np.allclose(w[row == 0], 0.0)
    assert np.allclose(w, row / 60)  # every row: W = D_falloff / (D_focal + D_falloff)


def test_evaluation_exposes_the_distances(fig5c_strip):
    mesh, row = fig5c_strip
    ev = Deformer("x", focal=row >= 60, falloff=(row > 0) & (row < 60), warp=Warp.cubic()).evaluate(mesh)
    i = np.flatnonzero(row == 20)[0]
    assert ev.d_falloff[i] == pytest.approx(20 / 60) and ev.d_focal[i] == pytest.approx(40 / 60)
    assert ev.raw[i] == pytest.approx(1 / 3)
    assert ev.warped[i] == pytest.approx(3 / 9 - 2 / 27) == ev.weights[i]
    assert ev.regions.focal_boundary[row == 60].all() and ev.regions.falloff_boundary[row == 0].all()


def test_curved_strip_surface_follows_arc_space_follows_chord():
    R, angle = 1.5, 0.75 * np.pi
    V, F, theta = cylinder_strip(radius=R, angle=angle, sections=136)
    m = Mesh(V, F)
    k = np.round(theta / (angle / 135)).astype(int)
    focal, falloff = k >= 135, (k > 0) & (k < 135)
    lin = Warp.linear()
    w_surface = Deformer("s", focal=focal, falloff=falloff, metric="surface", warp=lin).weights(m)
    w_space = Deformer("p", focal=focal, falloff=falloff, metric="space", warp=lin).weights(m)
    assert np.allclose(w_surface, theta / angle, atol=1e-9)  # arc-length fraction

    def chord(a):
        return 2 * R * np.sin(a / 2)

    assert np.allclose(w_space, chord(theta) / (chord(theta) + chord(angle - theta)), atol=1e-9)
    # the difference is real: at a quarter of the way the chord weight is clearly off the arc's
    q = k == 34
    assert abs(w_space[q].mean() - w_surface[q].mean()) > 0.02


def test_fig5e_bent_focal_boundary_moves_the_nearest_point():
    """FIG. 5D/5E: a peak on the focal boundary and a deflected falloff boundary.

    The expected weights come from exact planar distances to the two boundary polylines
    (brute force over their segments), not from the engine.
    """
    V, F, col, row = grid(81, 81)
    m = Mesh(V, F)
    x, y = V[:, 0], V[:, 1]
    # focal: above y = 0.8, plus a triangular peak down to y = 0.55 at x = 0.5
    peak = 0.8 - 0.25 * np.clip(1 - np.abs(x - 0.5) / 0.2, 0, None)
    focal = y >= peak - 1e-9
    # unaffected: below a parabola deflected upward in the middle
    bottom = 0.1 + 0.15 * (1 - ((x - 0.5) / 0.5) ** 2)
    unaffected = y <= bottom + 1e-9
    falloff = ~focal & ~unaffected
    ev = Deformer("bent", focal=focal, falloff=falloff, metric="surface", warp=Warp.linear()).evaluate(m)
    fb = ev.regions.focal_boundary
    ub = ev.regions.falloff_boundary
    # exact planar distance to each boundary's vertices joined in x order (both are graphs of x)
    def polyline(mask):
        pts = V[mask][:, :2]
        order = np.lexsort((pts[:, 1], pts[:, 0]))
        return pts[order]

    pts = V[falloff][:, :2]
    d_fc = point_to_polyline(pts, polyline(fb))
    d_fo = point_to_polyline(pts, polyline(ub))
    expected = d_fo / (d_fc + d_fo)
    got = ev.weights[falloff]
    assert np.abs(got - expected).mean() < 0.01
    # below the peak the nearest focal point is the peak's tip, not the straight part of the boundary
    below_peak = np.flatnonzero(falloff & np.isclose(x, 0.5) & np.isclose(y, 0.45))
    straight = np.flatnonzero(falloff & np.isclose(x, 0.0) & np.isclose(y, 0.45))
    assert ev.weights[below_peak][0] > ev.weights[straight][0] + 0.1


def test_thin_disk_surface_wraps_over_the_rim_space_does_not():
    V, F, labels, top, bottom = thin_disk()
    m = Mesh(V, F)
    r = np.linalg.norm(V[:, :2], axis=1)
    focal = (labels == "top") & (r <= 0.1 + 1e-9)
    falloff = ~focal  # no unaffected region: inferred as the vertices farthest from the focal one
    w_surface = Deformer("s", focal=focal, falloff=falloff, metric="surface", warp=Warp.linear()).weights(m)
    w_space = Deformer("p", focal=focal, falloff=falloff, metric="space", warp=Warp.linear()).weights(m)
    # across the surface: lowest at the bottom centre, falling monotonically top -> rim -> bottom
    assert w_surface[bottom] == pytest.approx(0.0, abs=1e-9)
    assert w_surface.argmin() == bottom
    top_ring = (labels == "top") & np.isclose(r, 0.5)
    rim = labels == "rim"
    bottom_ring = (labels == "bottom") & np.isclose(r, 0.5)
    assert w_surface[top_ring].min() > w_surface[rim].max() > w_surface[bottom_ring].max()
    # expected from the unrolled geometry: surface distance from the focal circle r = 0.1 on top
    # to a bottom point at radius s is (1 - 0.1) + 0.05 + (1 - s); to the bottom centre 1.95
    s = 0.5
    d_fc = 0.9 + 0.05 + (1 - s)
    d_fo = s
    assert w_surface[bottom_ring].mean() == pytest.approx(d_fo / (d_fc + d_fo), abs=0.02)
    # through space the bottom centre is 0.05 below the top: its weight stays high
    assert w_space[bottom] > 0.8


def test_limits_rescale_the_falloff_range(fig5c_strip):
    mesh, row = fig5c_strip
    d = Deformer("lim", focal=row >= 60, falloff=(row > 0) & (row < 60), warp=Warp.linear(),
                 max_weight=0.8, min_weight=0.2)
    w = d.weights(mesh)
    assert np.allclose(w[row == 60], 0.8)
    assert np.allclose(w[row == 20], 0.2 + 0.6 / 3)
    assert np.allclose(w[row == 0], 0.0)  # the painted unaffected region stays at 0
    with pytest.raises(RegionError, match="min_weight <= max_weight"):
        d.set_limits(0.3, 0.5)


def test_offsets_and_overrides(fig5c_strip):
    mesh, row = fig5c_strip
    i20 = np.flatnonzero(row == 20)
    d = Deformer("fix", focal=row >= 60, falloff=(row > 0) & (row < 60), warp=Warp.linear())
    d.set_offsets(i20[:1], 0.1)
    d.set_overrides(i20[1:2], 0.9)
    d.set_offsets(np.flatnonzero(row == 60)[:1], 0.5)  # clamped to 1
    w = d.weights(mesh)
    assert w[i20[0]] == pytest.approx(1 / 3 + 0.1)
    assert w[i20[1]] == pytest.approx(0.9)
    assert w[i20[2]] == pytest.approx(1 / 3)
    assert w[np.flatnonzero(row == 60)[0]] == 1.0
    d.clear_overrides()
    assert d.weights(mesh)[i20[1]] == pytest.approx(1 / 3)
    with pytest.raises(RegionError, match=r"\[0, 1\]"):
        d.set_overrides([0], [1.5])


def test_disconnected_mesh_weights_are_finite():
    V, F, col, row = strip()
    V2 = np.vstack([V, V + [1, 0, 0]])
    F2 = np.vstack([F, F + len(V)])
    row2 = np.r_[row, row]
    m = Mesh(V2, F2)
    first = np.arange(len(V2)) < len(V)
    d = Deformer("one", focal=first & (row2 == 60), falloff=first & (row2 > 0) & (row2 < 60), warp=Warp.linear())
    w = d.weights(m)
    assert np.allclose(w[: len(V)], row / 60) and np.allclose(w[len(V) :], 0)
    # focal on one part, falloff on the other: that part infers both boundaries, still finite
    d2 = Deformer("split", focal=first & (row2 == 60), falloff=~first, warp=Warp.linear())
    w2 = d2.weights(m)
    assert np.isfinite(w2).all() and w2.min() >= 0 and w2.max() <= 1
    assert w2[~first].max() == pytest.approx(1.0)


def test_region_errors(fig5c_strip):
    mesh, row = fig5c_strip
    with pytest.raises(RegionError, match="out of range"):
        Deformer("x", focal=[10_000]).weights(mesh)
    with pytest.raises(RegionError, match="negative"):
        Deformer("x", focal=[-1])
    with pytest.raises(RegionError, match="entries"):
        Deformer("x", focal=np.ones(5, bool)).weights(mesh)
    with pytest.raises(ValueError, match="unknown metric"):
        Deformer("x", metric="taxicab")
    # A warp kind by name is that kind (issue 14: it raised a bare TypeError); anything else is a WarpError.
    assert Deformer("x", warp="cubic").warp == Warp.cubic()
    with pytest.raises(WarpError, match="unknown warp 'cubik'"):
        Deformer("x", warp="cubik")
    with pytest.raises(WarpError, match="got int"):
        Deformer("x", warp=3)


def test_nothing_painted_gives_zero_weights(fig5c_strip):
    mesh, _ = fig5c_strip
    assert not Deformer("empty").weights(mesh).any()


def test_to_dict_round_trip_and_fingerprint(fig5c_strip):
    mesh, row = fig5c_strip
    exact = Deformer("chin", focal=row >= 55, falloff=(row > 10) & (row < 55), metric="exact")
    back = Deformer.from_dict(json.loads(json.dumps(exact.to_dict())))
    assert back.metric == "exact" and np.array_equal(back.weights(mesh), exact.weights(mesh))
    d = Deformer("brow", focal=row >= 55, falloff=(row > 10) & (row < 55), metric="edges",
                 warp=Warp.custom([(0, 0), (0.4, 0.2), (1, 1)]), max_weight=0.9, min_weight=0.1,
                 offsets={3: 0.05}, overrides={4: 0.5}, position=(0, 1, 0))
    back = Deformer.from_dict(json.loads(json.dumps(d.to_dict())))
    assert np.array_equal(back.weights(mesh), d.weights(mesh))
    assert back.fingerprint() == d.fingerprint()
    rev = d.revision
    d.warp = Warp.cubic()
    assert d.revision > rev and d.fingerprint() != back.fingerprint()


@pytest.mark.parametrize("name", ["woody", "spot", "homer", "cheburashka", "fandisk", "stanford-bunny", "ogre"])
def test_real_meshes_give_sane_weights(name, real_mesh):
    m = real_mesh(name)
    c = int(np.argmax(np.bincount(m.components)))
    seed = np.flatnonzero(m.components == c)[0]

    d = distance_field(m, [seed], "surface")
    r = np.quantile(d[np.isfinite(d)], 0.1)
    focal, falloff = d < 0.3 * r, (d >= 0.3 * r) & (d < r)
    for metric in METRICS:
        w = Deformer(name, focal=focal, falloff=falloff, metric=metric, warp=Warp.linear()).weights(m)
        assert np.isfinite(w).all() and w.min() >= 0 and w.max() <= 1
        assert np.all(w[focal] == 1.0) and np.all(w[~focal & ~falloff] == 0.0)
        # weights fall with the distance from the seed: compare the inner and outer halves of the ring
        inner, outer = falloff & (d < 0.65 * r), falloff & (d >= 0.65 * r)
        assert w[inner].mean() > w[outer].mean()


def test_real_mesh_weights_match_exact_geodesic_weights(real_mesh):
    """Weights from our surface metric vs weights built from a peer's exact geodesics."""
    import pygeodesic.geodesic as geodesic

    m = real_mesh("fandisk")

    d = distance_field(m, [100], "surface")
    r = np.quantile(d, 0.2)
    focal, falloff = d < 0.3 * r, (d >= 0.3 * r) & (d < r)
    ev = Deformer("f", focal=focal, falloff=falloff, warp=Warp.linear()).evaluate(m)
    exact = geodesic.PyGeodesicAlgorithmExact(m.vertices, m.faces)
    d_fc, _ = exact.geodesicDistances(np.flatnonzero(ev.regions.focal_boundary), None)
    d_fo, _ = exact.geodesicDistances(np.flatnonzero(ev.regions.falloff_boundary), None)
    w_exact = d_fo / (d_fc + d_fo)
    # the peer measures to boundary vertices, we to the boundary polyline: close, not identical
    assert np.abs(ev.weights[falloff] - w_exact[falloff]).mean() < 0.02


def test_exact_metric_weights_on_homer_lie_between_the_bounds(real_mesh):
    """metric="exact": each distance lies between two independent bounds, and the fast front is near.

    The exact distance to a boundary polyline is at least the straight line to it ("space", a
    closed form) and at most pygeodesic's exact distance to the polyline's vertices alone (a
    subset of the polyline)."""
    import pygeodesic.geodesic as geodesic

    m = real_mesh("homer")
    d = distance_field(m, [300], "surface")
    r = np.quantile(d[np.isfinite(d)], 0.15)
    focal, falloff = d < 0.3 * r, (d >= 0.3 * r) & (d < r)
    ev = Deformer("x", focal=focal, falloff=falloff, metric="exact", warp=Warp.linear()).evaluate(m)
    sp = Deformer("s", focal=focal, falloff=falloff, metric="space", warp=Warp.linear()).evaluate(m)
    fast = Deformer("f", focal=focal, falloff=falloff, metric="surface", warp=Warp.linear()).evaluate(m)
    peer = geodesic.PyGeodesicAlgorithmExact(m.vertices, m.faces)
    tol = 1e-9 * m.scale
    for mine, line, boundary in ((ev.d_focal, sp.d_focal, ev.regions.focal_boundary),
                                 (ev.d_falloff, sp.d_falloff, ev.regions.falloff_boundary)):
        vertex_only, _ = peer.geodesicDistances(np.flatnonzero(boundary).astype(np.int32), None)
        assert np.all(mine[falloff] >= line[falloff] - tol)
        assert np.all(mine[falloff] <= vertex_only[falloff] + tol)
    w = ev.weights
    assert np.isfinite(w).all() and w.min() >= 0 and w.max() <= 1
    assert np.all(w[focal] == 1.0) and np.all(w[~focal & ~falloff] == 0.0)
    # the fast front is near, not equal (measured: mean |W_surface - W_exact| 0.71% over this
    # falloff region; fandisk's test above bounds the front's weights at 2% of exact geodesics)
    diff = np.abs(fast.weights[falloff] - w[falloff])
    assert 0 < diff.mean() < 0.01


# ---------------------------------------------------------------------- properties
@st.composite
def random_mesh_and_regions(draw):
    n = draw(st.integers(8, 60))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(n, 3))
    P /= np.linalg.norm(P, axis=1, keepdims=True)
    P *= rng.uniform(0.5, 2.0, size=(n, 1))
    F = ConvexHull(P).simplices
    if draw(st.booleans()):  # collapse a vertex onto another: zero-area faces
        P[1] = P[0]
    focal = rng.random(n) < draw(st.floats(0, 0.5))
    falloff = rng.random(n) < draw(st.floats(0, 1))
    metric = draw(st.sampled_from(METRICS))
    k = draw(st.integers(2, 6))
    pts = np.stack([np.linspace(0, 1, k), rng.random(k)], axis=1)
    warp = draw(st.sampled_from([Warp.linear(), Warp.cubic(), Warp.bspline(pts), Warp.custom(pts)]))
    hi = draw(st.floats(0, 1))
    lo = draw(st.floats(0, 1)) * hi
    return P, F, focal, falloff, metric, warp, hi, lo


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_mesh_and_regions())
def test_weights_are_finite_and_bounded_on_random_meshes(case):
    P, F, focal, falloff, metric, warp, hi, lo = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = Mesh(P, F)
    d = Deformer("r", focal=focal, falloff=falloff, metric=metric, warp=warp, max_weight=hi, min_weight=lo,
                 position=(0, 0, 0))
    w = d.weights(m)
    assert w.shape == (len(P),) and np.isfinite(w).all()
    assert w.min() >= 0 and w.max() <= 1
    assert np.allclose(w[focal], hi)
    reg = resolve_regions(m, focal, falloff, metric=metric, position=(0, 0, 0))
    assert np.all(w[reg.unaffected] == 0)


@pytest.mark.parametrize("bad", [1, "ab", [1], [[0], ["x"]], {"0": "a"}, [[0, 1], [0.5, 0.2, 0.1]]])
def test_saved_corrections_that_are_not_pairs_are_region_errors(bad):
    # found by tests/test_fuzz.py: a saved "offsets": 1 raised a bare TypeError
    for key in ("offsets", "overrides"):
        with pytest.raises(RegionError):
            Deformer.from_dict({"name": "d", key: bad})
