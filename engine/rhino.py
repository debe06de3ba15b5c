"""Read and write OpenNURBS ``.3dm`` files (Rhino's format) through rhino3dm.

Models travel as the plain description of :meth:`NurbsSurface.to_dict` /
:meth:`SplineCurve.to_dict` (control points, full knot vectors, rational weights), so this module
does not depend on the model classes. OpenNURBS stores control points in homogeneous form
(x w, y w, z w, w) and knot vectors without their two end knots; both are converted here.
rhino3dm is imported when a file is read or written (the ``nurbs`` extra).

Any surface Rhino can give in NURBS form is read (a NURBS surface, a plane, a surface of
revolution, an extrusion, the untrimmed surface of a Brep's face), and any curve (lines, arcs,
polylines, NURBS curves).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ._files import atomic_write
from .errors import NurbsFileError


def _rhino3dm() -> Any:
    try:
        import rhino3dm
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise NurbsFileError(
            "reading and writing .3dm files needs rhino3dm: pip install 'falloff[nurbs]' (or pip install rhino3dm)"
        ) from None
    return rhino3dm


def _nurbs_form(geometry: Any, kind: str) -> Any:
    """The geometry's NURBS surface or curve, or None if it has none of that kind."""
    r = _rhino3dm()
    if kind == "surface":
        if isinstance(geometry, r.NurbsSurface):
            return geometry
        if isinstance(geometry, r.Brep):
            faces = geometry.Faces
            return faces[0].ToNurbsSurface() if len(faces) else None
        if isinstance(geometry, r.Extrusion):
            brep = geometry.ToBrep(False)
            return brep.Faces[0].ToNurbsSurface() if brep is not None and len(brep.Faces) else None
        if isinstance(geometry, r.Surface):
            return geometry.ToNurbsSurface()
        return None
    if isinstance(geometry, r.NurbsCurve):
        return geometry
    if isinstance(geometry, r.Curve):
        return geometry.ToNurbsCurve()
    return None


def _full_knots(onx: Any) -> list[float]:
    k = list(onx.ToList())
    return [k[0], *k, k[-1]]


def surface_dict(s: Any, name: str) -> dict[str, Any]:
    """A rhino3dm NURBS surface as :meth:`NurbsSurface.from_dict` data.

    (nu, nv, 3) points, (nu, nv) weights, knots and degrees.
    """
    nu, nv = s.Points.CountU, s.Points.CountV
    P = np.zeros((nu, nv, 3))
    w = np.ones((nu, nv))
    for i in range(nu):
        for j in range(nv):
            h = s.Points.GetControlPoint(i, j)
            w[i, j] = h.W
            P[i, j] = (h.X / h.W, h.Y / h.W, h.Z / h.W) if h.W != 0 else (np.nan, np.nan, np.nan)
    return {
        "kind": "nurbs_surface",
        "name": name,
        "degree": [s.OrderU - 1, s.OrderV - 1],
        "control_points": P.tolist(),
        "knots": [_full_knots(s.KnotsU), _full_knots(s.KnotsV)],
        "weights": w.tolist(),
    }


def curve_dict(c: Any, name: str) -> dict[str, Any]:
    """A rhino3dm NURBS curve as :meth:`SplineCurve.from_dict` data: (n, 3) points, (n,) weights, knots, degree."""
    n = len(c.Points)
    P = np.zeros((n, 3))
    w = np.ones(n)
    for i in range(n):
        h = c.Points[i]
        w[i] = h.W
        P[i] = (h.X / h.W, h.Y / h.W, h.Z / h.W) if h.W != 0 else (np.nan, np.nan, np.nan)
    return {
        "kind": "spline_curve",
        "name": name,
        "degree": c.Order - 1,
        "control_points": P.tolist(),
        "knots": _full_knots(c.Knots),
        "weights": w.tolist(),
    }


