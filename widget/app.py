"""``FalloffApp``: the weight editor as a page for a class, served by Voila (``falloff app``).

A student opens the page, paints, and takes the result away; nobody writes code. Around the
:class:`~falloff.widget.editor.WeightEditor` it adds:

- **Open a mesh or project**: an upload button for OBJ, PLY, STL, OFF and GLB meshes (and
  ``.falloff`` projects); a file that cannot be read gives a message naming the problem, and
  the editor keeps what it had;
- **Save**: the project to the folder the app was started in (or the project it opened);
- **Download**: the project, the skinned glTF, the weights (npz) and a self-contained HTML page
  (:meth:`falloff.engine.Rig.export_html`), each built on the click and handed to the browser as
  a file download.

``falloff app [MESH | PROJECT]`` (:mod:`falloff.engine.cli`) runs the notebook ``data/app.ipynb``
with Voila; the notebook calls :meth:`FalloffApp.from_environment`, which reads what to open from
the ``FALLOFF_APP_SOURCE`` and ``FALLOFF_APP_SAVE_DIR`` variables the command sets.
"""

from __future__ import annotations

import base64
import html
import os
import re
import tempfile
from pathlib import Path
from typing import Any

import ipywidgets as W
from falloff.engine import FalloffError, Mesh, Rig
from falloff.engine.warmup import warm

from .editor import WeightEditor

__all__ = ["DOWNLOADS", "MESH_SUFFIXES", "FalloffApp", "unique_path"]

#: Mesh files the upload accepts (what :meth:`falloff.engine.Mesh.load` reads).
MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb")
PROJECT_SUFFIX = ".falloff"
#: What the download buttons give: label, suffix, MIME type.
DOWNLOADS = (
    ("Project", PROJECT_SUFFIX, "application/x-sqlite3"),
    ("glTF", ".glb", "model/gltf-binary"),
    ("Weights (npz)", ".npz", "application/octet-stream"),
    ("Web page", ".html", "text/html"),
)
#: A download travels inside the page as a data: URI; beyond this size, Save to disk instead.
MAX_DOWNLOAD_BYTES = 64 * 1024 * 1024

_CSS = """
<style>
.falloff-app .falloff-app-title { font-size: 18px; font-weight: 600; margin: 0 0 2px 0; }
.falloff-app .falloff-app-hint { color: #555; font-size: 13px; }
.falloff-app .falloff-app-message { font-size: 13px; min-height: 1.4em; }
.falloff-app .falloff-app-error { color: #b00020; font-weight: 600; }
</style>
"""


def unique_path(folder: Path, stem: str, suffix: str) -> Path:
    """``folder/stem+suffix``, or ``stem-2``, ``stem-3``... if that file exists already."""
    safe = re.sub(r"[^\w.-]+", "_", stem).strip("._") or "mesh"
    path = folder / f"{safe}{suffix}"
    k = 2
    while path.exists():
        path = folder / f"{safe}-{k}{suffix}"
        k += 1
    return path


def _download_link(name: str, data: bytes, mime: str) -> str:
    """An ``<a download>`` link carrying the file, which clicks itself once when it appears.

    The image that cannot load is the one way an HTML widget runs a line of script; the link stays
    for a second click, or where a browser blocks the automatic one.
    """
    uri = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
    label = html.escape(f"Download {name} ({len(data) / 1e6:.2f} MB)" if len(data) >= 1e5 else f"Download {name}")
    return (
        f"<a class='falloff-download' download=\"{html.escape(name, quote=True)}\" href=\"{uri}\">{label}</a>"
        "<img alt='' src='data:,' style='display:none' "
        "onerror=\"this.onerror=null;this.previousElementSibling.click()\">"
    )


