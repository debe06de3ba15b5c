"""A painted rig as one self-contained HTML page: open it from disk, no server, kernel or internet.

:func:`write_html` (``Rig.export_html``) gathers what the page shows, from the rig's record
(:class:`~falloff.engine.record.RigRecord`, with weights) and never from the Rig itself — the mesh, each deformer's
regions, D_focal, D_falloff, own and blended weights, colour and joint — and pours it into the
viewer template shipped in ``engine/data/`` (``viewer.html``, ``viewer.css``, ``viewer.js``: a small
WebGL viewer written for falloff, MIT like the rest of the project, no third-party code). The
arrays travel as base64 little-endian typed arrays inside a ``<script type="application/json">``
block; the page decodes them and draws with WebGL, so nothing is fetched.

The page offers the editor's displays (regions, weights, blend with per-deformer colours and the
gradations switch), orbit and zoom with mouse, wheel or keys, a deformer list to show or hide each
one, a hover readout (D_focal, D_falloff, weights) and, for each joint (matrix) control, six
labelled ``<input type=range>`` pose sliders that deform the mesh live by linear blend skinning
with the exported blended weights: ``p' = p + sum_j w_j (M_j p - p)``, as ``Rig.deform`` does.
"""

from __future__ import annotations

import base64
import html
import json
import os
import re
from importlib import resources
from typing import Any

import numpy as np

from .._files import atomic_write
from ..deformer import Deformer
from ..errors import ExportError
from ..model import is_parametric
from ..record import RigRecord

__all__ = ["DISPLAY_COLORS", "MAX_VERTICES", "page_data", "render_html", "write_html"]

#: The editor's display colours (the same values as ``falloff.widget.colors``; a test keeps them equal).
DISPLAY_COLORS: dict[str, tuple[float, float, float]] = {
    "unaffected": (0.80, 0.80, 0.78),
    "focal": (0.86, 0.20, 0.16),
    "falloff": (0.98, 0.72, 0.22),
    "focal_inferred": (0.97, 0.58, 0.52),
    "unaffected_inferred": (0.62, 0.60, 0.52),
    "light": (0.96, 0.96, 0.95),
    "dark": (0.08, 0.08, 0.10),
}

#: Beyond this many vertices the page would weigh hundreds of megabytes and crawl in a browser.
MAX_VERTICES = 1_000_000

#: Region codes of the per-vertex ``regions`` array the page colours.
REGION_CODES = {"unaffected": 0, "falloff": 1, "focal": 2, "focal_inferred": 3, "unaffected_inferred": 4}

_TEMPLATE = ("viewer.html", "viewer.css", "viewer.js")


def _b64(values: Any, dtype: str) -> str:
    """Base64 of a C-contiguous little-endian array (the page reads it as a typed array)."""
    a = np.ascontiguousarray(np.asarray(values).astype(np.dtype(dtype).newbyteorder("<")).reshape(-1))
    return base64.b64encode(a.tobytes()).decode("ascii")


def _region_codes(d: Deformer, mesh: Any) -> np.ndarray:
    """(n,) uint8 region code per vertex, painted and inferred, as the editor's regions display."""
    codes = np.zeros(mesh.n_vertices, dtype=np.uint8)
    codes[d.falloff] = REGION_CODES["falloff"]
    if len(d.falloff):  # the stand-ins the engine inferred for a region that was not painted
        reg = d.evaluate(mesh).regions
        codes[reg.falloff_boundary & reg.falloff] = REGION_CODES["unaffected_inferred"]
        codes[reg.focal_boundary & reg.falloff] = REGION_CODES["focal_inferred"]
    codes[d.focal] = REGION_CODES["focal"]
    return codes


def _joint(control: Any) -> dict | None:
    """The rest pose of a joint (matrix) control, or None for other controls and none."""
    if getattr(control, "kind", None) != "matrix":
        return None
    return {
        "pivot": [float(v) for v in control.position],
        "matrix": [float(v) for v in np.asarray(control.matrix, dtype=np.float64).reshape(-1)],  # row-major
    }


