"""glTF 2.0 skins (``.glb``): the writer and the reader of the weights it holds.

Layout (:func:`write_gltf`): one skinned mesh node and a joint hierarchy
``falloff_root -> one joint per deformer`` (named after it, placed at its control position).
The root joint carries the rest weight (``1 - sum w`` where positive; all of it on vertices no
deformer touches), so an "anchor" rig skins correctly; JOINTS_0 / WEIGHTS_0 hold each vertex's
top 4 influences, renormalized to sum to 1. Arrays and names in: never a Rig."""

from __future__ import annotations

import base64
import binascii
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pygltflib as g

from .._files import atomic_write, check_regular
from ..errors import ExportError, GltfFileError, qclip
from .weightfiles import MAX_READ, check_matrix

if TYPE_CHECKING:
    from ..mesh import Mesh

ROOT_JOINT = "falloff_root"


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


def check_skin(
    mesh: Mesh, weights: Any, names: Sequence[str], pivots: Any = None
) -> tuple[np.ndarray, list[str], np.ndarray]:
    """The one check of what a skinned export (glTF, USD) writes.

    Parameters
    ----------
    mesh : Mesh
        n vertices and at least one face.
    weights : (n, k) array_like
    names : sequence of str
        (k,) unique joint names.
    pivots : (k, 3) array_like, optional
        Finite joint positions (default: the origin).

    Returns
    -------
    weights : (n, k) float64
    names : list of str
    pivots : (k, 3) float64

    Raises
    ------
    ExportError
        Naming what does not fit.
    """
    w, nm = check_matrix(weights, names)
    if w.shape[0] != mesh.n_vertices:
        raise ExportError(f"{w.shape[0]} weight rows but the mesh has {mesh.n_vertices} vertices")
    if mesh.n_faces == 0:
        raise ExportError("the mesh has no faces; a skin needs triangles")
    k = len(nm)
    piv = np.zeros((k, 3)) if pivots is None else np.asarray(pivots, dtype=np.float64)
    if piv.shape != (k, 3):
        raise ExportError(f"joint positions must have shape {(k, 3)}, got {piv.shape}")
    if not np.all(np.isfinite(piv)):
        raise ExportError("joint positions must be finite")
    return w, nm, piv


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
    w, nm, piv = check_skin(mesh, weights, names, pivots)
    if ROOT_JOINT in nm:
        raise ExportError(f"{ROOT_JOINT!r} is the name of the rest joint; rename that deformer")
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    k = len(nm)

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
    file gives :class:`ExportError` (or :class:`GltfFileError` when unreadable), nothing else.
    """
    p = os.fspath(path)
    check_regular(p, "glTF file", GltfFileError)
    if os.path.getsize(p) > MAX_READ:
        raise GltfFileError(f"{p} is {os.path.getsize(p)} bytes, more than falloff reads for a glTF file")
    try:
        gltf = g.GLTF2().load(p)
    except Exception as exc:  # pygltflib raises many kinds
        raise GltfFileError(f"cannot read glTF {p}: {type(exc).__name__}: {qclip(str(exc), 200)}") from None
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
