"""rig.export_html: the data the page carries, escaping of user text, the shipped figure pages.

The page itself (drawing, hover, pose sliders) is tested in Chromium: tests/browser/test_html_browser.py.
"""

from __future__ import annotations

import base64
import importlib.util
import json
import re
from pathlib import Path

import numpy as np
import pytest
from falloff.engine import Deformer, Mesh, Rig, Warp
from falloff.engine.controls import MatrixControl
from falloff.engine.errors import ExportError
from falloff.engine.io import html as H
from falloff.widget import colors as C

from .geometry import grid

DOCS = Path(__file__).resolve().parents[1] / "docs"


def square(n: int) -> Mesh:
    """The unit square as an n x n vertex grid (tests/geometry.grid) named "grid"."""
    v, f, _, _ = grid(n, n)
    return Mesh(v, f, name="grid")


def strip_rig(n: int = 21, name: str = "lift") -> Rig:
    """FIG. 5C on an n x n grid: focal y >= 0.8, unaffected y <= 0.2, a joint at the top."""
    m = square(n)
    y = m.vertices[:, 1]
    focal, unaffected = y >= 0.8 - 1e-9, y <= 0.2 + 1e-9
    d = Deformer(name, focal=focal, falloff=~focal & ~unaffected, warp=Warp.linear(),
                 control=MatrixControl(pivot=(0.5, 0.9, 0.0)))
    return Rig(m, [d], blend="anchor")


def decode(s: str, dtype: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(s), dtype=np.dtype(dtype).newbyteorder("<"))


def page_json(text: str) -> dict:
    m = re.search(r'<script type="application/json" id="falloff-data">(.*?)</script>', text, re.S)
    assert m, "no data block"
    return json.loads(m.group(1))


def test_data_holds_the_rig_and_the_hand_geometry():
    rig = strip_rig(21)
    data = H.page_data(rig.to_record())
    n = 21 * 21
    assert data["n_vertices"] == n and data["n_faces"] == 2 * 20 * 20
    np.testing.assert_array_equal(decode(data["positions"], "f4").reshape(-1, 3), rig.mesh.vertices.astype(np.float32))
    np.testing.assert_array_equal(decode(data["faces"], "u4").reshape(-1, 3), rig.mesh.faces)
    (d,) = data["deformers"]
    codes = decode(d["regions"], "u1")
    # hand count: rows y = 0.8 .. 1.0 are focal (5 rows of 21), rows y = 0 .. 0.2 unaffected (5 rows)
    assert (codes == H.REGION_CODES["focal"]).sum() == 5 * 21
    assert (codes == H.REGION_CODES["unaffected"]).sum() == 5 * 21
    assert (codes == H.REGION_CODES["falloff"]).sum() == 11 * 21
    # straight parallel boundaries 0.6 apart: W = (y - 0.2) / 0.6 in the falloff region (FIG. 5C)
    y = rig.mesh.vertices[:, 1]
    fall = (y > 0.2 + 1e-9) & (y < 0.8 - 1e-9)
    w = decode(d["weights"], "f4")
    np.testing.assert_allclose(w[fall], (y[fall] - 0.2) / 0.6, atol=1e-6)
    np.testing.assert_allclose(decode(d["d_focal"], "f4")[fall], 0.8 - y[fall], atol=1e-6)
    np.testing.assert_allclose(decode(d["d_falloff"], "f4")[fall], y[fall] - 0.2, atol=1e-6)
    assert np.isnan(decode(d["d_focal"], "f4")[y < 0.2 - 1e-9]).all()  # not measured there
    np.testing.assert_allclose(decode(d["blended"], "f4"), rig.weights()[:, 0], atol=1e-7)
    assert d["joint"]["pivot"] == [0.5, 0.9, 0.0]
    assert d["joint"]["matrix"] == np.eye(4).reshape(-1).tolist()
    assert d["color"] == rig.color("lift") and d["hidden"] is False


def test_inferred_regions_are_marked():
    m = square(11)
    rig = Rig(m, [Deformer("no focal", falloff=m.vertices[:, 1] > 0.25)], blend="anchor")
    codes = decode(H.page_data(rig.to_record())["deformers"][0]["regions"], "u1")
    reg = rig["no focal"].evaluate(rig.mesh).regions
    assert (codes == H.REGION_CODES["focal_inferred"]).sum() == (reg.focal_boundary & reg.falloff).sum() > 0
    assert (codes == H.REGION_CODES["focal"]).sum() == 0


def test_colours_are_the_editors():
    assert H.DISPLAY_COLORS["unaffected"] == C.UNAFFECTED_RGB
    assert H.DISPLAY_COLORS["focal"] == C.FOCAL_RGB
    assert H.DISPLAY_COLORS["falloff"] == C.FALLOFF_RGB
    assert H.DISPLAY_COLORS["focal_inferred"] == C.FOCAL_INFERRED_RGB
    assert H.DISPLAY_COLORS["unaffected_inferred"] == C.UNAFFECTED_INFERRED_RGB
    assert H.DISPLAY_COLORS["light"] == C.LIGHT and H.DISPLAY_COLORS["dark"] == C.DARK


def test_user_text_cannot_break_out_of_the_page(tmp_path):
    evil = "</script><script>alert(1)</script><!--"
    rig = strip_rig(5, name=evil)
    out = tmp_path / "evil.html"
    rig.export_html(out, title="<b>{{DATA}}</b>")
    text = out.read_text(encoding="utf-8")
    assert "<script>alert(1)" not in text
    assert text.count("</script>") == 2  # the data block's and the viewer's own
    assert "<title>&lt;b&gt;{{DATA}}&lt;/b&gt;</title>" in text
    data = page_json(text)
    assert data["deformers"][0]["name"] == evil and data["title"] == "<b>{{DATA}}</b>"


def test_page_is_self_contained(tmp_path, real_mesh):
    out = tmp_path / "spot.html"
    rig = Rig(real_mesh("homer"))
    z = rig.mesh.vertices[:, 1]
    rig.add("top", focal=z > np.quantile(z, 0.9), falloff=(z > np.quantile(z, 0.6)) & (z <= np.quantile(z, 0.9)))
    rig.export_html(out)
    text = out.read_text(encoding="utf-8")
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//)""", text)  # nothing fetched
    assert "<script src" not in text and "<link" not in text
    assert page_json(text)["n_vertices"] == rig.mesh.n_vertices


def test_bad_targets_give_export_errors(tmp_path, monkeypatch):
    rig = strip_rig(5)
    with pytest.raises(ExportError, match="folder"):
        rig.export_html(tmp_path)
    with pytest.raises(ExportError, match="writable|exist"):
        rig.export_html(tmp_path / "missing" / "rig.html")
    monkeypatch.setattr(H, "MAX_VERTICES", 10)
    with pytest.raises(ExportError, match="decimated proxy"):
        rig.export_html(tmp_path / "big.html")


@pytest.mark.parametrize("name", ["fig5c", "fig5e"])
def test_shipped_figure_pages_are_current(name):
    """docs/fig5c.html and fig5e.html hold the weights docs/figures_html.py computes now."""

    spec = importlib.util.spec_from_file_location("figures_html", DOCS / "figures_html.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rig = getattr(mod, f"{name}_rig")()
    data = page_json((DOCS / f"{name}.html").read_text(encoding="utf-8"))
    w = decode(data["deformers"][0]["weights"], "f4")
    np.testing.assert_allclose(w, rig.raw_weights()[:, 0], atol=1e-5, err_msg="stale: run docs/figures_html.py")
    assert data["n_vertices"] == 101 * 101