def page_data(record: RigRecord, *, title: str | None = None) -> dict:
    """Everything the page shows, JSON-able (arrays as base64 strings).

    Parameters
    ----------
    record : RigRecord
        The rig to share (``rig.to_record()``): a mesh, each deformer with its colour, flags and
        own weights, and the blended weights.
    title : str, optional
        The page's title; the mesh name by default.

    Returns
    -------
    dict
        ``positions`` (n*3 float32), ``faces`` (m*3 uint32), ``colors`` (the display palette) and
        ``deformers``: per deformer ``name``, ``color``, ``hidden``, ``locked``, ``control`` (kind or
        None), ``joint`` (pivot and row-major 4x4 rest matrix, or None), ``regions`` (n uint8, see
        :data:`REGION_CODES`), ``d_focal``/``d_falloff`` (n float32, NaN where not measured),
        ``weights`` (its own W, n float32) and ``blended`` (its column of ``rig.weights()``).

    Raises
    ------
    ExportError
        A parametric model (the page shows a mesh's regions per vertex), a record without weights,
        or a mesh over :data:`MAX_VERTICES`.
    """
    mesh = record.model
    if is_parametric(mesh):
        raise ExportError(f"the HTML page shows a mesh's regions per vertex, not a {type(mesh).__name__}'s")
    n = mesh.n_vertices
    if n > MAX_VERTICES:
        raise ExportError(
            f"{mesh.name} has {n} vertices; an HTML page is limited to {MAX_VERTICES}: share a decimated proxy "
            "(falloff.engine.transfer moves the regions between meshes)"
        )
    blended = record.blended
    if blended is None or any(r.weights is None for r in record.deformers):
        raise ExportError("the HTML page needs the rig's weights: pass rig.to_record() (weights=True)")
    deformers = []
    for j, r in enumerate(record.deformers):
        d = r.deformer
        ev = d.evaluate(mesh)
        ctl = d.control
        deformers.append(
            {
                "name": d.name,
                "color": r.color,
                "hidden": bool(r.hidden),
                "locked": bool(r.locked),
                "control": getattr(ctl, "kind", None),
                "joint": _joint(ctl),
                "regions": _b64(_region_codes(d, mesh), "u1"),
                "d_focal": _b64(ev.d_focal, "f4"),
                "d_falloff": _b64(ev.d_falloff, "f4"),
                "weights": _b64(r.weights, "f4"),
                "blended": _b64(blended[:, j], "f4"),
            }
        )
    return {
        "format": "falloff-html/1",
        "title": title if title is not None else (mesh.name or "falloff rig"),
        "mesh": mesh.name or "",
        "n_vertices": int(n),
        "n_faces": int(mesh.n_faces),
        "blend": record.blend,
        "scale": float(mesh.scale),
        "positions": _b64(mesh.vertices, "f4"),
        "faces": _b64(mesh.faces, "u4"),
        "colors": {k: list(v) for k, v in DISPLAY_COLORS.items()},
        "region_codes": REGION_CODES,
        "deformers": deformers,
    }


def _template(name: str) -> str:
    return resources.files("falloff.engine").joinpath("data", name).read_text(encoding="utf-8")


def _json_for_script(data: dict) -> str:
    """JSON that cannot end the ``<script>`` element it sits in: every ``<`` written as ``\\u003c``."""
    return json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")


def render_html(record: RigRecord, *, title: str | None = None) -> str:
    """The page of a rig's record as one string (see :func:`page_data` for what it holds)."""
    data = page_data(record, title=title)
    page, css, js = (_template(name) for name in _TEMPLATE)
    if "</script" in js.lower() or "<!--" in js:  # the shipped viewer is written without them
        raise ExportError("the viewer script would end its <script> element; reinstall falloff")
    parts = {
        "{{TITLE}}": html.escape(str(data["title"])),
        "/*{{STYLE}}*/": css,
        "{{DATA}}": _json_for_script(data),
        "/*{{SCRIPT}}*/": js,
    }
    # one pass: text poured in (a title, the data) is never scanned for placeholders again
    return re.sub("|".join(re.escape(k) for k in parts), lambda m: parts[m.group(0)], page)


def write_html(path: str | os.PathLike[str], record: RigRecord, *, title: str | None = None) -> None:
    """Write :func:`render_html` to ``path`` atomically (UTF-8).

    Parameters
    ----------
    path : str or path-like
        Where to write; ``.html`` is the usual extension.
    record : RigRecord
        ``rig.to_record()``, with weights.
    title : str, optional
    """
    if os.path.isdir(os.fspath(path)):
        raise ExportError(f"{os.fspath(path)} is a folder; give a file name such as rig.html")
    atomic_write(path, render_html(record, title=title).encode("utf-8"), ExportError)
