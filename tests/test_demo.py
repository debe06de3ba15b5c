"""``demo.py``: what ``falloff demo`` prints is true.

On the cow's head the focal region is the geodesic disc d < 0.08 around the top vertex and the
falloff region the ring 0.08 <= d < 0.35, so by the patent's ratio a vertex at distance d weighs
about (r2 - d) / (r2 - r1) with a linear warp (r1, r2: the regions' outer radii). The regions'
boundaries run through vertices up to an edge (0.048 on average) inside those circles, so the
printed means may differ from that by a few hundredths.
"""

from __future__ import annotations

import re

import numpy as np
from falloff.engine import Mesh, distance_field
from falloff.engine.demo import main


def test_the_demo_prints_the_ratio_of_distances(capsys):
    main()
    out = capsys.readouterr().out
    mesh = Mesh.example("spot")
    d = distance_field(mesh, [int(np.argmax(mesh.vertices[:, 2]))], "surface")
    focal, falloff = d < 0.08, (d >= 0.08) & (d < 0.35)
    assert f"focal {focal.sum()} vertices, falloff {falloff.sum()} vertices" in out
    ring = falloff & (d > 0.2) & (d < 0.22)
    r1, r2 = d[focal].max(), d[falloff].max()
    expect = float(np.mean((r2 - d[ring]) / (r2 - r1)))
    means = dict(re.findall(r"(space|edges|surface|exact)\s+mean weight on the ring [^:]*: ([0-9.]+)", out))
    assert sorted(means) == ["edges", "exact", "space", "surface"]
    for metric, m in means.items():
        assert abs(float(m) - expect) < 0.04, (metric, m, expect)
    (hist,) = re.findall(r"per fifth of \[0, 1\]: \[([0-9, ]+)\]", out)
    assert sum(int(h) for h in hist.split(",")) == falloff.sum()  # every falloff vertex counted once
