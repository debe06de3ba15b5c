"""Exports and imports of deformation weights: glTF 2.0 skins, .npz, JSON, Maya deformerWeights XML.

All writers are atomic (a temporary file in the same folder, then ``os.replace``), and all
readers validate what they read and raise :class:`~falloff.engine.errors.ExportError` (or
:class:`~falloff.engine.errors.ProjectFileError` for unreadable files) naming the problem.
No pickle: ``.npz`` is read with ``allow_pickle=False``.

glTF layout (:func:`write_gltf`): one skinned mesh node and a joint hierarchy
``falloff_root -> one joint per deformer`` (named after it, placed at its control position).
The root joint carries the rest weight (``1 - sum w`` where positive; all of it on vertices no
deformer touches), so an "anchor" rig skins correctly; JOINTS_0 / WEIGHTS_0 hold each vertex's
top 4 influences, renormalized to sum to 1.
"""

from __future__ import annotations

import base64
import binascii
import io
import json
import os
import re
import zipfile
import zlib
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any
from xml.sax.saxutils import quoteattr

import numpy as np
import pygltflib as g
from defusedxml import DefusedXmlException
from defusedxml.ElementTree import ParseError, fromstring

from ._files import atomic_write, check_regular, file_mode, read_regular
from .errors import ExportError, ProjectFileError, qclip

if TYPE_CHECKING:
    from .mesh import Mesh

__all__ = [
    "ROOT_JOINT",
    "file_mode",
    "read_gltf_weights",
    "read_json",
    "read_maya",
    "read_npz",
    "read_weights",
    "skin_influences",
    "weights_format",
    "write_gltf",
    "write_json",
    "write_maya",
    "write_npz",
]

ROOT_JOINT = "falloff_root"
JSON_FORMAT = "falloff-weights"
JSON_VERSION = 1
_MAX_READ = 2**31  # bytes: refuse to read weight files larger than this
_MAX_CELLS = 2**28  # weights in one matrix read from a file (2 GiB of float64)
_SPARSE_BYTES = 64 << 20  # a matrix sized only by a sparse file's largest index: at most this, or 64 x the file


# ------------------------------------------------------------------------------- helpers


def _check_cells(n: int, k: int, path: str) -> None:
    """Refuse a weight matrix too large to allocate (a declared size is never trusted blindly)."""
    if n * k > _MAX_CELLS:
        raise ExportError(
            f"{path} would need a {n} x {k} weight matrix ({n * k * 8 / 2**30:.1f} GiB), more than falloff "
            f"reads ({_MAX_CELLS} weights); the file is damaged or not for this mesh"
        )


def _check_matrix(weights: Any, names: Sequence[str]) -> tuple[np.ndarray, list[str]]:
    try:
        w = np.asarray(weights, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ExportError(f"weights must be an (n_vertices, n_deformers) array of numbers: {exc}") from None
    if w.ndim != 2:
        raise ExportError(f"weights must be an (n_vertices, n_deformers) matrix, got shape {w.shape}")
    names = [str(n) for n in names]
    if len(names) != w.shape[1]:
        raise ExportError(f"{w.shape[1]} weight columns but {len(names)} names; pass one name per deformer")
    if len(set(names)) != len(names):
        raise ExportError(f"deformer names must be unique, got {names}")
    if not np.all(np.isfinite(w)):
        raise ExportError("weights contain NaN or infinite values; recompute them before exporting")
    return w, names


def _read_bytes(path: str | os.PathLike[str], what: str) -> bytes:
    return read_regular(path, "file", ProjectFileError, _MAX_READ)


def _check_read(w: np.ndarray, names: list[str], n_vertices: int | None, path: str) -> None:
    if n_vertices is not None and w.shape[0] != n_vertices:
        raise ExportError(
            f"{path} has weights for {w.shape[0]} vertices but the mesh has {n_vertices}; "
            "it was made for another mesh (or a different vertex order)"
        )


def weights_format(path: str | os.PathLike[str], format: str | None = None) -> str:
    """ "npz", "json" or "maya", from ``format`` or the file extension (.npz, .json, .xml)."""
    if format is not None:
        fmt = format.lower()
        if fmt == "xml":
            fmt = "maya"
        if fmt not in ("npz", "json", "maya"):
            raise ExportError(f"unknown weights format {format!r}; use 'npz', 'json' or 'maya'")
        return fmt
    ext = os.path.splitext(os.fspath(path))[1].lower()
    table = {".npz": "npz", ".json": "json", ".xml": "maya"}
    if ext not in table:
        raise ExportError(
            f"cannot tell the weights format of {os.fspath(path)!r} from its extension; "
            "use .npz, .json or .xml (Maya deformerWeights), or pass format="
        )
    return table[ext]


def read_weights(
    path: str | os.PathLike[str], format: str | None = None, *, n_vertices: int | None = None
) -> tuple[np.ndarray, list[str]]:
    """Read a weight matrix written by any of the writers here (or by Maya's deformerWeights)."""
    fmt = weights_format(path, format)
    reader = {"npz": read_npz, "json": read_json, "maya": read_maya}[fmt]
    return reader(path, n_vertices=n_vertices)


# ----------------------------------------------------------------------------------- npz


def write_npz(path: str | os.PathLike[str], weights: Any, names: Sequence[str], *, blend: str = "") -> None:
    """Write ``weights`` (n, k) float64 and ``names`` (k,) str to a compressed .npz (no pickle).

    Arrays: ``weights``, ``names``, ``format`` ("falloff-weights"), ``version``, ``blend``.
    """
    w, nm = _check_matrix(weights, names)
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        weights=w,
        names=np.array(nm, dtype=str) if nm else np.zeros(0, dtype="<U1"),
        format=np.array(JSON_FORMAT),
        version=np.array(JSON_VERSION),
        blend=np.array(str(blend)),
    )
    atomic_write(path, buf.getvalue(), ExportError)


