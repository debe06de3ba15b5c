"""engine/parametric.py: the checks, sample parameters and Greville picking a surface and a curve share."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import NurbsError, NurbsSurface
from falloff.engine import parametric as P


def _flat(n: int = 4) -> NurbsSurface:
    cps = np.zeros((n, n, 3))
    cps[..., 0], cps[..., 1] = np.meshgrid(np.arange(float(n)), np.arange(float(n)), indexing="ij")
    return NurbsSurface(cps, degree=(1, 1))  # bilinear: Greville points are the control points


def test_interval_samples_cut_each_interval_evenly():
    x, at = P.interval_samples(np.array([0.0, 1.0, 3.0]), 2)
    np.testing.assert_allclose(x, [0.0, 0.5, 1.0, 2.0, 3.0])
    np.testing.assert_array_equal(at, [0, 2, 4])


def test_display_parameters_cut_every_knot_span():
    knots = np.array([0, 0, 0, 0, 1, 2, 2, 2, 2], dtype=float)  # cubic, two spans
    np.testing.assert_allclose(P.display_parameters(knots, 3, 2), [0, 0.5, 1, 1.5, 2])


def test_resolution_and_points_are_checked():
    assert P.check_resolution(3) == (3, 3) and P.check_resolution((2, 5)) == (2, 5)
    for bad in (0, 1.5, (1, 2, 3), "x"):
        with pytest.raises(NurbsError, match="resolution"):
            P.check_resolution(bad)
    with pytest.raises(NurbsError, match=r"shape \(k, 3\)"):
        P.check_control_points(np.zeros((3, 2)), 2, "points")
    with pytest.raises(NurbsError, match="NaN"):
        P.check_control_points([[0, 0, np.nan]], 2, "points")
    with pytest.raises(NurbsError, match="positive"):
        P.check_rational_weights([1.0, 0.0], (2,))
    w = P.check_rational_weights(None, (2, 2))
    assert np.all(w == 1) and not w.flags.writeable


def test_picking_finds_the_nearest_control_point_and_a_soft_brush_around_it():
    srf = _flat()
    assert srf.nearest_cv((2.1, 0.9, 0.3)) == 2 * 4 + 1  # CV (2, 1) in C order
    near = srf.cvs_near((1.0, 1.0, 0.0), 1.01)
    assert set(np.flatnonzero(near)) == {1 * 4 + 1, 0 * 4 + 1, 2 * 4 + 1, 1 * 4 + 0, 1 * 4 + 2}
    idx, f = srf.cv_profile((1.0, 1.0, 0.0), 1.01, softness=0.5)
    assert f[idx.tolist().index(5)] == 1.0  # the centre, inside (1 - softness) * radius
    assert np.all(f[idx != 5] < 0.05)  # at the rim the smoothstep is nearly 0


def test_models_are_equal_by_value_not_by_name():
    a, b = _flat(), _flat()
    b.name = "other"
    assert a == b and a != _flat(5)
