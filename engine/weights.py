"""The patent's pipeline for one deformer: regions -> distances -> ratio -> warp -> limits -> corrections.

The weight of a vertex (patent FIG. 4, claims 4-6 and the weight correction)::

    focal:       max_weight
    falloff:     min_weight + (max_weight - min_weight) * warp(W),
                 W = D_falloff / (D_focal + D_falloff)
    unaffected:  0
    then offsets are added, overrides replace, and the result is clamped to [0, 1].

A falloff vertex that no front reaches (another mesh component with no boundary) gets 0; one
that only the focal front reaches gets ``max_weight``; weights are never NaN.

The data goes down once: :func:`falloff.engine.regions.resolve_regions` gives the masks, the
boundaries and any whole-mesh field it marched while inferring; the fronts that are still needed
run in :func:`falloff.engine.distance.run_distance_jobs`. Heavy state lives on the mesh (graphs,
trees, solver work arrays); here only each deformer's last distances are kept (for as long as the
deformer lives), so changing the warp or limits re-runs only the cheap part.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .corrections import apply_corrections
from .cvnet import points_of
from .distance import run_distance_jobs
from .fmm import FOCAL, UNAFFECTED
from .regions import Regions, needs_inference, painted_boundaries, painted_regions, resolve_regions

if TYPE_CHECKING:
    from .deformer import Deformer
    from .mesh import Mesh

__all__ = ["Evaluation", "evaluate", "ratio", "weigh"]

# Each deformer's last regions and distances, dropped with the deformer.
_FRONTS: weakref.WeakKeyDictionary[Any, dict[str, Any]] = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class Evaluation:
    """Everything behind one deformer's weights on one mesh, for display and teaching.

    Attributes
    ----------
    d_focal, d_falloff : (n,) float64
        Distances to the focal and falloff boundaries on falloff vertices (+inf if unreachable);
        0 / NaN on focal vertices and NaN / 0 on unaffected ones, where they are not needed.
    raw : (n,) float64
        W = D_falloff / (D_focal + D_falloff) before the warp: 1 on focal, 0 on unaffected.
    warped : (n,) float64
        warp(W).
    weights : (n,) float64
        Final weights after limits and corrections.
    regions : Regions
    """

    d_focal: np.ndarray
    d_falloff: np.ndarray
    raw: np.ndarray
    warped: np.ndarray
    weights: np.ndarray
    regions: Regions


def _distances(d: Deformer, mesh: Mesh) -> dict[str, Any]:
    """Regions, the falloff vertices and (D_focal, D_falloff) on them, cached per mesh and inputs.

    Returns the deformer's entry: ``fo`` (the falloff vertices), ``d_focal``, ``d_falloff`` (on
    them) and either ``regions`` (when something was inferred) or the painted boundaries'
    indices, from which :func:`_regions` builds the masks only when they are asked for. With
    nothing to infer, no (n,) array is made: the cost of an edit stays with its region.
    """
    pos = d.control_position
    focal, falloff = d.focal, d.falloff
    key = (mesh.uid, d.metric, focal.tobytes(), falloff.tobytes(), None if pos is None else pos.tobytes())
    last = _FRONTS.get(d)
    if last is not None and last["key"] == key:
        return last
    d.validate(mesh)
    entry: dict[str, Any] = {"key": key, "regions": None}
    fields: dict[str, np.ndarray] = {}
    if mesh.n_faces:
        # focal and falloff are sorted unique and in range (Deformer, validate)
        fo, fc_b, fo_b = painted_boundaries(mesh, focal, falloff)
        entry["painted"] = (focal, fo, fc_b, fo_b)
    if not mesh.n_faces or needs_inference(mesh, focal, fo):
        regions = resolve_regions(mesh, focal, falloff, metric=d.metric, position=pos)
        fo = np.flatnonzero(regions.falloff)
        fc_b, fo_b = np.flatnonzero(regions.focal_boundary), np.flatnonzero(regions.falloff_boundary)
        entry["regions"], fields = regions, regions.fields
    painted = (focal, fo)
    jobs = {}
    # Each front stays out of its own region's interior: a shortest path to a boundary never
    # crosses the region behind it. Fields already marched while inferring are reused.
    for name, sources, blocked in (("focal", fc_b, FOCAL), ("falloff", fo_b, UNAFFECTED)):
        if name not in fields:
            jobs[name] = {
                "sources": sources,
                "targets": fo,
                "metric": d.metric,
                "regions": painted,
                "blocked": blocked,
            }
    results = dict(zip(jobs, run_distance_jobs(mesh, list(jobs.values())), strict=True))
    for name, full in fields.items():
        results[name] = full[fo]
    entry.update(fo=fo, d_focal=results["focal"], d_falloff=results["falloff"])
    _FRONTS[d] = entry
    return entry


def _regions(entry: dict[str, Any], mesh: Mesh) -> Regions:
    """The entry's :class:`Regions`, built (once) from the painted boundaries when none was inferred."""
    if entry["regions"] is None:
        entry["regions"] = painted_regions(mesh, *entry["painted"])
    return entry["regions"]