def _check_npz_sizes(buf: Any, p: str, n_vertices: int | None) -> None:
    """Read the ``weights`` and ``names`` array headers and refuse sizes the file cannot back."""
    with zipfile.ZipFile(buf) as zf:
        members = {i.filename: i for i in zf.infolist()}
        shapes = {}
        for key in ("weights", "names"):
            info = members.get(key + ".npy")
            if info is None:
                raise ExportError(f"{p} is an .npz without 'weights' and 'names' arrays; not a weights file")
            with zf.open(info) as f:
                try:
                    version = np.lib.format.read_magic(f)
                    if version == (1, 0):
                        shape, _fortran, dtype = np.lib.format.read_array_header_1_0(f)
                    elif version == (2, 0):
                        shape, _fortran, dtype = np.lib.format.read_array_header_2_0(f)
                    else:
                        raise ValueError(f"unsupported .npy version {version}")
                except ValueError as exc:
                    raise ExportError(f"{p}: the {key!r} array has a damaged header ({exc})") from None
            count = int(np.prod(shape, dtype=object))
            if dtype.hasobject:
                raise ExportError(f"{p} holds data that needs pickle to load, which falloff never runs")
            if count * dtype.itemsize > info.file_size:
                raise ExportError(
                    f"{p}: the {key!r} array declares shape {shape} but its member holds only "
                    f"{info.file_size} bytes; the file is damaged"
                )
            shapes[key] = shape
    w = shapes["weights"]
    if len(w) == 2:
        if n_vertices is not None and w[0] != n_vertices:
            raise ExportError(
                f"{p} has weights for {w[0]} vertices but the mesh has {n_vertices}; "
                "it was made for another mesh (or a different vertex order)"
            )
        _check_cells(int(w[0]), int(w[1]), p)


def read_npz(path: str | os.PathLike[str], *, n_vertices: int | None = None) -> tuple[np.ndarray, list[str]]:
    """Read a .npz from :func:`write_npz` (or any .npz with ``weights`` and ``names``).

    The arrays' headers are checked against the member sizes and ``n_vertices`` before anything
    is decompressed, so a small file declaring a huge array allocates nothing.
    """
    p = os.fspath(path)
    data = _read_bytes(p, "weights")
    try:
        _check_npz_sizes(io.BytesIO(data), p, n_vertices)  # before np.load allocates what it declares
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            if "weights" not in z.files or "names" not in z.files:
                raise ExportError(f"{p} is an .npz without 'weights' and 'names' arrays; not a weights file")
            w = np.asarray(z["weights"])
            names = z["names"]
    except (zipfile.BadZipFile, EOFError, OSError, zlib.error) as exc:
        raise ProjectFileError(f"{p} is not a readable .npz file ({exc}); it may be truncated") from None
    except ValueError as exc:  # object arrays need pickle: refused
        raise ExportError(f"{p} holds data that needs pickle to load, which falloff never runs ({exc})") from None
    if w.ndim != 2 or w.dtype.kind not in "fiu":
        raise ExportError(f"{p}: 'weights' must be a 2-D numeric array, got {w.dtype} {w.shape}")
    if names.ndim != 1 or names.dtype.kind not in "U" or len(names) != w.shape[1]:
        raise ExportError(f"{p}: 'names' must be {w.shape[1]} strings, got {names.dtype} {names.shape}")
    w = w.astype(np.float64)
    if not np.all(np.isfinite(w)):
        raise ExportError(f"{p}: weights contain NaN or infinite values")
    out_names = [str(s) for s in names]
    _check_read(w, out_names, n_vertices, p)
    return w, out_names


