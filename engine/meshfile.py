"""Reading mesh files: the checks of text files (OBJ, ASCII PLY, OFF) before trimesh parses them,
and :func:`read_mesh_file`, which loads any format falloff reads with vertices in file order.

trimesh reads what a file holds and stops where it ends: an ASCII PLY or OFF file cut short
loads as a smaller mesh, an OBJ face index 0 becomes a degenerate face. These checks hold a file
to what it declares: every vertex and face an ASCII PLY or OFF header counts must be there, whole;
every OBJ ``v`` line has three numbers and every ``f`` line three 1-based vertex references
inside the file. They run on the bytes, before anything is allocated from a declared count.
"""

from __future__ import annotations

import io
import json
import os
import re
from pathlib import Path
from typing import Any
from urllib.parse import unquote

import numpy as np
import trimesh

from ._files import check_regular, read_regular
from .errors import EmptyMeshError, MeshFileError, clip

#: The mesh formats falloff reads; the first four are read once into memory and checked.
READABLE = (".obj", ".ply", ".stl", ".off", ".gltf", ".glb")
_SELF_CONTAINED = (".obj", ".ply", ".stl", ".off")
#: Largest mesh file read (bytes).
MAX_FILE_BYTES = 1 << 33

__all__ = ["check_mesh_bytes"]

_NUM = rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:nan|inf|infinity)"
_OBJ_V = re.compile(rb"^v[ \t]", re.M)
_OBJ_V_OK = re.compile(
    rb"^v[ \t]+(?:" + _NUM + rb")[ \t]+(?:" + _NUM + rb")[ \t]+(?:" + _NUM + rb")(?=[ \t\r\n]|\Z)", re.M | re.I
)
_OBJ_F = re.compile(rb"^f[ \t]+([^\r\n]*)", re.M)
_OBJ_F3 = re.compile(rb"^f[ \t]+[^ \t\r\n#]+[ \t]+[^ \t\r\n#]+[ \t]+[^ \t\r\n#]", re.M)  # 3+ refs
_OBJ_TAIL = re.compile(rb"#[^\n]*|/[^ \t\n]*")


def check_mesh_bytes(data: bytes, ext: str, name: str) -> None:
    """Raise :class:`MeshFileError` if a text mesh file is truncated or damaged.

    Parameters
    ----------
    data : bytes
        The whole file.
    ext : str
        Its extension (``".obj"``, ``".ply"``, ``".off"``); others are left to trimesh.
    name : str
        For the messages.
    """
    if ext == ".obj":
        _check_obj(data, name)
    elif ext == ".ply" and data[:5] in (b"ply\n" + data[4:5], b"ply\r\n"):
        _check_ply(data, name)
    elif ext == ".off":
        _check_off(data, name)


def _damaged(message: str) -> MeshFileError:
    name, _, rest = message.partition(": ")
    return MeshFileError(f"{name}: cannot be read as a mesh: {rest}")


def _line_of(data: bytes, pos: int) -> int:
    return data.count(b"\n", 0, pos) + 1


def _check_obj(data: bytes, name: str) -> None:
    n_v = len(_OBJ_V.findall(data))
    good = len(_OBJ_V_OK.findall(data))
    if good != n_v:
        bad = next(m for m in _OBJ_V.finditer(data) if not _OBJ_V_OK.match(data, m.start()))
        end = data.find(b"\n", bad.start())
        text = data[bad.start() : end if end >= 0 else len(data)].decode("utf-8", "replace")
        raise _damaged(
            f"{name}: line {_line_of(data, bad.start())} is a vertex without three numbers "
            f"({clip(text.strip(), 80)!r}); the file is damaged or cut short"
        )
    if _obj_faces_fine(data, n_v):
        return
    seen_v = 0
    last = 0
    for m in _OBJ_F.finditer(data):  # slow, exact: finds the first bad face and says what is wrong
        seen_v += len(_OBJ_V.findall(data, last, m.start()))  # OBJ counts relative indices from here
        last = m.start()
        refs = m.group(1).split(b"#", 1)[0].split()
        if len(refs) < 3:
            raise _damaged(
                f"{name}: line {_line_of(data, m.start())} is a face with {len(refs)} vertices; faces need at "
                "least 3 (the file is damaged or cut short)"
            )
        for r in refs:
            head = r.split(b"/", 1)[0]
            try:
                i = int(head)
            except ValueError:
                tok = clip(head.decode("utf-8", "replace"), 40)
                raise _damaged(
                    f"{name}: line {_line_of(data, m.start())}: face vertex {tok!r} is not an index (damaged)"
                ) from None
            if i == 0:
                raise _damaged(
                    f"{name}: line {_line_of(data, m.start())}: face vertex index 0; OBJ indices start at 1 "
                    "(or count back from -1); the file is damaged or was written 0-based"
                )
            if i > n_v or (i < 0 and -i > seen_v):
                raise _damaged(
                    f"{name}: line {_line_of(data, m.start())}: face vertex {i} but the file has {n_v} vertices"
                    + (f" ({seen_v} before this line)" if i < 0 else "")
                )


