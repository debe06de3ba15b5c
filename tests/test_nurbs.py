"""NURBS surfaces and spline curves: evaluation against peer libraries, bad input, .3dm files."""

from __future__ import annotations

import numpy as np
import pytest
import rhino3dm
from falloff.engine import NurbsError, NurbsSurface, SplineCurve
from geomdl import NURBS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from .nurbs_geometry import half_cylinder


@pytest.fixture(scope="module")
def random_surface():
    rng = np.random.default_rng(7)
    nu, nv = 7, 5
    P = rng.normal(size=(nu, nv, 3))
    w = rng.uniform(0.4, 2.5, (nu, nv))
    ku = np.r_[0, 0, 0, 0, 0.5, 2.0, 2.0, 3, 3, 3, 3]  # a double interior knot
    kv = np.r_[1, 1, 1, 1.5, 2.5, 4, 4, 4]  # domain [1, 4]
    return NurbsSurface(P, degree=(3, 2), knots=(ku, kv), weights=w), P, w, ku, kv


def _geomdl_surface(P, w, ku, kv, p, q):
    """geomdl's NURBS surface on normalised knots (it works on [0, 1])."""
    nu, nv, _ = P.shape
    s = NURBS.Surface()
    s.degree_u, s.degree_v = p, q
    s.set_ctrlpts([[*(P[i, j] * w[i, j]), w[i, j]] for i in range(nu) for j in range(nv)], nu, nv)
    s.knotvector_u = list((ku - ku[0]) / (ku[-1] - ku[0]))
    s.knotvector_v = list((kv - kv[0]) / (kv[-1] - kv[0]))
    return s


def test_surface_points_match_geomdl(random_surface):
    srf, P, w, ku, kv = random_surface
    rng = np.random.default_rng(1)
    u = rng.uniform(0, 3, 200)
    v = rng.uniform(1, 4, 200)
    u[:3], v[:3] = [0, 3, 2.0], [1, 4, 2.5]  # the domain's corners and a knot line
    peer = _geomdl_surface(P, w, ku, kv, 3, 2)
    want = np.array(peer.evaluate_list([((a - 0) / 3, (b - 1) / 3) for a, b in zip(u, v, strict=True)]))
    assert np.allclose(srf.evaluate(u, v), want, atol=1e-12)
    # the tensor grid path agrees with the scattered one
    us, vs = np.linspace(0, 3, 9), np.linspace(1, 4, 7)
    U, V = np.meshgrid(us, vs, indexing="ij")
    assert np.allclose(srf.evaluate_grid(us, vs), srf.evaluate(U, V), atol=1e-13)


def test_surface_points_match_rhino3dm(random_surface):
    srf, P, w, ku, kv = random_surface
    nu, nv, _ = P.shape
    s = rhino3dm.NurbsSurface.Create(3, True, 4, 3, nu, nv)
    for i in range(nu):
        for j in range(nv):
            x, y, z = P[i, j] * w[i, j]
            s.Points[i, j] = rhino3dm.Point4d(x, y, z, w[i, j])
    for k, t in enumerate(ku[1:-1]):
        s.KnotsU[k] = t
    for k, t in enumerate(kv[1:-1]):
        s.KnotsV[k] = t
    for u, v in [(0.0, 1.0), (0.3, 1.7), (2.0, 2.5), (2.9, 3.99), (3.0, 4.0)]:
        p = s.PointAt(u, v)
        assert np.allclose(srf.evaluate(u, v), [p.X, p.Y, p.Z], atol=1e-12)


def test_tessellation_is_the_surface_and_carries_its_basis(random_surface):
    srf = random_surface[0]
    tess = srf.tessellation(4)
    assert tess.mesh.n_vertices == len(tess.u) == tess.basis.shape[0]
    assert np.allclose(tess.mesh.vertices, srf.evaluate(tess.u, tess.v), atol=1e-12)
    assert np.allclose(tess.interpolate(srf.points), tess.mesh.vertices, atol=1e-12)
    assert np.allclose(tess.interpolate(np.ones(srf.n_points)), 1.0)  # partition of unity, rational too
    # 4 quads per knot span: spans u = [0,.5],[.5,2],[2,3]; v = [1,1.5],[1.5,2.5],[2.5,4]
    assert tess.mesh.n_vertices == (3 * 4 + 1) ** 2
    assert srf.tessellate(2).n_faces == 2 * 6 * 6


def test_greville_abscissae_are_knot_averages(random_surface):
    srf = random_surface[0]
    gu, gv = srf.greville()
    ku, kv = srf.knots
    assert np.allclose(gu, [np.mean(ku[i + 1 : i + 4]) for i in range(7)])
    assert np.allclose(gv, [np.mean(kv[i + 1 : i + 3]) for i in range(5)])