# ---------------------------------------------------------------------------------- JSON


def write_json(path: str | os.PathLike[str], weights: Any, names: Sequence[str], *, blend: str = "") -> None:
    """Write weights as JSON: ``{"format", "version", "n_vertices", "blend", "deformers": [...],
    "weights": {name: [w_0, ..., w_n-1]}}``. Floats are written exactly (shortest repr)."""
    w, nm = _check_matrix(weights, names)
    doc = {
        "format": JSON_FORMAT,
        "version": JSON_VERSION,
        "n_vertices": int(w.shape[0]),
        "blend": str(blend),
        "deformers": nm,
        "weights": {n: w[:, j].tolist() for j, n in enumerate(nm)},
    }
    atomic_write(path, json.dumps(doc, separators=(",", ":")).encode("utf-8"), ExportError)


def read_json(path: str | os.PathLike[str], *, n_vertices: int | None = None) -> tuple[np.ndarray, list[str]]:
    """Read a JSON file from :func:`write_json`."""
    p = os.fspath(path)
    data = _read_bytes(p, "weights")
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ProjectFileError(f"{p} is not valid JSON ({exc}); it may be truncated") from None
    if not isinstance(doc, dict) or doc.get("format") != JSON_FORMAT:
        raise ExportError(f'{p} is JSON but not a falloff weights file (no "format": "{JSON_FORMAT}")')
    ver = doc.get("version")
    if not isinstance(ver, int) or ver > JSON_VERSION:
        raise ExportError(
            f"{p} is weights format version {qclip(ver, 40)}; this falloff reads up to {JSON_VERSION}; upgrade"
        )
    names, table, n = doc.get("deformers"), doc.get("weights"), doc.get("n_vertices")
    if not isinstance(names, list) or not all(isinstance(s, str) for s in names):
        raise ExportError(f"{p}: 'deformers' must be a list of names")
    if not isinstance(table, dict) or not isinstance(n, int) or isinstance(n, bool) or n < 0:
        raise ExportError(f"{p}: 'weights' must map names to lists and 'n_vertices' be a count")
    if n_vertices is not None and n != n_vertices:
        raise ExportError(
            f"{p} has weights for {n} vertices but the mesh has {n_vertices}; "
            "it was made for another mesh (or a different vertex order)"
        )
    # Every column is checked against the declared count before the matrix is allocated.
    for nm in names:
        col = table.get(nm)
        if not isinstance(col, list) or len(col) != n:
            raise ExportError(f"{p}: weights of {qclip(nm, 80)} must be a list of {n} numbers")
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in col):
            raise ExportError(f"{p}: weights of {qclip(nm, 80)} must be numbers")
    _check_cells(n, len(names), p)
    w = np.zeros((n, len(names)))
    for j, nm in enumerate(names):
        try:
            w[:, j] = table[nm]
        except OverflowError:  # an integer beyond float64
            raise ExportError(f"{p}: weights of {qclip(nm, 80)} hold a number too large for a weight") from None
    if not np.all(np.isfinite(w)):
        raise ExportError(f"{p}: weights contain NaN or infinite values")
    _check_read(w, names, n_vertices, p)
    return w, list(names)


# ------------------------------------------------------------------------ Maya XML


def _fmt(v: float) -> str:
    return repr(float(v))