def _obj_faces_fine(data: bytes, n_v: int) -> bool:
    """Vectorized check of every face line (the common, valid case); False means "look closer"."""
    lines = _OBJ_F.findall(data)
    if not lines:
        return True
    if len(_OBJ_F3.findall(data)) != len(lines):
        return False
    body = _OBJ_TAIL.sub(b"", b"\n".join(lines))  # drop comments and /vt/vn parts
    try:
        idx = np.array(body.split()).astype(np.int64)
    except (ValueError, OverflowError):
        return False
    return bool(len(idx) == 0 or (idx.min() > 0 and idx.max() <= n_v))


def _data_lines(data: bytes, start: int) -> list[bytes]:
    """The non-empty, non-comment lines from ``start``, comments stripped."""
    out = []
    for line in data[start:].split(b"\n"):
        line = line.split(b"#", 1)[0].strip()
        if line:
            out.append(line)
    return out


def _count(tok: bytes, what: str, name: str) -> int:
    try:
        v = int(tok)
    except ValueError:
        raise _damaged(f"{name}: the header's {what} {clip(tok.decode('latin-1'), 40)!r} is not a count") from None
    if v < 0:
        raise _damaged(f"{name}: the header declares {v} {what}")
    return v


def _check_ply(data: bytes, name: str) -> None:
    end = data.find(b"end_header")
    if end < 0:
        raise _damaged(f"{name}: a PLY file without end_header; the file is damaged or cut short")
    header = data[:end].decode("latin-1").splitlines()
    fmt = None
    elements: list[tuple[str, int, list[list[str]]]] = []
    for line in header:
        t = line.split()
        if not t:
            continue
        if t[0] == "format" and len(t) > 1:
            fmt = t[1]
        elif t[0] == "element" and len(t) == 3:
            elements.append((t[1], _count(t[2].encode(), f"{t[1]} count", name), []))
        elif t[0] == "property" and elements:
            elements[-1][2].append(t[1:])
    if fmt != "ascii":
        return  # binary PLY: trimesh checks the length against the declared counts
    body_start = data.find(b"\n", end)
    lines = _data_lines(data, body_start + 1 if body_start >= 0 else len(data))
    need = sum(c for _, c, _ in elements)
    if len(lines) < need:
        declared = ", ".join(f"{c} {e}" for e, c, _ in elements)
        raise _damaged(
            f"{name}: the header declares {declared} but the file holds {len(lines)} data lines; "
            "it is cut short (re-export or re-download it)"
        )
    k = 0
    for element, count, props in elements:
        scalar = all(p and p[0] != "list" for p in props)
        for j in range(count):
            toks = lines[k + j].split()
            if scalar and len(toks) != len(props):
                raise _damaged(
                    f"{name}: {element} {j} has {len(toks)} values but the header gives it {len(props)}; "
                    "the file is damaged or cut short"
                )
            if not scalar and props and props[0][0] == "list":
                try:
                    n_items = int(toks[0])
                except (ValueError, IndexError):
                    raise _damaged(f"{name}: {element} {j} does not start with its length") from None
                if len(toks) < 1 + n_items:
                    raise _damaged(
                        f"{name}: {element} {j} declares {n_items} entries but holds {len(toks) - 1}; "
                        "the file is damaged or cut short"
                    )
        k += count


