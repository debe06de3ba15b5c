"""What a bake is asked for: the formats, the project paths a batch expands to, and one item per
project with its output names (unique within the batch, never an input's)."""

from __future__ import annotations

import glob
import hashlib
import os
import unicodedata
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from .._files import glob_files
from ..errors import FalloffError, clip

BAKE_VERSION = 1
EXTENSIONS = {"gltf": ".glb", "npz": ".npz", "maya": ".xml", "json": ".json", "usd": ".usda"}
FORMATS = tuple(EXTENSIONS)
MANIFEST = ".bake.json"
#: Folder of the manifests inside the output folder: a namespace of their own, so that no output
#: (``a.bake.falloff`` gives ``a.bake.json``) can be another item's manifest.
MANIFESTS = ".falloff-manifests"
STAGING = ".falloff-bake"
DEFAULT_SPLIT_VERTICES = 500_000


@dataclass(frozen=True)
class BakeItem:
    """One project to bake. Plain data (strings), so it travels to any worker as it is.

    Attributes
    ----------
    project : str
        Path of the project file.
    out_dir : str
        Output folder.
    name : str
        Stem of the output files (the project's stem, made unique within a batch).
    formats : tuple of str
        Among :data:`FORMATS`.
    target_mesh : str or None
        Dense mesh file to transfer the regions to, or None to bake on the project's own mesh.
    force : bool
        Bake even if the manifest says the outputs are current.
    """

    project: str
    out_dir: str
    name: str
    formats: tuple[str, ...]
    target_mesh: str | None = None
    force: bool = False

    def to_dict(self) -> dict[str, Any]:
        """This item as plain data (JSON- and Dask-friendly; ``formats`` as a list)."""
        return {**asdict(self), "formats": list(self.formats)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> BakeItem:
        """Rebuild an item from :meth:`to_dict` output."""
        return cls(**{**d, "formats": tuple(d["formats"])})

    def output(self, fmt: str) -> str:
        """Path of the output file for ``fmt``."""
        return os.path.join(self.out_dir, self.name + EXTENSIONS[fmt])

    @property
    def manifest(self) -> str:
        """Path of this item's manifest, ``OUT/.falloff-manifests/NAME.bake.json``."""
        return os.path.join(self.out_dir, MANIFESTS, self.name + MANIFEST)


def parse_formats(formats: str | Iterable[str]) -> tuple[str, ...]:
    """``"gltf,npz,maya"`` or an iterable of names -> validated tuple (order kept, no repeats)."""
    parts = formats.split(",") if isinstance(formats, str) else list(formats)
    out: list[str] = []
    for p in parts:
        f = str(p).strip().lower()
        f = {"glb": "gltf", "xml": "maya", "usda": "usd"}.get(f, f)
        if not f:
            continue
        if f not in EXTENSIONS:
            raise FalloffError(f"unknown bake format {p!r}; use some of {', '.join(FORMATS)}")
        if f not in out:
            out.append(f)
    if not out:
        raise FalloffError(f"no bake format given; use some of {', '.join(FORMATS)}")
    return tuple(out)


def expand_projects(patterns: Iterable[str | os.PathLike[str]]) -> tuple[list[str], list[str]]:
    """Expand paths and globs (``**`` recurses) in order, each project file once.

    A path that exists is taken literally, even if it looks like a glob (``shot[v2].falloff``);
    anything else with ``*``, ``?`` or ``[`` is a glob. Globs follow symlinked folders but never
    enter one real folder twice, so a symlink loop neither repeats a project nor runs on; two
    paths to one file (a link, a repeated pattern) give one item.

    Returns
    -------
    paths : list of str
        Existing files matched by a glob, and every literal path (existing or not, so a missing
        one is reported as a failed item rather than dropped).
    unmatched : list of str
        Glob patterns that matched nothing.
    """
    paths: list[str] = []
    unmatched: list[str] = []
    seen: set[str] = set()
    for pat in patterns:
        s = os.fspath(pat)
        if os.path.lexists(s) or not glob.has_magic(s):
            hits = [s]
        else:
            hits = glob_files(s)
            if not hits:
                unmatched.append(s)
        for h in hits:
            a = os.path.abspath(h)
            real = os.path.realpath(a)
            if real not in seen:
                seen.add(real)
                paths.append(a)
    return paths, unmatched


def _name_key(name: str) -> str:
    """Names that one file system may take for the same file (case, Unicode normal form) share a key."""
    return unicodedata.normalize("NFC", name).casefold()


def plan(
    projects: Sequence[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    formats: str | Iterable[str] = ("gltf", "npz", "maya"),
    *,
    target_mesh: str | os.PathLike[str] | None = None,
    force: bool = False,
) -> list[BakeItem]:
    """Items for already-expanded project paths.

    Output names are the project stems; stems shared by several projects (ignoring case and
    Unicode normal form, as macOS and Windows file systems do) get a short hash of the project's
    full path appended, so no two items write the same files. Manifests live in their own folder
    (:data:`MANIFESTS`), so no output can be another item's manifest.
    ``target_mesh`` may hold ``{stem}``: it is filled in per project
    (``"dense/{stem}.obj"``); otherwise every project transfers to the same mesh.
    """
    fmts = parse_formats(formats)
    out = os.path.abspath(os.fspath(out_dir))
    paths = [os.path.abspath(os.fspath(p)) for p in projects]
    stems = [os.path.splitext(os.path.basename(p))[0] or "project" for p in paths]
    shared = Counter(_name_key(s) for s in stems)
    taken: set[str] = set()
    items = []
    for p, stem in zip(paths, stems, strict=True):
        name = stem
        if shared[_name_key(stem)] > 1:
            name = f"{stem}-{hashlib.sha1(p.encode('utf-8', 'surrogateescape')).hexdigest()[:8]}"
        k = 0
        while _name_key(name) in taken:  # a stem that happens to equal another's hashed name
            k += 1
            name = f"{stem}-{hashlib.sha1(f'{p}|{k}'.encode('utf-8', 'surrogateescape')).hexdigest()[:8]}"
        taken.add(_name_key(name))
        tm = None
        if target_mesh is not None:
            tm = os.fspath(target_mesh)
            if "{stem}" in tm:
                tm = tm.replace("{stem}", stem)
            tm = os.path.abspath(tm)
        items.append(BakeItem(p, out, name, fmts, tm, bool(force)))
    return items


def overwrites_inputs(items: Sequence[BakeItem]) -> dict[int, str]:
    """Items one of whose outputs (or manifest) is a project or target mesh of the batch, and why.

    No output may replace an input: such an item is not baked at all (it fails, saying which).
    """
    inputs: dict[str, str] = {}
    for it in items:
        for path in (it.project, it.target_mesh):
            if path is not None:
                inputs[os.path.realpath(path)] = path
    out = {}
    for i, it in enumerate(items):
        for path in [*(it.output(f) for f in it.formats), it.manifest]:
            hit = inputs.get(os.path.realpath(path))
            if hit is not None:
                out[i] = f"its output {clip(path)} would replace the input {clip(hit)}; bake into another --out folder"
                break
    return out
