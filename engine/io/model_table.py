"""The parametric model of a project file: a NURBS surface or spline curve beside the ``mesh`` row.

A project on a parametric model (schema 2) stores the model's description
(:meth:`NurbsSurface.to_dict` / :meth:`SplineCurve.to_dict`: degree, control points, full knot
vectors, rational weights) as JSON in one more table, ``model(id = 0, spec TEXT)``, and its
control points in the ``mesh`` row (``n_vertices`` = number of CVs, no faces), so the weights'
shapes and the readers of the ``mesh`` row stay as they are. Mesh projects keep schema 1 and no
``model`` table, so older falloff versions still open them; they refuse a schema-2 file as newer.
"""

from __future__ import annotations

import json
import sqlite3
from typing import Any

import numpy as np

from ..errors import FalloffError, ProjectFileError
from ..model import is_parametric, model_from_dict
from ..nurbs import NurbsSurface
from ..spline import SplineCurve

#: The schema of a project on a parametric model (mesh projects stay at 1).
PARAMETRIC_SCHEMA = 2
MODEL_TABLE = "CREATE TABLE model (id INTEGER PRIMARY KEY CHECK (id = 0), spec TEXT NOT NULL)"
_MAX_MODEL_SPEC = 1 << 28  # bytes of the model's JSON


def model_spec(model: Any) -> str | None:
    """The JSON of a parametric model (``NurbsSurface`` / ``SplineCurve``), or None for a mesh."""
    if not is_parametric(model):
        return None
    return json.dumps(model.to_dict(), allow_nan=False, separators=(",", ":"))


def write_model(con: sqlite3.Connection, spec: str) -> None:
    """Create and fill the ``model`` table (inside the saver's transaction)."""
    con.execute(MODEL_TABLE)
    con.execute("INSERT INTO model VALUES (0, ?)", (spec,))


def read_model(
    con: sqlite3.Connection, path: str, vertices: np.ndarray, n_faces: int
) -> NurbsSurface | SplineCurve | None:
    """The stored parametric model, checked against the ``mesh`` row; None for a mesh project.

    Raises
    ------
    ProjectFileError
        A model that does not describe a valid surface or curve, or whose control points are not
        the stored ``mesh`` vertices.
    """
    found = con.execute("SELECT type FROM sqlite_master WHERE name = 'model'").fetchone()
    if found is None:
        return None
    if found[0] != "table":
        raise ProjectFileError(f"{path} is damaged: 'model' is not a table")
    rows = con.execute("SELECT spec FROM model").fetchmany(2)
    if len(rows) != 1 or not isinstance(rows[0][0], str):
        raise ProjectFileError(f"{path} is damaged: the model table must hold one text row")
    spec = rows[0][0]
    if len(spec) > _MAX_MODEL_SPEC:
        raise ProjectFileError(f"{path}: the stored model is {len(spec)} characters, more than falloff reads")
    try:
        model = model_from_dict(json.loads(spec))
    except (ValueError, RecursionError, FalloffError) as exc:
        raise ProjectFileError(f"{path}: the stored parametric model is invalid ({exc})") from None
    except (TypeError, KeyError, AttributeError, IndexError, OverflowError) as exc:
        raise ProjectFileError(
            f"{path}: the stored parametric model is malformed ({type(exc).__name__}: {exc})"
        ) from None
    if n_faces != 0 or vertices.shape != model.points.shape or not np.array_equal(vertices, model.points):
        raise ProjectFileError(
            f"{path} is damaged: the stored control points do not match the stored model ({model.n_points} CVs)"
        )
    return model