def _check_off(data: bytes, name: str) -> None:
    lines = _data_lines(data, 0)
    if not lines:
        return
    head = lines[0].split()
    if not head or not head[0].endswith(b"OFF"):
        return  # trimesh says what is wrong
    counts = head[1:] if len(head) > 1 else (lines[1].split() if len(lines) > 1 else [])
    body = lines[1:] if len(head) > 1 else lines[2:]
    if len(counts) < 2:
        raise _damaged(f"{name}: an OFF file without its vertex and face counts; the file is damaged")
    nv = _count(counts[0], "vertex count", name)
    nf = _count(counts[1], "face count", name)
    if len(body) < nv + nf:
        raise _damaged(
            f"{name}: the header declares {nv} vertices and {nf} faces but the file holds {len(body)} data lines; "
            "it is cut short (re-export or re-download it)"
        )
    for j in range(nv):
        if len(body[j].split()) < 3:
            raise _damaged(f"{name}: vertex {j} has fewer than three coordinates; the file is damaged")
    for j in range(nf):
        toks = body[nv + j].split()
        try:
            k = int(toks[0])
        except (ValueError, IndexError):
            raise _damaged(f"{name}: face {j} does not start with its vertex count") from None
        if len(toks) < 1 + k:
            raise _damaged(
                f"{name}: face {j} declares {k} vertices but lists {len(toks) - 1}; the file is damaged or cut short"
            )


def read_mesh_file(path: str | os.PathLike[str]) -> tuple[np.ndarray, Any]:
    """Read a mesh file (OBJ, PLY, STL, OFF, glTF/GLB) through trimesh, keeping vertex order.

    Parameters
    ----------
    path : path

    Returns
    -------
    vertices : (n, 3) float64
    faces : (m, 3) int64, or () for a point cloud

    Raises
    ------
    MeshFileError
        If the file is missing, of an unknown format, damaged, or holds no triangle geometry
        (:class:`EmptyMeshError` when it has no vertices).
    """
    p = Path(path)
    if not os.path.lexists(p) or os.path.isdir(p):
        what = " (it is a folder)" if os.path.isdir(p) else ""
        raise MeshFileError(f"no mesh file at {clip(str(p))!r}{what}: check the path")
    ext = p.suffix.lower()
    if ext not in READABLE:
        raise MeshFileError(
            f"{clip(p.name)}: unknown mesh format {clip(p.suffix, 40)!r}; falloff reads {', '.join(READABLE)}"
        )
    source: Any = str(p)
    if ext in _SELF_CONTAINED:  # read once, checked, and parsed from memory (no second open)
        data = read_regular(p, "mesh file", MeshFileError, MAX_FILE_BYTES)
        check_mesh_bytes(data, ext, p.name)
        source = io.BytesIO(data)
    else:  # glTF may name other files beside it: trimesh opens them, after these checks
        check_regular(p, "mesh file", MeshFileError)
        if ext == ".gltf":
            _check_gltf_uris(p)
    try:
        # process=False keeps vertices exactly as stored, so painted indices stay valid.
        loaded = trimesh.load(
            source,
            file_type=ext[1:],
            process=False,
            maintain_order=True,
            skip_materials=True,
            **({} if isinstance(source, str) else {"resolver": None}),
        )
    except Exception as exc:  # trimesh raises many kinds of errors on broken files
        raise MeshFileError(f"{p.name}: cannot be read as a mesh ({type(exc).__name__}: {exc})") from None
    if isinstance(loaded, trimesh.Scene):
        try:
            geoms = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)]
            loaded = trimesh.util.concatenate(geoms) if len(geoms) > 1 else geoms[0] if geoms else None
        except Exception as exc:  # a damaged scene graph (bad transforms, buffers)
            raise MeshFileError(f"{p.name}: cannot be read as a mesh ({type(exc).__name__}: {exc})") from None
        if loaded is None:
            raise MeshFileError(f"{p.name}: the file holds no triangle mesh")
    if isinstance(loaded, trimesh.PointCloud):  # vertices only: a point cloud ("space" metric)
        faces: Any = ()
    elif isinstance(loaded, trimesh.Trimesh):
        faces = loaded.faces
    else:
        kind = type(loaded).__name__
        raise MeshFileError(f"{p.name}: holds a {kind}, not a triangle mesh")
    if len(loaded.vertices) == 0:
        raise EmptyMeshError(f"{p.name}: the file has no vertices")
    return np.asarray(loaded.vertices, dtype=np.float64), faces


def _check_gltf_uris(path: Path) -> None:
    """Refuse a .gltf whose buffers or images name a FIFO, a device or a folder (trimesh would block)."""
    try:
        doc = json.loads(read_regular(path, "mesh file", MeshFileError, MAX_FILE_BYTES))
    except (ValueError, RecursionError):
        return  # not JSON: trimesh says what is wrong
    if not isinstance(doc, dict):
        return
    for key in ("buffers", "images"):
        items = doc.get(key)
        for item in items if isinstance(items, list) else ():
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and uri and not uri.startswith("data:"):
                check_regular(path.parent / unquote(uri), f"file named by {path.name}", MeshFileError)
