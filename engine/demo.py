"""Print focal/falloff weights on the shipped cow: ``python -m falloff.engine.demo``."""

from __future__ import annotations

import time

import numpy as np

from . import Deformer, Mesh, Warp, distance_field


def main() -> None:
    """Print the weights of one deformer on the shipped cow (``falloff demo``)."""
    mesh = Mesh.example("spot")
    # Paint as a script would: the focal region is a small patch around one vertex of the head,
    # the falloff region the ring around it.
    seed = int(np.argmax(mesh.vertices[:, 2]))
    d = distance_field(mesh, [seed], "surface")
    focal, falloff = d < 0.08, (d >= 0.08) & (d < 0.35)
    print(f"{mesh}: focal {focal.sum()} vertices, falloff {falloff.sum()} vertices")
    for metric in ("space", "edges", "surface", "exact"):
        deformer = Deformer("head", focal=focal, falloff=falloff, metric=metric, warp=Warp.linear())
        t = time.perf_counter()
        w = deformer.weights(mesh)
        ms = 1000 * (time.perf_counter() - t)
        ring = falloff & (d > 0.2) & (d < 0.22)
        print(f"  {metric:8s} mean weight on the ring 0.2-0.22 from the seed: {w[ring].mean():.3f}  ({ms:.1f} ms)")
    w = Deformer("head", focal=focal, falloff=falloff, warp=Warp.cubic()).weights(mesh)
    hist, _ = np.histogram(w[falloff], bins=5, range=(0, 1))
    print("  cubic warp, falloff weights per fifth of [0, 1]:", hist.tolist())


if __name__ == "__main__":
    main()
