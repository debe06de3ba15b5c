"""Property tests and fuzzing (hypothesis): random meshes, regions, warps, rigs and mutated files.

Invariants held on every example:

- weights are finite and in [0, 1]; focal vertices are at ``max_weight``, unaffected ones at 0,
  falloff ones between ``min_weight`` and ``max_weight``;
- blended weights sum to 1 wherever any weight is non-zero ("normalize"), never exceed 1
  ("anchor"), and locked columns are kept;
- identity controls deform nothing: ``rig.deform()`` is the rest pose;
- ``Mesh.load`` on mutated OBJ/PLY/STL/OFF/GLB bytes and ``Rig.open`` on mutated project files
  raise nothing but a :class:`FalloffError`; what they do load gives valid weights.

CI runs a modest number of examples; set ``FALLOFF_FUZZ_EXAMPLES`` for a longer run by hand
(docs/ROBUSTNESS.md lists the runs made).
"""

from __future__ import annotations

import os
import re

import numpy as np
import pytest
import trimesh
from falloff.engine import Deformer, FalloffError, Mesh, MeshError, MetricError, RegionError, Rig, Warp, WarpError
from falloff.engine.blend import blend
from falloff.engine.controls import CurveControl, LatticeControl, MatrixControl, SurfaceControl, control_from_dict
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ..geometry import grid
from .corpus import open_checked

N = int(os.environ.get("FALLOFF_FUZZ_EXAMPLES", "40"))
SETTINGS = settings(
    max_examples=N,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)
METRICS = ("space", "edges", "surface", "exact")


pytestmark = [
    pytest.mark.filterwarnings("ignore"),  # degenerate faces are the point here
    pytest.mark.usefixtures("quiet_logs"),  # trimesh logs every broken file it is fed
]


# ------------------------------------------------------------------------------- strategies


