"""Weight files: ``.npz``, JSON and Maya deformerWeights XML, written atomically and read back with
every size checked before anything is allocated (:class:`~falloff.engine.errors.ExportError`, or
:class:`~falloff.engine.errors.WeightsFileError` for unreadable files). No pickle: ``.npz`` is read
with ``allow_pickle=False``. Arrays and names in, arrays and names out: never a Rig."""

from __future__ import annotations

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
from defusedxml import DefusedXmlException
from defusedxml.ElementTree import ParseError, fromstring

from .._files import atomic_write, read_regular
from ..errors import ExportError, WeightsFileError, qclip

if TYPE_CHECKING:
    pass

JSON_FORMAT = "falloff-weights"
JSON_VERSION = 1
MAX_READ = 2**31  # bytes: refuse to read weight files larger than this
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


def check_matrix(weights: Any, names: Sequence[str]) -> tuple[np.ndarray, list[str]]:
    """A weight matrix to write, (n, k) finite float64, and its k names as str; ``ExportError`` otherwise."""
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
    """The file's bytes; ``what`` names it in the errors ("no such weights file (JSON): ...")."""
    return read_regular(path, what, WeightsFileError, MAX_READ)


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


def write_weights(
    path: str | os.PathLike[str],
    weights: Any,
    names: Sequence[str],
    format: str | None = None,
    *,
    blend: str = "",
    vertices: Any = None,
    **maya: Any,
) -> None:
    """Write a weight matrix as npz, JSON or Maya XML, by ``format`` or the file extension.

    Parameters
    ----------
    path : path
    weights : (n, k) array_like
    names : sequence of str
        (k,) column names.
    format : {"npz", "json", "maya"}, optional
        Overrides the extension (:func:`weights_format`).
    blend : str
        The blend mode, recorded by npz and JSON.
    vertices : (n, 3) array_like, optional
        The points, written by Maya XML's ``<shape>`` element.
    **maya
        ``shape``, ``deformer``, ``default_value`` of :func:`write_maya`.
    """
    fmt = weights_format(path, format)
    if fmt != "maya" and maya:
        raise ExportError(f"{', '.join(sorted(maya))}: options of the Maya format, not of {fmt}")
    if fmt == "npz":
        write_npz(path, weights, names, blend=blend)
    elif fmt == "json":
        write_json(path, weights, names, blend=blend)
    else:
        write_maya(path, weights, names, vertices=vertices, **maya)


def write_npz(path: str | os.PathLike[str], weights: Any, names: Sequence[str], *, blend: str = "") -> None:
    """Write ``weights`` (n, k) float64 and ``names`` (k,) str to a compressed .npz (no pickle).

    Arrays: ``weights``, ``names``, ``format`` ("falloff-weights"), ``version``, ``blend``.
    """
    w, nm = check_matrix(weights, names)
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
    data = _read_bytes(p, "weights file (.npz)")
    try:
        _check_npz_sizes(io.BytesIO(data), p, n_vertices)  # before np.load allocates what it declares
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            if "weights" not in z.files or "names" not in z.files:
                raise ExportError(f"{p} is an .npz without 'weights' and 'names' arrays; not a weights file")
            w = np.asarray(z["weights"])
            names = z["names"]
    except (zipfile.BadZipFile, EOFError, OSError, zlib.error) as exc:
        raise WeightsFileError(f"{p} is not a readable .npz file ({exc}); it may be truncated") from None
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
    w, nm = check_matrix(weights, names)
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
    data = _read_bytes(p, "weights file (JSON)")
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise WeightsFileError(f"{p} is not valid JSON ({exc}); it may be truncated") from None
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
    w, nm = check_matrix(weights, names)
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
    data = _read_bytes(p, "Maya deformerWeights file")
    try:
        root = fromstring(data, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise ExportError(
            f"{p} declares a DOCTYPE or entities ({type(exc).__name__}); deformerWeights files have none, refusing it"
        ) from None
    except (ParseError, ValueError, LookupError) as exc:  # LookupError: an unknown declared encoding
        raise WeightsFileError(f"{p} is not well-formed XML ({qclip(str(exc), 200)}); it may be truncated") from None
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

