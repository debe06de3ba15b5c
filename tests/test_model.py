"""engine/model.py: what a Rig can hold, and parametric models from their dict form."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Mesh, NurbsError, NurbsSurface, SplineCurve
from falloff.engine.model import coerce_model, is_parametric, model_from_dict

from .geometry import grid


def test_models_from_their_dict_form():
    crv = SplineCurve([[0, 0, 0], [1, 1, 0], [2, 0, 0]], degree=2)
    srf = NurbsSurface(
        np.stack(np.meshgrid(np.arange(3.0), np.arange(3.0), [0.0], indexing="ij"), -1)[:, :, 0], degree=(2, 2)
    )
    assert model_from_dict(crv.to_dict()) == crv
    assert model_from_dict(srf.to_dict()) == srf
    with pytest.raises(NurbsError, match="'nurbs_surface' or 'spline_curve'"):
        model_from_dict({"kind": "teapot"})


def test_what_counts_as_a_model():
    v, f, _, _ = grid(2, 2)
    m = Mesh(v, f)
    crv = SplineCurve([[0, 0, 0], [1, 0, 0]], degree=1)
    assert coerce_model(m) is m and coerce_model(crv) is crv
    assert is_parametric(crv) and not is_parametric(m)
    assert coerce_model(42) is None
