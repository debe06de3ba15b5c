"""engine/weights.py: the patent's pipeline for one deformer (ratio, warp, limits, corrections)."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Warp
from falloff.engine import weights as W


def test_the_ratio_by_hand_and_where_a_front_is_missing():
    inf = np.inf
    d_focal = np.array([1.0, 3.0, 0.0, 2.0, inf, inf])
    d_falloff = np.array([3.0, 1.0, 5.0, inf, 2.0, inf])
    # 3/4, 1/4; on the focal stand-in 1; only the focal front reached -> 1; only the other -> 0; none -> 0
    np.testing.assert_array_equal(W.ratio(d_focal, d_falloff), [0.75, 0.25, 1.0, 1.0, 0.0, 0.0])


def test_limits_and_corrections_on_the_patent_strip(fig5c_strip):
    mesh, row = fig5c_strip  # FIG. 5C: focal at the top row, falloff between, y = row / 60
    d = Deformer(
        "s", focal=row >= 60, falloff=(row > 0) & (row < 60), warp=Warp.linear(), max_weight=0.8, min_weight=0.2
    )
    v = int(np.flatnonzero(row == 30)[0])
    d.set_offsets([v], [0.05])
    u = int(np.flatnonzero(row == 45)[0])
    d.set_overrides([u], [0.0])
    ev = W.evaluate(d, mesh)
    # W = D_falloff / (D_focal + D_falloff) = row / 60 on this straight strip (the distances are along y)
    fo = (row > 0) & (row < 60)
    np.testing.assert_allclose(ev.raw[fo], row[fo] / 60, atol=1e-9)
    expect = np.where(row >= 60, 0.8, np.where(fo, 0.2 + 0.6 * row / 60, 0.0))
    expect[v] += 0.05
    expect[u] = 0.0
    np.testing.assert_allclose(ev.weights, expect, atol=1e-9)
    np.testing.assert_allclose(W.weigh(d, mesh), ev.weights, atol=1e-12)  # the fast path agrees


def test_warp_change_reuses_the_distances(fig5c_strip, monkeypatch):
    mesh, row = fig5c_strip
    d = Deformer("cache", focal=row >= 60, falloff=(row > 0) & (row < 60))
    d.weights(mesh)
    calls = []
    monkeypatch.setattr(W, "run_distance_jobs", lambda *a, **k: calls.append(1))
    d.warp = Warp.linear()
    assert np.allclose(d.weights(mesh), row / 60) and not calls
    d.falloff = (row > 5) & (row < 60)
    with pytest.raises(TypeError):  # an edit does need new distances: the patched function is called
        d.weights(mesh)
    assert calls


def test_weights_clamp_like_the_evaluation_with_limits_and_corrections_outside_0_1():
    # weigh clamps only the entries it wrote; evaluate clamps all of them: the same weights.
    from falloff.engine import Mesh

    from .geometry import strip

    V, F, col, row = strip()
    mesh = Mesh(V, F)
    d = Deformer("c", focal=row >= 50, falloff=(row > 10) & (row < 50), warp=Warp.linear(),
                 max_weight=0.9, min_weight=0.1,
                 offsets={3: 2.0, 40: -3.0, 100: 0.5}, overrides={7: 1.0, 150: 0.0})
    w = d.weights(mesh)
    ev = d.evaluate(mesh)
    np.testing.assert_array_equal(w, ev.weights)
    assert w.min() >= 0.0 and w.max() <= 1.0
    # vertex c * 61 + r is column c, row r: 3 and 7 unaffected (rows 3, 7), 40 in the falloff (row 40)
    assert w[3] == 1.0 and w[40] == 0.0 and w[7] == 1.0 and w[150] == 0.0
