"""``controls/curve.py``: wire controls and closest points on polylines."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import ControlError
from falloff.engine.controls import CurveControl, closest_points_on_polyline

from .geometry import LINE, cloud

POINTS = cloud()

def test_curve_identity_and_translation():
    c = CurveControl(LINE)
    assert np.array_equal(c.deform(POINTS), POINTS)
    c.translate((0.0, 0.0, 2.0))
    np.testing.assert_allclose(c.deform(POINTS), POINTS + [0, 0, 2], atol=1e-12)
    np.testing.assert_allclose(c.position, [1.0, 0.0, 0.0])  # arc-length midpoint


def test_curve_points_follow_their_closest_curve_point():
    deformed = LINE.copy()
    deformed[1] += [0.0, 0.0, 1.0]
    c = CurveControl(LINE, deformed)
    p = np.array(
        [
            [0.25, 1.0, 0.0],  # closest: segment 0 at t = 0.25 -> moves 0.25 * (0, 0, 1)
            [1.5, -2.0, 3.0],  # segment 1 at t = 0.5 -> 0.5 * (0, 0, 1)
            [1.0, 5.0, 0.0],  # the moved vertex itself -> (0, 0, 1)
            [3.0, 0.5, 0.0],  # past the end (2, 0, 0), which did not move
            [-1.0, 0.0, 0.0],  # before the start
        ]
    )
    expect = p + np.array([[0, 0, 0.25], [0, 0, 0.5], [0, 0, 1.0], [0, 0, 0], [0, 0, 0]])
    np.testing.assert_allclose(c.deform(p), expect, atol=1e-12)


def test_closest_points_on_polyline_matches_dense_sampling():
    poly = np.array([[0, 0, 0], [1, 1, 0], [2, 0, 1], [2, 2, 2]], dtype=float)
    seg, t = closest_points_on_polyline(POINTS, poly)
    found = poly[seg] + t[:, None] * (poly[seg + 1] - poly[seg])
    ts = np.linspace(0, 1, 4001)
    samples = np.concatenate([poly[i] + ts[:, None] * (poly[i + 1] - poly[i]) for i in range(3)])
    dense = np.min(np.linalg.norm(POINTS[:, None] - samples[None], axis=2), axis=1)
    mine = np.linalg.norm(POINTS - found, axis=1)
    assert np.all(mine <= dense + 1e-12)
    assert np.all(dense - mine < 2e-3)  # sampling step ~ sqrt(2)/4000


def test_curve_rejects_bad_input():
    with pytest.raises(ControlError, match="at least 2"):
        CurveControl([[0, 0, 0]])
    with pytest.raises(ControlError, match="shape"):
        CurveControl(LINE, LINE[:2])