class FalloffApp(W.VBox):
    """The editor with upload, save and download buttons, for a Voila page.

    Parameters
    ----------
    source : path, optional
        A mesh file or a ``.falloff`` project to open; the shipped cow (spot) when None.
    save_dir : path, optional
        Where Save writes a new project (default: the current folder). A project that was opened
        is saved in place.
    width, height : int
        The editor's viewport in pixels.
    """

    def __init__(
        self,
        source: str | os.PathLike[str] | None = None,
        *,
        save_dir: str | os.PathLike[str] | None = None,
        width: int = 720,
        height: int = 540,
    ) -> None:
        self.save_dir = Path(save_dir) if save_dir is not None else Path.cwd()
        self.width, self.height = int(width), int(height)
        self._uploads = tempfile.TemporaryDirectory(prefix="falloff-app-")
        self.editor: WeightEditor | None = None
        self.save_path: Path | None = None

        self.title = W.HTML(
            f"{_CSS}<div class='falloff-app-title'>falloff · paint where a deformation acts</div>"
            "<div class='falloff-app-hint'>Choose <b>Paint</b>, brush a <b>Focal</b> region (full weight) and a "
            "<b>Falloff</b> region around it; the weights fade from one to the other. Open your own mesh, "
            "then save or download what you made.</div>"
        )
        self.upload = W.FileUpload(
            accept=",".join((*MESH_SUFFIXES, PROJECT_SUFFIX)),
            multiple=False,
            description="Open mesh or project",
            icon="folder-open",
            tooltip="OBJ, PLY, STL, OFF or GLB mesh, or a .falloff project",
            layout=W.Layout(width="210px"),
        )
        self.upload.add_class("falloff-upload")
        self.upload.observe(self._on_upload, names="value")
        self.save_button = W.Button(
            description="Save", icon="save", tooltip="Save the project on the computer running the app"
        )
        self.save_button.add_class("falloff-save")
        self.save_button.on_click(lambda _b: self.save())
        self.download_buttons: dict[str, W.Button] = {}
        for label, suffix, _mime in DOWNLOADS:
            b = W.Button(description=label, icon="download", tooltip=f"Download the {label.lower()} ({suffix})")
            b.add_class("falloff-download-" + suffix.strip("."))
            b.on_click(lambda _b, s=suffix: self.download(s))
            self.download_buttons[suffix] = b
        self.message = W.HTML()
        self.message.add_class("falloff-app-message")
        self.link = W.HTML()
        self.link.add_class("falloff-app-link")
        bar = W.HBox(
            [
                self.upload,
                self.save_button,
                W.HTML("<b style='margin:0 4px 0 12px'>Download</b>"),
                *self.download_buttons.values(),
            ],
            layout=W.Layout(flex_flow="row wrap", align_items="center"),
        )
        self.editor_box = W.Box()
        super().__init__(children=[self.title, bar, self.message, self.link, self.editor_box])
        self.add_class("falloff-app")
        warm()  # the numba kernels, from their cache: the first stroke must not wait for a compiler
        try:
            self.load(source)
        except FalloffError as exc:
            shown = html.escape(Path(os.fspath(source)).name)
            self._error(f"Could not open {shown}: {html.escape(str(exc))}. Showing the cow instead.")
            self.load(None, quiet=True)

    # ------------------------------------------------------------------ construction from Voila
    @classmethod
    def from_environment(cls, **kwargs: Any) -> FalloffApp:
        """The app ``falloff app`` asked for: ``FALLOFF_APP_SOURCE`` (empty: spot), ``FALLOFF_APP_SAVE_DIR``."""
        source = os.environ.get("FALLOFF_APP_SOURCE") or None
        save_dir = os.environ.get("FALLOFF_APP_SAVE_DIR") or None
        return cls(source, save_dir=save_dir, **kwargs)

    # ------------------------------------------------------------------ opening
    def load(self, source: str | os.PathLike[str] | None, *, quiet: bool = False, name: str | None = None) -> None:
        """Show ``source`` (mesh file, ``.falloff`` project or None for spot) in a new editor.

        Raises
        ------
        FalloffError
            The file cannot be read; the editor keeps what it showed.
        """
        if source is None:
            rig, save_to = Rig(Mesh.example("spot"), blend="anchor"), unique_path(self.save_dir, "spot", PROJECT_SUFFIX)
        elif Path(os.fspath(source)).suffix.lower() == PROJECT_SUFFIX:
            rig = Rig.open(source)
            # an uploaded project is the browser's copy: saving it goes next to the others, not to a temp dir
            save_to = Path(source) if name is None else unique_path(self.save_dir, Path(name).stem, PROJECT_SUFFIX)
        else:
            rig = Rig(Mesh.load(source), blend="anchor")
            save_to = unique_path(self.save_dir, Path(name or os.fspath(source)).stem, PROJECT_SUFFIX)
        old = self.editor
        self.editor = WeightEditor(rig, width=self.width, height=self.height)
        self.editor_box.children = [self.editor]
        if old is not None:
            old.close()
        self.save_path = save_to
        self.link.value = ""
        if not quiet:
            shown = name or (Path(os.fspath(source)).name if source is not None else "spot, the cow")
            self._say(f"Opened {html.escape(shown)}: {rig.mesh.n_vertices:,} vertices. Save writes "
                      f"{html.escape(str(self.save_path))}.")

    def _on_upload(self, change: dict) -> None:
        files = change["new"]
        if not files:
            return
        f = files[0]
        name = Path(str(f["name"])).name  # the browser's file name, never a path
        suffix = Path(name).suffix.lower()
        try:
            if suffix not in (*MESH_SUFFIXES, PROJECT_SUFFIX):
                formats = ", ".join(s.strip(".").upper() for s in MESH_SUFFIXES)
                self._error(f"{html.escape(name)} is not a mesh falloff reads: choose a {formats} file "
                            "or a .falloff project.")
                return
            # one folder per upload, the file under its own (cleaned) name: the mesh is named after it
            folder = Path(self._uploads.name) / str(len(os.listdir(self._uploads.name)) + 1)
            folder.mkdir()
            path = unique_path(folder, Path(name).stem, suffix)
            path.write_bytes(bytes(f["content"]))
            self._say(f"Opening {html.escape(name)}…")
            self.load(path, name=name)
        except FalloffError as exc:
            self._error(f"Could not open {html.escape(name)}: {html.escape(str(exc))}")
        except Exception as exc:  # noqa: BLE001 - a hostile file must not take the page down
            self._error(f"Could not open {html.escape(name)} ({type(exc).__name__}): {html.escape(str(exc))}")
        finally:
            self.upload.value = ()  # the same file can be chosen again

    # ------------------------------------------------------------------ saving and downloads
    def save(self) -> Path | None:
        """Save the project to :attr:`save_path`; returns it (None if it failed, with a message)."""
        assert self.editor is not None
        try:
            self.editor.wait()
            with self.editor.lock:
                self.editor.rig.save(self.save_path, overwrite=True)
        except (FalloffError, OSError) as exc:
            self._error(f"Could not save {html.escape(str(self.save_path))}: {html.escape(str(exc))}")
            return None
        self._say(f"Saved {html.escape(str(self.save_path))}.")
        return self.save_path

    def file_bytes(self, suffix: str) -> tuple[str, bytes]:
        """The file a download button gives: its name and its bytes (project, .glb, .npz or .html)."""
        assert self.editor is not None
        rig = self.editor.rig
        stem = self.save_path.stem if self.save_path is not None else (rig.mesh.name or "rig")
        with tempfile.TemporaryDirectory(prefix="falloff-download-") as tmp:
            path = unique_path(Path(tmp), stem, suffix)
            name = path.name
            self.editor.wait()
            with self.editor.lock:
                if suffix == PROJECT_SUFFIX:
                    rig.save(path)
                elif suffix == ".glb":
                    rig.export_gltf(path)
                elif suffix == ".npz":
                    rig.export_weights(path, "npz")
                elif suffix == ".html":
                    rig.export_html(path, title=f"{stem} (falloff)")
                else:
                    raise ValueError(f"no download of {suffix!r} files; choose one of the buttons' formats")
            return name, path.read_bytes()

    def download(self, suffix: str) -> None:
        """Build the file of one download button and hand it to the browser."""
        mime = {s: m for _l, s, m in DOWNLOADS}[suffix]
        try:
            name, data = self.file_bytes(suffix)
        except (FalloffError, OSError) as exc:
            self._error(f"Could not make the {suffix} file: {html.escape(str(exc))}")
            return
        if len(data) > MAX_DOWNLOAD_BYTES:
            self._error(f"{name} is {len(data) / 1e6:.0f} MB, too big to hand to the browser; use Save instead.")
            return
        self.link.value = ""  # a new link element, so it clicks itself again
        self.link.value = _download_link(name, data, mime)
        self._say(f"Downloading {html.escape(name)}.")

    # ------------------------------------------------------------------ messages
    def _say(self, text: str) -> None:
        self.message.value = f"<span>{text}</span>"

    def _error(self, text: str) -> None:
        self.message.value = f"<span class='falloff-app-error' role='alert'>{text}</span>"