@st.composite
def meshes(draw, max_vertices: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Random meshes, often broken: duplicated and coincident vertices, zero-area and repeated-index
    faces, non-manifold fans, several parts, isolated vertices, point clouds; any scale."""
    n = draw(st.integers(3, max_vertices))
    pool = draw(st.integers(1, n))  # fewer distinct positions than vertices: duplicates
    coord = st.floats(-1.0, 1.0, allow_nan=False, width=32)
    pts = np.array(draw(st.lists(st.tuples(coord, coord, coord), min_size=pool, max_size=pool)), dtype=float)
    pick = draw(st.lists(st.integers(0, pool - 1), min_size=n, max_size=n))
    V = pts[pick]
    if draw(st.booleans()):  # a flat one (every face in a plane) or a line
        V[:, 2] = 0.0
        if draw(st.booleans()):
            V[:, 1] = 0.0
    V = V * draw(st.sampled_from([1.0, 1e-6, 1e6, 1e-20, 1e20]))
    idx = st.integers(0, n - 1)
    faces = draw(st.lists(st.tuples(idx, idx, idx), max_size=3 * n))
    return V, np.array(faces, dtype=np.int64).reshape(-1, 3)


@st.composite
def grids(draw) -> Mesh:
    """Regular grids, sometimes with a few vertices collapsed onto neighbours (degenerate faces)."""
    nx, ny = draw(st.integers(2, 8)), draw(st.integers(2, 8))
    V, F, _, _ = grid(nx, ny, width=draw(st.floats(0.1, 10)), height=draw(st.floats(0.1, 10)))
    for i in draw(st.lists(st.integers(0, len(V) - 2), max_size=3)):
        V[i] = V[i + 1]
    V[:, 2] = draw(st.lists(st.floats(-0.5, 0.5, width=32), min_size=len(V), max_size=len(V)))
    return Mesh(V, F)


def subsets(n: int):
    # Repeats are fine (sorted, unique), but 3+ entries that are all 0 or 1 read as a mask given as
    # numbers and are refused (issue 14, tests/hardening/test_selections.py); draw masks as bool instead.
    indices = st.lists(st.integers(0, n - 1), max_size=n).filter(lambda xs: len(xs) < 3 or max(xs) > 1)
    return indices | st.lists(st.booleans(), min_size=n, max_size=n).map(lambda m: np.array(m, dtype=bool))


@st.composite
def warps(draw) -> Warp:
    kind = draw(st.sampled_from(["linear", "cubic", "bspline", "custom"]))
    if kind in ("linear", "cubic"):
        return Warp(kind)
    k = draw(st.integers(2, 7))
    ys = draw(st.lists(st.floats(0, 1), min_size=k, max_size=k))
    if kind == "bspline":
        xs = sorted(draw(st.lists(st.floats(0, 1), min_size=k - 2, max_size=k - 2)))
        return Warp.bspline(np.c_[[0.0, *xs, 1.0], ys])
    xs = np.unique(np.round(draw(st.lists(st.floats(0, 1), min_size=k, max_size=k)), 4))
    if len(xs) < 2:
        xs = np.array([0.0, 1.0])
    return Warp.custom(np.c_[xs, ys[: len(xs)] + [0.5] * (len(xs) - len(ys[: len(xs)]))])


@st.composite
def deformers(draw, n: int, name: str = "d") -> Deformer:
    hi = draw(st.floats(0, 1))
    lo = draw(st.floats(0, hi))
    return Deformer(
        name,
        focal=draw(subsets(n)),
        falloff=draw(subsets(n)),
        metric=draw(st.sampled_from(METRICS)),
        warp=draw(warps()),
        max_weight=hi,
        min_weight=lo,
        position=draw(st.none() | st.tuples(*[st.floats(-1, 1)] * 3)),
    )


def check_weights(d: Deformer, mesh: Mesh) -> np.ndarray | None:
    """The deformer's weights with every invariant checked; None for the documented refusals."""
    try:
        ev = d.evaluate(mesh)
    except MetricError as exc:  # a point cloud asked for edges or surface
        assert mesh.n_faces == 0 and d.metric != "space" and "metric='space'" in str(exc)
        return None
    except RegionError as exc:  # neither focal nor unaffected anywhere, and no position
        assert d.control_position is None and "position" in str(exc)
        return None
    w, r = ev.weights, ev.regions
    assert w.shape == (mesh.n_vertices,) and np.isfinite(w).all()
    assert w.min() >= 0.0 and w.max() <= 1.0
    assert (w[r.focal] == d.max_weight).all()
    assert (w[r.unaffected] == 0.0).all()
    fo = w[r.falloff]
    assert ((fo >= d.min_weight - 1e-12) | (fo == 0.0)).all() and (fo <= d.max_weight + 1e-12).all()
    assert (r.focal ^ r.falloff ^ r.unaffected).all() and not (r.focal & r.falloff).any()
    assert np.isfinite(ev.raw).all() and ev.raw.min() >= 0 and ev.raw.max() <= 1
    return w


# --------------------------------------------------------------------------------- weights


@SETTINGS
@given(data=st.data())
def test_weights_on_random_broken_meshes(data):
    V, F = data.draw(meshes())
    try:
        mesh = Mesh(V, F)
    except MeshError as exc:  # documented: sizes below 1e-30 (tiny coordinates times 1e-20) are refused
        assert "rescale" in str(exc) and np.ptp(V, axis=0).max() < 1e-30
        return
    check_weights(data.draw(deformers(mesh.n_vertices)), mesh)


@SETTINGS
@given(data=st.data())
def test_weights_on_random_grids_every_metric(data):
    mesh = data.draw(grids())
    d = data.draw(deformers(mesh.n_vertices))
    for metric in METRICS:
        d.metric = metric
        check_weights(d, mesh)


@SETTINGS
@given(w=warps(), x=st.lists(st.floats(-1, 2, allow_nan=False), min_size=1, max_size=50))
def test_warps_map_into_the_unit_interval(w, x):
    y = w(np.array(x))
    assert np.isfinite(y).all() and y.min() >= 0 and y.max() <= 1
    ends = (w.points[0, 1], w.points[-1, 1]) if w.kind in ("bspline", "custom") else (0.0, 1.0)
    assert (w(0.0), w(1.0)) == pytest.approx(ends, abs=1e-6)  # starts at the first point, ends at the last
    assert Warp.from_dict(w.to_dict()) == w


@SETTINGS
@given(pts=st.lists(st.tuples(st.floats(allow_nan=True), st.floats(allow_nan=True)), max_size=6))
def test_any_warp_points_give_a_warp_or_a_warp_error(pts):
    for kind in ("bspline", "custom"):
        try:
            w = Warp(kind, pts)
        except WarpError:
            continue
        y = w(np.linspace(0, 1, 33))
        assert np.isfinite(y).all() and y.min() >= 0 and y.max() <= 1


JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**20), 10**20) | st.floats() | st.text(max_size=5),
    lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=8), c, max_size=4),
    max_leaves=12,
)
FIELDS = st.sampled_from(
    [
        "name",
        "focal",
        "falloff",
        "metric",
        "warp",
        "max_weight",
        "min_weight",
        "offsets",
        "overrides",
        "position",
        "control",
        "kind",
        "points",
        "matrix",
        "pivot",
        "lower",
        "upper",
        "shape",
        "rest",
        "deformed",
        "vertices",
        "faces",
        "outside",
    ]
)
WORDS = st.sampled_from(["d", "surface", "custom", "bspline", "matrix", "lattice", "curve", "rest"])


