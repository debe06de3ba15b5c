"""Make docs/fig5c.html and docs/fig5e.html: the patent's FIG. 5C and 5E rigs as self-contained pages.

    .venv/bin/python docs/figures_html.py

The regions are notebook 02's (a flat unit square of 101 x 101 vertices, linear warp): FIG. 5C has
a straight focal boundary at y = 0.8 and a straight falloff boundary at y = 0.2; FIG. 5E bends the
focal boundary into a peak (tip at y = 0.6, half width 0.25) and the falloff boundary inward by
0.04. Each gets a joint at the top edge so the page's sliders lift the focal region and show the
falloff; blend "anchor" so the remainder keeps the rest of the sheet in place. Open the pages
straight from disk: they need no server and no internet.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from falloff.engine import Deformer, Mesh, Rig, Warp
from falloff.engine.controls import MatrixControl

DOCS = Path(__file__).resolve().parent


def grid(nx: int, ny: int) -> Mesh:
    """A flat nx-by-ny vertex grid of the unit square in the z = 0 plane, two triangles per square."""
    X, Y = np.meshgrid(np.linspace(0, 1, nx), np.linspace(0, 1, ny), indexing="ij")
    V = np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]
    i = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = i[:-1, :-1].ravel(), i[1:, :-1].ravel(), i[1:, 1:].ravel(), i[:-1, 1:].ravel()
    return Mesh(V, np.r_[np.c_[a, b, c], np.c_[a, c, d]], name=f"grid {nx}x{ny}")


def fig5c_rig() -> Rig:
    """FIG. 5C: focal y >= 0.8, unaffected y <= 0.2, falloff between (notebook 02, section 1)."""
    plane = grid(101, 101)
    y = plane.vertices[:, 1]
    focal, unaffected = y >= 0.8, y <= 0.2
    d = Deformer("FIG. 5C", focal=focal, falloff=~focal & ~unaffected, warp=Warp.linear(),
                 control=MatrixControl(pivot=(0.5, 0.9, 0.0)))
    return Rig(plane, [d], blend="anchor")


def fig5e_rig() -> Rig:
    """FIG. 5E: the focal boundary with a peak, the falloff boundary deflected (notebook 02, section 2)."""
    plane = grid(101, 101)
    x, y = plane.vertices[:, 0], plane.vertices[:, 1]
    peak = 0.8 - 0.2 * np.clip(1 - np.abs(x - 0.5) / 0.25, 0, None)
    dip = 0.2 + 0.04 * (1 - ((x - 0.5) / 0.5) ** 2)
    focal, unaffected = y >= peak - 1e-9, y <= dip + 1e-9
    d = Deformer("FIG. 5E", focal=focal, falloff=~focal & ~unaffected, warp=Warp.linear(),
                 control=MatrixControl(pivot=(0.5, 0.9, 0.0)))
    return Rig(plane, [d], blend="anchor")


def main() -> None:
    fig5c_rig().export_html(DOCS / "fig5c.html", title="FIG. 5C: straight boundaries (US patent 5,892,691)")
    fig5e_rig().export_html(DOCS / "fig5e.html", title="FIG. 5E: a peak on the focal boundary (US patent 5,892,691)")
    for name in ("fig5c.html", "fig5e.html"):
        print(f"wrote docs/{name} ({(DOCS / name).stat().st_size / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
