"""engine/weights_cache.py: each deformer's weights computed once per state, kept across undo steps."""

from __future__ import annotations

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, Rig, RigError
from falloff.engine.weights_cache import WeightsCache

from .geometry import grid


def test_the_cache_computes_once_per_state_and_keeps_undo_boundaries():
    v, f, col, _ = grid(6, 6)
    mesh = Mesh(v, f)
    d = Deformer("d", focal=col == 0, falloff=(col > 0) & (col < 4), metric="edges")
    cache = WeightsCache(cache_size=1, keep_size=1)
    first = cache.weights_of(d, mesh)
    np.testing.assert_array_equal(first, d.weights(mesh))
    assert not first.flags.writeable
    assert cache.weights_of(d, mesh) is first and cache.stats == {"computed": 1, "reused": 1}
    cache.keep(d)  # an undo step begins here
    d.falloff = (col > 0) & (col < 3)
    cache.weights_of(d, mesh)  # pushes the first state out of the one-slot recent cache
    d.falloff = (col > 0) & (col < 4)
    assert cache.weights_of(d, mesh) is first  # found among the kept boundaries, not recomputed
    assert cache.stats["computed"] == 2
    cache.prune([])
    cache.weights_of(d, mesh)
    assert cache.stats["computed"] == 3


def test_installed_weights_must_fit():
    d = Deformer("d", focal=[0], falloff=[1])
    with pytest.raises(RigError, match=r"shape \(4,\)"):
        WeightsCache().install(d, np.zeros(3), 4)


def test_undo_restores_weights_from_the_cache():
    v, f, _, _ = grid(41, 41, 2.0, 2.0)
    rig = Rig(Mesh(v, f), [Deformer("d", focal=[820], falloff=np.arange(300, 1300))])
    rig.deformer_weights("d")
    with rig.transaction("stroke"):
        for k in range(8):  # a long stroke: more states than the plain cache holds
            rig.set_regions("d", focal=np.arange(820, 822 + k))
            rig.deformer_weights("d")
    computed = rig.stats["computed"]
    rig.undo()
    rig.deformer_weights("d")
    rig.redo()
    rig.deformer_weights("d")
    assert rig.stats["computed"] == computed, "undo or redo recomputed weights it had"
