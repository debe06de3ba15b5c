"""engine/io/model_table.py: a parametric model's row beside the mesh row (schema 2), checked on reading."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest
from falloff.engine import Mesh, NurbsSurface, ProjectFileError
from falloff.engine.io.model_table import model_spec, read_model, write_model

from .geometry import grid


def _surface() -> NurbsSurface:
    cps = np.zeros((4, 4, 3))
    cps[..., 0], cps[..., 1] = np.meshgrid(np.arange(4.0), np.arange(4.0), indexing="ij")
    cps[1:3, 1:3, 2] = 1.0
    return NurbsSurface(cps, weights=np.linspace(0.5, 2, 16).reshape(4, 4), name="hood")


def test_a_surface_comes_back_equal_and_a_mesh_has_no_model_row():
    v, f, _, _ = grid(2, 2)
    assert model_spec(Mesh(v, f)) is None
    srf = _surface()
    con = sqlite3.connect(":memory:")
    assert read_model(con, "f", srf.points, 0) is None  # no table: a mesh project
    write_model(con, model_spec(srf))
    back = read_model(con, "f", srf.points, 0)
    assert back == srf and back.name == "hood"


def test_control_points_that_differ_from_the_mesh_row_are_damage():
    srf = _surface()
    con = sqlite3.connect(":memory:")
    write_model(con, model_spec(srf))
    with pytest.raises(ProjectFileError, match="do not match"):
        read_model(con, "f", srf.points + 1.0, 0)
    with pytest.raises(ProjectFileError, match="do not match"):
        read_model(con, "f", srf.points, 3)  # a parametric project stores no faces


def test_a_spec_that_is_not_a_model_is_refused():
    con = sqlite3.connect(":memory:")
    write_model(con, '{"kind": "teapot"}')
    with pytest.raises(ProjectFileError, match="invalid"):
        read_model(con, "f", np.zeros((1, 3)), 0)
