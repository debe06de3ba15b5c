"""``rhino.py``: OpenNURBS ``.3dm`` files through rhino3dm, read as and written from plain model dicts.

rhino3dm is the peer: it builds the objects read here and reads back what is written.
"""

from __future__ import annotations

import numpy as np
import pytest
import rhino3dm
from falloff.engine import NurbsFileError, NurbsSurface, SplineCurve
from falloff.engine import rhino as R


def test_3dm_made_by_rhino3dm_reads_as_its_nurbs_form(tmp_path):
    # a cylinder Rhino makes: exact circle, rational, OpenNURBS knots
    cyl = rhino3dm.NurbsSurface.CreateFromCylinder(rhino3dm.Cylinder(rhino3dm.Circle(2.0), 3.0))
    f = rhino3dm.File3dm()
    f.Objects.AddSurface(cyl)
    f.Objects.AddCurve(rhino3dm.NurbsCurve.CreateFromCircle(rhino3dm.Circle(rhino3dm.Point3d(0, 0, 1), 1.5)))
    f.Write(str(tmp_path / "cyl.3dm"), 7)
    srf = NurbsSurface.load(tmp_path / "cyl.3dm")
    assert srf.is_rational and srf.shape == (9, 2)
    (u0, u1), (v0, v1) = srf.domain
    for u, v in [(u0, v0), (0.3 * u1, 0.5 * v1), (u1, v1)]:
        p = cyl.PointAt(u, v)
        assert np.allclose(srf.evaluate(u, v), [p.X, p.Y, p.Z], atol=1e-12)
    pts = srf.tessellate(6).vertices
    assert np.allclose(np.linalg.norm(pts[:, :2], axis=1), 2.0, atol=1e-12)
    crv = SplineCurve.load(tmp_path / "cyl.3dm")
    assert crv.arc_length(*crv.domain) == pytest.approx(2 * np.pi * 1.5, rel=1e-12)


def test_bad_3dm_files(tmp_path):
    with pytest.raises(NurbsFileError, match="no such file"):
        NurbsSurface.load(tmp_path / "none.3dm")
    (tmp_path / "junk.3dm").write_bytes(b"not a rhino file at all")
    with pytest.raises(NurbsFileError, match="not an OpenNURBS"):
        NurbsSurface.load(tmp_path / "junk.3dm")
    SplineCurve([[0, 0, 0], [1, 0, 0]], degree=1).save(tmp_path / "line.3dm")
    with pytest.raises(NurbsFileError, match="has no surface"):
        NurbsSurface.load(tmp_path / "line.3dm")


def _circle_file(tmp_path):
    f = rhino3dm.File3dm()
    line = rhino3dm.NurbsCurve.CreateFromLine(rhino3dm.Line(rhino3dm.Point3d(0, 0, 0), rhino3dm.Point3d(1, 0, 0)))
    a = rhino3dm.ObjectAttributes()
    a.Name = "line"
    f.Objects.AddCurve(line, a)
    b = rhino3dm.ObjectAttributes()
    b.Name = "hoop"
    f.Objects.AddCurve(rhino3dm.NurbsCurve.CreateFromCircle(rhino3dm.Circle(2.0)), b)
    path = tmp_path / "two.3dm"
    f.Write(str(path), 7)
    return path


def test_read_3dm_takes_the_first_or_the_named_object(tmp_path, raises):
    path = _circle_file(tmp_path)
    first = R.read_3dm(path, "curve")
    assert first["name"] == "line" and first["degree"] == 1
    np.testing.assert_array_equal(first["control_points"], [[0, 0, 0], [1, 0, 0]])
    hoop = R.read_3dm(path, "curve", name="hoop")
    # Rhino's exact circle: degree 2, 9 control points on the square round it, corners weighted sqrt(2)/2
    assert hoop["kind"] == "spline_curve" and hoop["degree"] == 2 and len(hoop["control_points"]) == 9
    w = np.array(hoop["weights"])
    np.testing.assert_allclose(w, [1, np.sqrt(0.5)] * 4 + [1], atol=1e-15)
    np.testing.assert_allclose(np.abs(np.array(hoop["control_points"])[:, :2]).max(axis=1), 2.0, atol=1e-12)
    assert len(hoop["knots"]) == 9 + 2 + 1  # the full form: OpenNURBS's two end knots added back
    with raises(NurbsFileError, "no curve named 'rim'", "'line', 'hoop'"):
        R.read_3dm(path, "curve", name="rim")


def test_write_3dm_writes_each_model_as_a_named_object(tmp_path):
    srf = NurbsSurface(np.random.default_rng(1).normal(size=(4, 3, 3)), degree=(2, 1))
    srf.name = "patch"
    crv = SplineCurve(np.random.default_rng(2).normal(size=(5, 3)), degree=3, weights=[1, 2, 1, 2, 1])
    crv.name = "rail"
    path = tmp_path / "both.3dm"
    R.write_3dm(path, [srf.to_dict(), crv.to_dict()])
    f = rhino3dm.File3dm.Read(str(path))
    assert [o.Attributes.Name for o in f.Objects] == ["patch", "rail"]
    assert not f.Objects[0].Geometry.IsRational and f.Objects[1].Geometry.IsRational
    p = f.Objects[1].Geometry.PointAt(0.4)
    np.testing.assert_allclose([p.X, p.Y, p.Z], crv.evaluate(0.4), atol=1e-12)
    back = R.read_3dm(path, "surface")
    np.testing.assert_allclose(back["control_points"], srf.to_dict()["control_points"], atol=1e-15)
    assert R.read_3dm(path, "curve")["weights"] == [1, 2, 1, 2, 1]


def test_surface_dict_and_curve_dict_divide_out_the_weights():
    cyl = rhino3dm.NurbsSurface.CreateFromCylinder(rhino3dm.Cylinder(rhino3dm.Circle(2.0), 3.0))
    d = R.surface_dict(cyl, "cyl")
    P, w = np.array(d["control_points"]), np.array(d["weights"])
    assert d["degree"] == [2, 1] and P.shape == (9, 2, 3) and w.shape == (9, 2)
    for i in range(9):
        h = cyl.Points.GetControlPoint(i, 1)
        np.testing.assert_allclose(P[i, 1] * w[i, 1], [h.X, h.Y, h.Z], atol=1e-12)
    np.testing.assert_allclose(P[:, 1, 2], 3.0)
    c = R.curve_dict(rhino3dm.NurbsCurve.CreateFromCircle(rhino3dm.Circle(1.0)), "c")
    assert c["name"] == "c" and c["degree"] == 2


def test_write_3dm_refuses_a_model_opennurbs_calls_invalid(tmp_path, raises):
    bad = SplineCurve(np.random.default_rng(2).normal(size=(5, 3)), degree=3).to_dict()
    bad["knots"] = [0.0] * len(bad["knots"])  # an empty domain
    with raises(NurbsFileError, "valid OpenNURBS", "knots"):
        R.write_3dm(tmp_path / "bad.3dm", [bad])
    assert not (tmp_path / "bad.3dm").exists()