def write_maya(
    path: str | os.PathLike[str],
    weights: Any,
    names: Sequence[str],
    *,
    vertices: Any = None,
    shape: str = "falloffShape",
    deformer: str = "skinCluster1",
    default_value: float = 0.0,
) -> None:
    """Write Maya ``deformerWeights`` XML (``deformerWeights -import`` reads it).

    One ``<weights deformer=... source=NAME shape=...>`` element per deformer (the source is the
    influence, e.g. a joint, named after the deformer), listing the vertices whose weight differs
    from ``default_value``; with ``vertices``, a ``<shape>`` element with the point positions so
    Maya can also match by position. Values are written at full precision.
    """
    w, nm = _check_matrix(weights, names)
    # Written as text, line by line: an ElementTree of every point was ~70% of a 1M-vertex bake.
    lines = [
        '<?xml version="1.0"?>',
        "<deformerWeight>",
        "  <headerInfo "
        + _xml_attrs(
            # a path's undecodable bytes (surrogateescape) shown as U+FFFD: it is only informative
            fileName=os.fsencode(os.path.abspath(os.fspath(path))).decode("utf-8", "replace").replace(os.sep, "/"),
            worldMatrix=" ".join(_fmt(v) for v in np.eye(4).reshape(-1)) + " ",
        )
        + "/>",
    ]
    if vertices is not None:
        v = np.asarray(vertices, dtype=np.float64)
        if v.shape != (w.shape[0], 3):
            raise ExportError(f"vertices must have shape {(w.shape[0], 3)}, got {v.shape}")
        attrs = _xml_attrs(name=shape, group="-1", stride="3", size=str(len(v)), max=str(len(v)))
        lines.append(f"  <shape {attrs}>")
        lines.extend(
            f'    <point index="{i}" value="{x!r} {y!r} {z!r}"/>' for i, (x, y, z) in enumerate(v.tolist())
        )
        lines.append("  </shape>")
    for j, name in enumerate(nm):
        col = w[:, j]
        idx = np.flatnonzero(col != default_value)
        attrs = _xml_attrs(
            deformer=deformer,
            source=name,
            shape=shape,
            layer=str(j),
            defaultValue=_fmt(default_value),
            size=str(len(idx)),
            max=str(int(idx[-1]) if len(idx) else 0),
        )
        lines.append(f"  <weights {attrs}>")
        points = zip(idx.tolist(), col[idx].tolist(), strict=True)
        lines.extend(f'    <point index="{i}" value="{x!r}"/>' for i, x in points)
        lines.append("  </weights>")
    lines.append("</deformerWeight>\n")
    atomic_write(path, "\n".join(lines).encode("utf-8"), ExportError)


# Characters XML 1.0 cannot hold at all, not even as references (C0 controls but tab, newline,
# carriage return; surrogates; U+FFFE, U+FFFF).
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def _xml_attrs(**attrs: str) -> str:
    """``key="value"`` pairs with the values escaped for an XML attribute.

    Raises
    ------
    ExportError
        For a value holding a character no XML document can contain (NUL, ESC, a lone surrogate).
    """
    for k, v in attrs.items():
        bad = _NOT_XML.search(str(v))
        if bad:
            raise ExportError(
                f"the {k} {qclip(str(v), 80)} holds the character {bad.group()!r}, which XML cannot hold; "
                "rename it (Maya names are letters, digits and underscores)"
            )
    return " ".join(f"{k}={quoteattr(str(v))}" for k, v in attrs.items())