@SETTINGS
@given(d=st.dictionaries(FIELDS, JSON | st.lists(st.integers(0, 50), max_size=5) | WORDS, max_size=8))
def test_saved_descriptions_raise_only_falloff_errors(d):
    """Deformer / Warp / control descriptions as a project file may hold them, with anything in them."""
    for build in (Deformer.from_dict, Warp.from_dict, control_from_dict):
        try:
            build(d)
        except FalloffError:
            pass


# ----------------------------------------------------------------------------------- blends


@SETTINGS
@given(
    W=st.integers(1, 20).flatmap(
        lambda n: st.integers(0, 5).flatmap(
            lambda k: st.lists(st.lists(st.floats(0, 1), min_size=k, max_size=k), min_size=n, max_size=n)
        )
    ),
    mode=st.sampled_from(["normalize", "anchor", "none"]),
    data=st.data(),
)
def test_blends(W, mode, data):
    W = np.array(W, dtype=float).reshape(len(W), -1)
    k = W.shape[1]
    locked = np.array(data.draw(st.lists(st.booleans(), min_size=k, max_size=k)), dtype=bool)
    B = blend(W, mode, locked=locked)
    assert B.shape == W.shape and np.isfinite(B).all() and B.min(initial=0) >= 0
    assert np.array_equal(B[:, locked], W[:, locked])  # locked columns are kept exactly
    if mode == "none":
        assert np.array_equal(B, W)
        return
    free_sum, lock_sum = W[:, ~locked].sum(axis=1), W[:, locked].sum(axis=1)
    s = B.sum(axis=1)
    room = (free_sum > 0) & (lock_sum <= 1)
    if mode == "normalize":
        assert np.allclose(s[room], 1.0)  # sum to 1 wherever an unlocked weight is non-zero
    else:
        assert (s[room] <= 1 + 1e-9).all()
        assert np.allclose(s[room & (free_sum + lock_sum > 1)], 1.0)
        keep = room & (free_sum + lock_sum <= 1)
        assert np.array_equal(B[keep], W[keep])  # below 1: the remainder pins to rest
    assert np.array_equal(B[free_sum == 0], W[free_sum == 0])


@SETTINGS
@given(data=st.data())
def test_rig_blends_and_identity_controls(data):
    mesh = data.draw(grids())
    n, V = mesh.n_vertices, mesh.vertices
    k = data.draw(st.integers(1, 4))
    controls = [
        lambda: MatrixControl(pivot=V.mean(axis=0)),
        lambda: LatticeControl.around(V, shape=(3, 2, 2)),
        lambda: CurveControl(V[[0, -1]] + [0, 0, 1e-3]),
        lambda: SurfaceControl(V[:3] + [0, 0, 1], [[0, 1, 2]]),
    ]
    rig = Rig(mesh, blend=data.draw(st.sampled_from(["normalize", "anchor"])))
    for j in range(k):
        d = data.draw(deformers(n, f"d{j}"))
        d.control = controls[data.draw(st.integers(0, 3))]()
        if check_weights(d, mesh) is None:
            return
        rig.add(d, locked=data.draw(st.booleans()))
    W = rig.weights()
    assert W.shape == (n, k) and np.isfinite(W).all() and W.min() >= 0 and W.max() <= 1 + 1e-12
    raw = rig.raw_weights()
    lock = np.array(rig.locked)
    free_any = raw[:, ~lock].sum(axis=1) > 0
    room = free_any & (raw[:, lock].sum(axis=1) <= 1)
    s = W.sum(axis=1)
    if rig.blend == "normalize":
        assert np.allclose(s[room], 1.0)
    else:
        assert (s[room] <= 1 + 1e-9).all()
    # Every control is at rest: the deformation is the identity.
    P = rig.deform()
    assert np.allclose(P, V, atol=1e-9 * max(mesh.scale, 1.0))


# ----------------------------------------------------------------------------- mutated files