def read_3dm(path: str | os.PathLike[str], kind: str = "surface", name: str | None = None) -> dict[str, Any]:
    """The first surface (``kind="surface"``) or curve (``"curve"``) of a ``.3dm`` file, as a dict.

    Parameters
    ----------
    path : path to a ``.3dm`` file
    kind : {"surface", "curve"}
    name : str, optional
        Take the object with this name (Rhino's object name) instead of the first.

    Raises
    ------
    NurbsFileError
        The file is missing or not OpenNURBS, or holds no such object.
    """
    r = _rhino3dm()
    p = Path(os.fspath(path))
    if not p.is_file():
        raise NurbsFileError(f"{p}: no such file; give the path of a Rhino .3dm file")
    f = r.File3dm.Read(str(p))
    if f is None:
        raise NurbsFileError(f"{p.name} is not an OpenNURBS (.3dm) file rhino3dm can read; save it from Rhino as .3dm")
    names = []
    for obj in f.Objects:
        label = obj.Attributes.Name or ""
        names.append(label)
        if name is not None and label != name:
            continue
        geo = _nurbs_form(obj.Geometry, kind)
        if geo is None:
            continue
        label = label or p.stem
        return surface_dict(geo, label) if kind == "surface" else curve_dict(geo, label)
    which = f"named {name!r} " if name is not None else ""
    raise NurbsFileError(
        f"{p.name} has no {kind} {which}(objects: {', '.join(map(repr, names)) or 'none'}); "
        f"export a NURBS {kind} from Rhino or Maya as .3dm"
    )


def _homogeneous_weights(weights: Any) -> np.ndarray:
    """The weights to store: all 1 for a non-rational model (equal weights change nothing)."""
    w = np.asarray(weights, dtype=np.float64)
    return w if np.ptp(w) > 0 else np.ones_like(w)


def write_3dm(path: str | os.PathLike[str], models: list[dict[str, Any]]) -> None:
    """Write models (``to_dict`` form) to a ``.3dm`` file, one named object each (atomic)."""
    r = _rhino3dm()
    f = r.File3dm()
    for d in models:
        if d["kind"] == "nurbs_surface":
            P = np.asarray(d["control_points"], dtype=np.float64)
            w = _homogeneous_weights(d["weights"])
            p, q = d["degree"]
            nu, nv, _ = P.shape
            s = r.NurbsSurface.Create(3, bool(np.ptp(w) > 0), p + 1, q + 1, nu, nv)
            for i in range(nu):
                for j in range(nv):
                    x, y, z = P[i, j] * w[i, j]
                    s.Points[i, j] = r.Point4d(float(x), float(y), float(z), float(w[i, j]))
            for k, t in enumerate(d["knots"][0][1:-1]):
                s.KnotsU[k] = float(t)
            for k, t in enumerate(d["knots"][1][1:-1]):
                s.KnotsV[k] = float(t)
            geo = s
            add = f.Objects.AddSurface
        else:
            P = np.asarray(d["control_points"], dtype=np.float64)
            w = _homogeneous_weights(d["weights"])
            c = r.NurbsCurve(3, bool(np.ptp(w) > 0), int(d["degree"]) + 1, len(P))
            for i in range(len(P)):
                x, y, z = P[i] * w[i]
                c.Points[i] = r.Point4d(float(x), float(y), float(z), float(w[i]))
            for k, t in enumerate(d["knots"][1:-1]):
                c.Knots[k] = float(t)
            geo = c
            add = f.Objects.AddCurve
        if not geo.IsValid:
            raise NurbsFileError(f"{d['name']!r} does not make a valid OpenNURBS object; check its knots and degree")
        attrs = r.ObjectAttributes()
        attrs.Name = d["name"]
        add(geo, attrs)
    p = Path(os.fspath(path))

    def fill(tmp: str) -> None:
        if not f.Write(tmp, 7):
            raise NurbsFileError(f"rhino3dm could not write {p}; check the folder exists and is writable")

    atomic_write(p, fill, NurbsFileError)  # the one atomic write (engine/_files.py)