def ratio(d_focal: np.ndarray, d_falloff: np.ndarray) -> np.ndarray:
    """W = D_falloff / (D_focal + D_falloff), with its limits where a front is missing.

    Parameters
    ----------
    d_focal, d_falloff : (m,) float64
        Distances to the focal and to the unaffected boundary (+inf where a front did not reach).

    Returns
    -------
    (m,) float64
        In [0, 1], never NaN: 1 where only the focal front reached or on the focal stand-in
        (D_focal = 0), 0 where neither did.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        w = d_falloff / (d_focal + d_falloff)
    w[np.isinf(d_falloff) & np.isfinite(d_focal)] = 1.0
    w[np.isinf(d_focal) & np.isinf(d_falloff)] = 0.0
    w[d_focal == 0.0] = 1.0
    w[np.isnan(w)] = 0.0
    return w


def evaluate(d: Deformer, mesh: Any) -> Evaluation:
    """Every intermediate quantity of :func:`weigh`: distances, raw and warped W, the regions.

    Parameters
    ----------
    d : Deformer
    mesh : Mesh, NurbsSurface or SplineCurve
        A parametric model is weighed on its control points (n = its number of CVs).

    Returns
    -------
    Evaluation
    """
    mesh = points_of(mesh)
    entry = _distances(d, mesh)
    regions, fo, d_fc, d_fo = _regions(entry, mesh), entry["fo"], entry["d_focal"], entry["d_falloff"]
    n = mesh.n_vertices
    raw = np.zeros(n)
    raw[regions.focal] = 1.0
    raw[fo] = ratio(d_fc, d_fo)
    warped = np.asarray(d.warp(raw), dtype=np.float64)
    hi, lo = d.max_weight, d.min_weight
    out = np.zeros(n)
    out[regions.focal] = hi
    out[fo] = lo + (hi - lo) * warped[fo]
    apply_corrections(out, d.offsets, d.overrides)
    d_focal = np.full(n, np.nan)
    d_falloff = np.full(n, np.nan)
    d_focal[regions.focal] = 0.0
    d_falloff[regions.unaffected] = 0.0
    d_focal[fo] = d_fc
    d_falloff[fo] = d_fo
    return Evaluation(d_focal, d_falloff, raw, warped, out, regions)


def weigh(d: Deformer, mesh: Any) -> np.ndarray:
    """A deformer's weights on every vertex, touching only its painted vertices.

    Parameters
    ----------
    d : Deformer
    mesh : Mesh, NurbsSurface or SplineCurve
        A parametric model is weighed on its control points (n = its number of CVs).

    Returns
    -------
    (n,) float64
        In [0, 1]: ``max_weight`` on focal vertices, 0 on unaffected ones.
    """
    mesh = points_of(mesh)
    entry = _distances(d, mesh)
    fo = entry["fo"]
    # Only the painted vertices are touched: the cost of an edit stays with its region.
    hi, lo = d.max_weight, d.min_weight
    out = np.zeros(mesh.n_vertices)
    focal = d.focal
    out[focal] = hi
    w = np.asarray(d.warp(ratio(entry["d_focal"], entry["d_falloff"])), dtype=np.float64)
    out[fo] = lo + (hi - lo) * w
    # every other entry is 0, already in [0, 1]: only the written ones are clamped
    return apply_corrections(out, d.offsets, d.overrides, touched=(focal, fo))