def _seeds() -> dict[str, list[bytes]]:
    V, F, _, _ = grid(3, 3)
    V[:, 2] = np.arange(len(V)) * 0.01
    tm = trimesh.Trimesh(V, F, process=False)
    out: dict[str, list[bytes]] = {}
    for ext, kw in [
        ("obj", {}),
        ("ply", {"encoding": "ascii"}),
        ("ply", {"encoding": "binary"}),
        ("stl", {}),
        ("off", {}),
        ("glb", {}),
    ]:
        b = tm.export(file_type=ext, **kw)
        out.setdefault(ext, []).append(b.encode() if isinstance(b, str) else b)
    out["stl"].append(trimesh.exchange.stl.export_stl_ascii(tm).encode())
    return out


SEEDS = _seeds()
TOKENS = [
    b"nan",
    b"inf",
    b"-1",
    b"0",
    b"99999999999",
    b"1e308",
    b"1e-320",
    b"\n",
    b" ",
    b"f 1 2\n",
    b"v 1 2\n",
    b"f -9 2 3\n",
    b"element vertex 4000000000\n",
    b"\x00\x00\x00\x7f",
    b"\xff\xff\xff\xff",
    b"/",
    b"#",
]


@st.composite
def mutations(draw, seed: bytes) -> bytes:
    """A seed file with 1-4 edits: byte overwrites, deletions, insertions of random or nasty tokens,
    4-byte integer overwrites (sizes, counts, offsets), truncation."""
    b = bytearray(seed)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.integers(0, 5))
        i = draw(st.integers(0, max(len(b) - 1, 0)))
        if op == 0 and b:
            b[i] = draw(st.integers(0, 255))
        elif op == 1:
            del b[i : i + draw(st.integers(1, 16))]
        elif op == 2:
            b[i:i] = draw(st.binary(min_size=1, max_size=8))
        elif op == 3:
            b[i:i] = draw(st.sampled_from(TOKENS))
        elif op == 4 and len(b) > 4:
            b[i : i + 4] = draw(st.binary(min_size=4, max_size=4))
        else:
            b = b[:i]
    return bytes(b)


@st.composite
def mesh_files(draw) -> tuple[str, bytes]:
    ext = draw(st.sampled_from(sorted(SEEDS)))
    return ext, draw(mutations(draw(st.sampled_from(SEEDS[ext]))))


@SETTINGS
@given(f=mesh_files())
def test_mesh_load_on_mutated_files_raises_only_falloff_errors(tmp_path_factory, f):
    ext, data = f
    p = tmp_path_factory.mktemp("m") / f"fuzz.{ext}"
    p.write_bytes(data)
    try:
        mesh = Mesh.load(p)
    except FalloffError:
        return
    for metric in METRICS:
        check_weights(Deformer("d", focal=[0], falloff=range(1, min(mesh.n_vertices, 6)), metric=metric), mesh)


@pytest.fixture(scope="module")
def project_bytes(tmp_path_factory) -> bytes:
    V, F, col, _ = grid(5, 5)
    rig = Rig(Mesh(V, F))
    rig.add(Deformer("a", focal=col == 0, falloff=(col > 0) & (col < 3), control=MatrixControl().translate((0, 0, 1))))
    rig.add(Deformer("b", focal=col == 4, falloff=col == 3, metric="space", warp=Warp.custom()))
    p = tmp_path_factory.mktemp("p") / "seed.falloff"
    rig.save(p)
    return p.read_bytes()


@SETTINGS
@given(data=st.data())
def test_rig_open_on_mutated_project_files_raises_only_falloff_errors(tmp_path_factory, project_bytes, data):
    if data.draw(st.booleans()):  # hit the text the opener reads: names, JSON, meta values, schema
        blob = bytearray(project_bytes)
        runs = [m.span() for m in re.finditer(rb"[ -~]{4,}", project_bytes)]
        for _ in range(data.draw(st.integers(1, 3))):
            a, b = data.draw(st.sampled_from(runs))
            blob[data.draw(st.integers(a, b - 1))] = data.draw(st.integers(0, 255))
        blob = bytes(blob)
    else:
        blob = data.draw(mutations(project_bytes))
        if data.draw(st.booleans()):  # keep the length: corrupt pages in place, the harder case for SQLite
            blob = (blob + project_bytes[len(blob) :])[: len(project_bytes)]
    p = tmp_path_factory.mktemp("r") / "fuzz.falloff"
    p.write_bytes(blob)
    open_checked(p)