def test_default_knots_are_clamped_uniform_and_rhino_form_is_accepted():
    P = np.zeros((5, 4, 3))
    P[..., 0], P[..., 1] = np.meshgrid(np.arange(5.0), np.arange(4.0), indexing="ij")
    srf = NurbsSurface(P, degree=(3, 2))
    assert srf.knots[0].tolist() == [0, 0, 0, 0, 1, 2, 2, 2, 2]
    assert srf.knots[1].tolist() == [0, 0, 0, 1, 2, 2, 2]
    assert srf.domain == ((0.0, 2.0), (0.0, 2.0))
    short = NurbsSurface(P, degree=(3, 2), knots=([0, 0, 0, 1, 2, 2, 2], [0, 0, 1, 2, 2]))
    assert np.array_equal(short.knots[0], srf.knots[0]) and np.array_equal(short.knots[1], srf.knots[1])
    assert short == srf and short.points.shape == (20, 3)
    assert np.array_equal(srf.points[4 * 2 + 3], P[2, 3])  # C order: i * nv + j


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"control_points": np.zeros((4, 3))}, r"shape \(nu, nv, 3\)"),
        ({"control_points": np.zeros((4, 4, 2))}, r"shape \(nu, nv, 3\)"),
        ({"control_points": np.full((4, 4, 3), np.nan)}, "NaN"),
        ({"degree": (3, 5)}, "at least 6 control points"),
        ({"degree": 0}, ">= 1"),
        ({"degree": 2.5}, "whole number"),
        ({"knots": ([0, 0, 0, 0, 1, 1, 1], None)}, "need 8 knots"),
        ({"knots": ([0, 0, 0, 0, 1, 0.5, 1, 1], None)}, "must not decrease"),
        ({"knots": ([0, 0, 0, 0, np.nan, 1, 1, 1], None)}, "finite"),
        ({"knots": ([0, 0, 0, 0, 0, 0, 0, 0], None)}, "empty domain"),
        ({"knots": [0, 1]}, "pair"),
        ({"weights": np.ones((4, 3))}, r"shape \(4, 4\)"),
        ({"weights": np.r_[np.ones(15), 0.0].reshape(4, 4)}, "positive"),
        ({"weights": np.r_[np.ones(15), -1.0].reshape(4, 4)}, "positive"),
    ],
)
def test_bad_surfaces_say_what_to_fix(kwargs, match):
    args = {"control_points": np.random.default_rng(0).normal(size=(4, 4, 3)), "degree": 3, **kwargs}
    with pytest.raises(NurbsError, match=match):
        NurbsSurface(**args)


def test_interior_knot_repeated_beyond_the_degree_is_refused():
    with pytest.raises(NurbsError, match="repeat interior knots at most 3 times"):
        SplineCurve(np.zeros((8, 3)) + np.arange(8)[:, None], degree=3, knots=[0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2])


def test_parameters_outside_the_domain_are_refused():
    srf = half_cylinder()[0]
    with pytest.raises(NurbsError, match=r"domain \[0, 4\]"):
        srf.evaluate(4.5, 0.0)
    with pytest.raises(NurbsError, match="resolution"):
        srf.tessellate(0)
    assert isinstance(NurbsError("x"), ValueError)


def test_3dm_round_trip(tmp_path, random_surface):
    srf = random_surface[0]
    srf.name = "hood"
    crv = SplineCurve(np.random.default_rng(3).normal(size=(6, 3)), degree=3, weights=np.linspace(0.5, 2, 6))
    crv.name = "rail"
    srf.save(tmp_path / "hood.3dm")
    back = NurbsSurface.load(tmp_path / "hood.3dm")
    assert back.name == "hood" and back.degree == srf.degree
    assert all(np.array_equal(a, b) for a, b in zip(back.knots, srf.knots, strict=True))
    # OpenNURBS keeps (x w, y w, z w, w): dividing back costs at most a rounding
    assert np.allclose(back.control_points, srf.control_points, rtol=1e-15, atol=1e-15)
    assert np.array_equal(back.weights, srf.weights)
    assert np.allclose(back.evaluate(1.1, 2.9), srf.evaluate(1.1, 2.9), atol=1e-14)
    crv.save(tmp_path / "rail.3dm")
    again = SplineCurve.load(tmp_path / "rail.3dm")
    assert again.name == "rail" and again.degree == 3 and np.array_equal(again.knots, crv.knots)
    assert np.allclose(again.control_points, crv.control_points, rtol=1e-15, atol=1e-15)
    # rhino3dm itself reads what we wrote: a rational surface with our knots
    f = rhino3dm.File3dm.Read(str(tmp_path / "hood.3dm"))
    geo = f.Objects[0].Geometry
    assert geo.IsRational and list(geo.KnotsU.ToList()) == srf.knots[0][1:-1].tolist()
    p = geo.PointAt(2.2, 3.3)
    assert np.allclose([p.X, p.Y, p.Z], srf.evaluate(2.2, 3.3), atol=1e-12)


_numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32), st.integers(-5, 5))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    nu=st.integers(0, 6), nv=st.integers(0, 6), p=st.integers(-1, 5), q=st.integers(-1, 5),
    ku=st.none() | st.lists(_numbers, max_size=14), kv=st.none() | st.lists(_numbers, max_size=14),
    w=st.none() | _numbers, nan=st.booleans(),
)
def test_any_input_builds_a_surface_or_says_why(nu, nv, p, q, ku, kv, w, nan):
    """Whatever shapes, degrees, knots and weights: a valid surface, or a NurbsError; nothing else."""
    P = np.random.default_rng(nu * 7 + nv).normal(size=(nu, nv, 3))
    if nan and P.size:
        P[0, 0, 0] = np.nan
    weights = None if w is None else np.full((nu, nv), w, dtype=float)
    try:
        srf = NurbsSurface(P, degree=(p, q), knots=(ku, kv), weights=weights)
    except NurbsError as exc:
        assert str(exc)
        return
    (u0, u1), (v0, v1) = srf.domain
    pts = srf.evaluate(np.linspace(u0, u1, 5), np.linspace(v0, v1, 5))
    assert np.isfinite(pts).all()
    # inside the control points' convex hull, hence their bounding box (positive weights)
    lo, hi = srf.points.min(axis=0), srf.points.max(axis=0)
    tol = 1e-9 * (1 + np.abs(srf.points).max())
    assert (pts >= lo - tol).all() and (pts <= hi + tol).all()