def read_maya(
    path: str | os.PathLike[str], *, n_vertices: int | None = None, deformer: str | None = None
) -> tuple[np.ndarray, list[str]]:
    """Read Maya ``deformerWeights`` XML: one column per ``<weights source=...>`` element.

    Parameters
    ----------
    n_vertices : int, optional
        Number of vertices (rows); otherwise from the ``<shape>`` size (which must list that
        many points), or the largest index + 1.
    deformer : str, optional
        Keep only the ``<weights>`` of that deformer (skinCluster) name.

    Parsed with :mod:`defusedxml`: DOCTYPE and ENTITY declarations are refused in any encoding
    (no entity expansion, no external resources).
    """
    p = os.fspath(path)
    data = _read_bytes(p, "Maya deformerWeights")
    try:
        root = fromstring(data, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise ExportError(
            f"{p} declares a DOCTYPE or entities ({type(exc).__name__}); deformerWeights files have none, refusing it"
        ) from None
    except (ParseError, ValueError, LookupError) as exc:  # LookupError: an unknown declared encoding
        raise ProjectFileError(f"{p} is not well-formed XML ({qclip(str(exc), 200)}); it may be truncated") from None
    if root.tag != "deformerWeight":
        raise ExportError(f"{p} is XML but not a Maya deformerWeights file (root <{qclip(root.tag, 60)}>)")
    cols: list[tuple[str, dict[int, float], float]] = []
    shape_size = None
    for el in root:
        if el.tag == "shape" and shape_size is None:
            try:
                shape_size = int(el.get("size", ""))
            except ValueError:
                shape_size = None
            listed = sum(1 for _ in el.iter("point"))
            if shape_size is not None and shape_size != listed:
                raise ExportError(
                    f"{p}: <shape size={shape_size}> but it lists {listed} points; the file is damaged"
                )
        if el.tag != "weights":
            continue
        if deformer is not None and el.get("deformer") != deformer:
            continue
        name = el.get("source")
        if not name:
            raise ExportError(f"{p}: a <weights> element has no source (influence) name")
        try:
            default = float(el.get("defaultValue", "0"))
            pts = {int(pt.get("index", "")): float(pt.get("value", "")) for pt in el.iter("point")}
        except (ValueError, OverflowError) as exc:
            raise ExportError(
                f"{p}: <weights source={qclip(name, 80)}> has a non-numeric index or value ({qclip(str(exc), 120)})"
            ) from None
        if any(i < 0 for i in pts):
            raise ExportError(f"{p}: <weights source={qclip(name, 80)}> has a negative vertex index")
        cols.append((name, pts, default))
    if not cols:
        raise ExportError(f"{p} has no <weights> elements" + (f" for deformer {qclip(deformer)}" if deformer else ""))
    names = [c[0] for c in cols]
    if len(set(names)) != len(names):
        raise ExportError(f"{p} lists an influence twice; pass deformer= to pick one skinCluster")
    top = max((max(c[1], default=-1) for c in cols), default=-1) + 1
    n = n_vertices if n_vertices is not None else (shape_size if shape_size is not None else top)
    if top > n:
        raise ExportError(f"{p} has weights for vertex {top - 1} but the mesh has {n} vertices")
    if n_vertices is None and shape_size is None and n * len(cols) * 8 > max(_SPARSE_BYTES, 64 * len(data)):
        # Only the largest index says how many vertices there are: 100 bytes must not make 800 MB.
        raise ExportError(
            f"{p} lists a point at vertex {top - 1} but no <shape> with the vertex count; pass n_vertices= "
            "(rig.import_weights does) to read such a sparse file"
        )
    _check_cells(n, len(cols), p)
    w = np.empty((n, len(cols)))
    for j, (_, pts, default) in enumerate(cols):
        w[:, j] = default
        if pts:
            idx = np.fromiter(pts.keys(), dtype=np.int64, count=len(pts))
            w[idx, j] = np.fromiter(pts.values(), dtype=np.float64, count=len(pts))
    if not np.all(np.isfinite(w)):
        raise ExportError(f"{p}: weights contain NaN or infinite values")
    _check_read(w, names, n_vertices, p)
    return w, names


# ---------------------------------------------------------------------------------- glTF


def skin_influences(weights: Any, max_influences: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Joint indices and weights per vertex for a glTF skin with a rest root joint (index 0).

    Influences are ``[rest, w_1, ..., w_k]`` with ``rest = max(0, 1 - sum w)`` (1 on untouched
    vertices); the ``max_influences`` largest are kept and renormalized to sum to 1. Unused slots
    get joint 0 and weight 0.

    Returns
    -------
    joints : (n, max_influences) int64
        Indices into ``[root, deformer 1, ..., deformer k]``.
    weights : (n, max_influences) float64
        Sum to 1 on every row.
    """
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 2 or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ExportError("skin weights must be a finite, non-negative (n, k) matrix")
    rest = np.maximum(1.0 - w.sum(axis=1), 0.0)
    allw = np.concatenate([rest[:, None], w], axis=1)
    m = min(max_influences, allw.shape[1])
    order = np.argsort(-allw, axis=1, kind="stable")[:, :m]
    top = np.take_along_axis(allw, order, axis=1)
    total = top.sum(axis=1, keepdims=True)
    top = top / total  # total > 0: rest is 1 where every w is 0
    joints = np.where(top > 0, order, 0)
    top = np.where(top > 0, top, 0.0)
    if m < max_influences:
        pad = max_influences - m
        joints = np.pad(joints, ((0, 0), (0, pad)))
        top = np.pad(top, ((0, 0), (0, pad)))
    return joints.astype(np.int64), top


def _f32_normalized(top: np.ndarray) -> np.ndarray:
    """float32 weights whose sum is 1 to float32 precision (the largest absorbs the rounding)."""
    f = top.astype(np.float32)
    big = np.argmax(f, axis=1)
    rows = np.arange(len(f))
    others = f.sum(axis=1, dtype=np.float64) - f[rows, big].astype(np.float64)
    f[rows, big] = (1.0 - others).astype(np.float32)
    return f


def write_gltf(
    path: str | os.PathLike[str],
    mesh: Mesh,
    weights: Any,
    names: Sequence[str],
    pivots: Any = None,
    matrices: Sequence[Any] | None = None,
    *,
    max_influences: int = 4,
) -> None:
    """Write a skinned glTF 2.0 mesh: a ``.glb`` (binary) or a ``.gltf`` with an embedded buffer.

    Parameters
    ----------
    path : path
        Ends in .glb or .gltf.
    mesh : Mesh
        Rest pose (POSITION and indices).
    weights : (n, k) array_like
        Blended weights, one column per deformer.
    names : sequence of str
        Joint names (one per deformer; unique, and not ``"falloff_root"``).
    pivots : (k, 3) array_like, optional
        Joint rest positions (default: the origin). Inverse bind matrices are ``T(-pivot)``.
    matrices : sequence of (4, 4) or None, optional
        Posed local transforms about each pivot (a MatrixControl's ``matrix``); when given, the
        joint's node holds ``T(pivot) @ matrix`` as translation/rotation/scale, so viewers show the
        deformed pose. Must be rotation and scale only (no shear).
    max_influences : int
        Influences per vertex (4: JOINTS_0 / WEIGHTS_0 only).
    """
    p = os.fspath(path)
    ext = os.path.splitext(p)[1].lower()
    if ext not in (".glb", ".gltf"):
        raise ExportError(f"glTF files end in .glb or .gltf, got {p!r}")
    if max_influences != 4:
        raise ExportError("only 4 influences per vertex (JOINTS_0 / WEIGHTS_0) are written")
    w, nm = _check_matrix(weights, names)
    if ROOT_JOINT in nm:
        raise ExportError(f"{ROOT_JOINT!r} is the name of the rest joint; rename that deformer")
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if w.shape[0] != len(verts):
        raise ExportError(f"{w.shape[0]} weight rows but the mesh has {len(verts)} vertices")
    if len(faces) == 0:
        raise ExportError("the mesh has no faces; a glTF skin needs triangles")
    k = len(nm)
    piv = np.zeros((k, 3)) if pivots is None else np.asarray(pivots, dtype=np.float64).reshape(k, 3)
    if not np.all(np.isfinite(piv)):
        raise ExportError("joint positions must be finite")

    joints, top = skin_influences(w, max_influences)
    wf = _f32_normalized(top)
    jtype, jdtype = (g.UNSIGNED_BYTE, np.uint8) if k + 1 <= 256 else (g.UNSIGNED_SHORT, np.uint16)
    if k + 1 > 65536:
        raise ExportError("glTF skins hold at most 65536 joints")
    pos = verts.astype(np.float32)
    idx = faces.astype(np.uint32).reshape(-1)
    ibm = np.repeat(np.eye(4, dtype=np.float32)[None], k + 1, axis=0)
    ibm[1:, :3, 3] = -piv.astype(np.float32)
    ibm_cm = np.ascontiguousarray(np.transpose(ibm, (0, 2, 1)))  # glTF matrices are column-major

    blobs: list[bytes] = []
    views: list[g.BufferView] = []
    offset = 0

    def add_view(arr: np.ndarray, target: int | None) -> int:
        nonlocal offset
        data = np.ascontiguousarray(arr).astype(arr.dtype.newbyteorder("<"), copy=False).tobytes()
        pad = (-len(data)) % 4
        views.append(g.BufferView(buffer=0, byteOffset=offset, byteLength=len(data), target=target))
        blobs.append(data + b"\0" * pad)
        offset += len(data) + pad
        return len(views) - 1

    accessors = [
        g.Accessor(
            bufferView=add_view(pos, g.ARRAY_BUFFER),
            componentType=g.FLOAT,
            count=len(pos),
            type=g.VEC3,
            min=pos.min(axis=0).tolist(),
            max=pos.max(axis=0).tolist(),
        ),
        g.Accessor(
            bufferView=add_view(idx, g.ELEMENT_ARRAY_BUFFER),
            componentType=g.UNSIGNED_INT,
            count=len(idx),
            type=g.SCALAR,
        ),
        g.Accessor(
            bufferView=add_view(joints.astype(jdtype), g.ARRAY_BUFFER),
            componentType=jtype,
            count=len(joints),
            type=g.VEC4,
        ),
        g.Accessor(
            bufferView=add_view(wf, g.ARRAY_BUFFER),
            componentType=g.FLOAT,
            count=len(wf),
            type=g.VEC4,
        ),
        g.Accessor(bufferView=add_view(ibm_cm, None), componentType=g.FLOAT, count=k + 1, type=g.MAT4),
    ]
    blob = b"".join(blobs)

    nodes = [g.Node(name=mesh.name or "mesh", mesh=0, skin=0), g.Node(name=ROOT_JOINT, children=list(range(2, k + 2)))]
    for j, name in enumerate(nm):
        node = g.Node(name=name)
        m = None if matrices is None else matrices[j]
        if m is None:
            if np.any(piv[j] != 0):
                node.translation = piv[j].tolist()
        else:
            t, r, s = _decompose(np.asarray(m, dtype=np.float64), piv[j], name)
            if np.any(t != 0):
                node.translation = t.tolist()
            if not np.allclose(r, [0, 0, 0, 1]):
                node.rotation = r.tolist()
            if not np.allclose(s, 1):
                node.scale = s.tolist()
        nodes.append(node)

    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="falloff"),
        scene=0,
        scenes=[g.Scene(nodes=[0, 1])],
        nodes=nodes,
        meshes=[
            g.Mesh(
                name=mesh.name or "mesh",
                primitives=[
                    g.Primitive(
                        attributes=g.Attributes(POSITION=0, JOINTS_0=2, WEIGHTS_0=3), indices=1, mode=g.TRIANGLES
                    )
                ],
            )
        ],
        skins=[g.Skin(name="falloff", inverseBindMatrices=4, skeleton=1, joints=list(range(1, k + 2)))],
        accessors=accessors,
        bufferViews=views,
        buffers=[g.Buffer(byteLength=len(blob))],
    )
    if ext == ".glb":
        gltf.set_binary_blob(blob)
        data = b"".join(gltf.save_to_bytes())
    else:
        gltf.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii")
        data = gltf.to_json().encode("utf-8")
    atomic_write(p, data, ExportError)


def _decompose(m: np.ndarray, pivot: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Translation, quaternion (x, y, z, w) and scale of the joint's local matrix ``T(pivot) @ m``."""
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise ExportError(f"joint {name!r}: matrix must be a finite 4x4")
    a = m[:3, :3]
    s = np.linalg.norm(a, axis=0)
    if np.any(s <= 0):
        raise ExportError(f"joint {name!r}: matrix has a zero scale; glTF joints cannot collapse an axis")
    r = a / s
    if np.linalg.det(r) < 0:
        s[0] = -s[0]
        r[:, 0] = -r[:, 0]
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-6):
        raise ExportError(f"joint {name!r}: matrix has shear, which glTF joints cannot hold; export the rest pose")
    t = pivot + m[:3, 3]
    # Rotation matrix to quaternion (Shepperd's method).
    tr = np.trace(r)
    if tr > 0:
        q = 2.0 * np.sqrt(tr + 1.0)
        quat = [(r[2, 1] - r[1, 2]) / q, (r[0, 2] - r[2, 0]) / q, (r[1, 0] - r[0, 1]) / q, q / 4]
    else:
        i = int(np.argmax(np.diag(r)))
        j, kk = (i + 1) % 3, (i + 2) % 3
        q = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[kk, kk])
        quat = [0.0, 0.0, 0.0, (r[kk, j] - r[j, kk]) / q]
        quat[i] = q / 4
        quat[j] = (r[j, i] + r[i, j]) / q
        quat[kk] = (r[kk, i] + r[i, kk]) / q
    quat = np.array(quat)
    return t, quat / np.linalg.norm(quat), s


def read_gltf_weights(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Read back a glTF skin: (joints (n, 4) int, weights (n, 4) float, joint names).

    Decodes the first primitive's JOINTS_0 / WEIGHTS_0 accessors with pygltflib and numpy. Every
    index, offset and count in the file is checked against what the file holds, so a hostile
    file gives :class:`ExportError` (or :class:`ProjectFileError` when unreadable), nothing else.
    """
    p = os.fspath(path)
    check_regular(p, "glTF file", ProjectFileError)
    if os.path.getsize(p) > _MAX_READ:
        raise ProjectFileError(f"{p} is {os.path.getsize(p)} bytes, more than falloff reads for a glTF file")
    try:
        gltf = g.GLTF2().load(p)
    except Exception as exc:  # pygltflib raises many kinds
        raise ProjectFileError(f"cannot read glTF {p}: {type(exc).__name__}: {qclip(str(exc), 200)}") from None
    try:
        return _gltf_skin(gltf, p, g)
    except (TypeError, IndexError, KeyError, ValueError, AttributeError, OverflowError, binascii.Error) as exc:
        raise ExportError(f"{p} is not a readable glTF skin ({type(exc).__name__}: {qclip(str(exc), 200)})") from None


def _gltf_skin(gltf: Any, p: str, g: Any) -> tuple[np.ndarray, np.ndarray, list[str]]:
    def at(items: Any, i: Any, what: str) -> Any:
        if not isinstance(items, list) or not isinstance(i, int) or isinstance(i, bool) or not 0 <= i < len(items):
            raise ExportError(f"{p}: {what} index {qclip(i, 40)} does not exist in the file")
        return items[i]

    if gltf is None or not gltf.meshes or not gltf.skins:
        raise ExportError(f"{p} has no skinned mesh")
    blob = gltf.binary_blob()
    if blob is None:
        uri = (at(gltf.buffers, 0, "buffer").uri or "") if gltf.buffers else ""
        if not isinstance(uri, str) or not uri.startswith("data:") or "," not in uri:
            raise ExportError(f"{p}: only embedded buffers are read")
        blob = base64.b64decode(uri.split(",", 1)[1], validate=False)
    dtypes = {g.UNSIGNED_BYTE: np.uint8, g.UNSIGNED_SHORT: np.uint16, g.FLOAT: np.float32}

    def read(acc_index: Any, what: str) -> np.ndarray:
        acc = at(gltf.accessors, acc_index, f"{what} accessor")
        view = at(gltf.bufferViews, acc.bufferView, f"{what} buffer view")
        if acc.componentType not in dtypes or acc.type != g.VEC4:
            raise ExportError(f"{p}: {what} must be VEC4 of unsigned bytes, shorts or floats")
        dt = np.dtype(dtypes[acc.componentType]).newbyteorder("<")
        count, start = acc.count, (view.byteOffset or 0) + (acc.byteOffset or 0)
        length = view.byteLength
        for v, nm in ((count, "count"), (start, "offset"), (length, "length")):
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise ExportError(f"{p}: {what} has an invalid {nm} {qclip(v, 40)}")
        need = count * 4 * dt.itemsize
        if (acc.byteOffset or 0) + need > length or start + need > len(blob):
            raise ExportError(
                f"{p}: {what} declares {count} elements ({need} bytes) but its buffer holds fewer; the file is damaged"
            )
        return np.frombuffer(blob, dtype=dt, count=count * 4, offset=start).reshape(count, 4)

    prim = at(at(gltf.meshes, 0, "mesh").primitives, 0, "primitive")
    joints = read(prim.attributes.JOINTS_0, "JOINTS_0").astype(np.int64)
    weights = read(prim.attributes.WEIGHTS_0, "WEIGHTS_0").astype(np.float64)
    skin = at(gltf.skins, 0, "skin")
    names = [at(gltf.nodes, j, "joint node").name for j in (skin.joints or [])]
    if not all(isinstance(nm, str) for nm in names):
        raise ExportError(f"{p}: a joint node has no name")
    if len(joints) and (joints.max() >= len(names) or joints.min() < 0):
        raise ExportError(f"{p}: JOINTS_0 refers to joint {int(joints.max())} but the skin has {len(names)}")
    return joints, weights, names
