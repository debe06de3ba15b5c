"""The notebooks' pictures travel inside them, so Voila can render every notebook.

Voila serves only the notebook's own folder: an image linked as ``../docs/editor.png`` got a 404
and the quickstart's page never finished loading (4-5 minutes, then nothing). Pictures in markdown
cells must be attachments (or web addresses); the quickstart's screenshot is docs/editor.png.
"""

from __future__ import annotations

import base64
import re
from pathlib import Path

import nbformat
import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
IMAGE = re.compile(r"!\[[^\]]*\]\(\s*<?([^)\s>]+)|<img[^>]*\bsrc\s*=\s*[\"']([^\"']+)", re.I)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_markdown_images_are_attachments(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type != "markdown":
            continue
        for m in IMAGE.finditer(cell.source):
            ref = m.group(1) or m.group(2)
            if ref.startswith(("http://", "https://", "data:")):
                continue
            assert ref.startswith("attachment:"), f"{path.name}: {ref} is a file link Voila cannot serve"
            name = ref.removeprefix("attachment:")
            data = cell.get("attachments", {}).get(name, {})
            assert data, f"{path.name}: attachment {name} is missing"
            mime, payload = next(iter(data.items()))
            raw = base64.b64decode(payload)
            assert mime == "image/png" and raw.startswith(b"\x89PNG\r\n\x1a\n")


def test_quickstart_carries_the_editor_screenshot():
    nb = nbformat.read(NOTEBOOKS[0], as_version=4)
    shots = [c for c in nb.cells if "attachment:editor.png" in c.get("source", "")]
    assert len(shots) == 1
    png = Path(__file__).resolve().parents[1] / "docs" / "editor.png"
    assert base64.b64decode(shots[0]["attachments"]["editor.png"]["image/png"]) == png.read_bytes()
