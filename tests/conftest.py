"""Fixtures shared by the test files.

- ``watchdog``: a hang anywhere (even inside compiled code) ends the run with a traceback instead
  of stalling CI. Use it with ``pytestmark = pytest.mark.usefixtures("watchdog")``; the limit is
  300 s per test unless the test (or its module) is marked ``@pytest.mark.watchdog(seconds)``.
- ``fig5c_strip``: the patent's FIG. 5C strip as ``(mesh, row)``.
- ``raises``: ``pytest.raises`` for a :class:`~falloff.engine.errors.FalloffError` subclass whose
  message contains every given word (case-insensitive): the error names its fix.
- ``sheet_rig``: :func:`tests.rigs.sheet_rig`, built once per test module (the export tests).
- ``real_mesh``: ``real_mesh("homer")`` is ``data/meshes/homer.obj``, loaded once per run.
- ``editor``: a :class:`~falloff.widget.WeightEditor` on a flat square, to drive with
  ``tests/mouse.py``.
"""

from __future__ import annotations

import faulthandler
import functools
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import pytest
from falloff.engine import Deformer, FalloffError, Mesh, Rig
from falloff.widget import WeightEditor

from .geometry import MESHES, grid, strip
from .rigs import sheet_rig as _sheet_rig

WATCHDOG_SECONDS = 300.0


@pytest.fixture
def watchdog(request: pytest.FixtureRequest) -> Iterator[None]:
    """Dump every thread's traceback and exit if the test runs past its limit."""
    marker = request.node.get_closest_marker("watchdog")
    seconds = float(marker.args[0]) if marker is not None and marker.args else WATCHDOG_SECONDS
    faulthandler.dump_traceback_later(seconds, exit=True)
    yield
    faulthandler.cancel_dump_traceback_later()


@contextmanager
def _raises(exc: type[FalloffError], *words: str) -> Iterator[pytest.ExceptionInfo]:
    assert issubclass(exc, FalloffError), f"{exc.__name__} is not a FalloffError"
    with pytest.raises(exc) as info:
        yield info
    msg = str(info.value).lower()
    missing = [w for w in words if w.lower() not in msg]
    assert not missing, f"{missing} not in {msg!r}"


@pytest.fixture
def raises() -> Callable[..., object]:
    """``with raises(RegionError, "focal", "paint"):`` (see the module docstring)."""
    return _raises


@pytest.fixture(scope="module")
def fig5c_strip():
    """The patent's FIG. 5C strip: 61 rows of 3 vertices, ``y = row / 60``; returns ``(mesh, row)``."""
    V, F, _col, row = strip()
    return Mesh(V, F), row


@pytest.fixture(scope="module")
def sheet_rig() -> Rig:
    """Three overlapping deformers on an 11 x 6 sheet, anchor blend (see :func:`tests.rigs.sheet_rig`)."""
    return _sheet_rig()


@functools.cache
def _real_mesh(name: str) -> Mesh:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ogre's zero-area faces: tests that check it load it themselves
        return Mesh.load(MESHES / f"{name}.obj")


@pytest.fixture(scope="session")
def real_mesh() -> Callable[[str], Mesh]:
    """``real_mesh(name)``: the repository's ``data/meshes/NAME.obj``, loaded once per run and shared
    (a Mesh is not changed by weighing, rigging or exporting it; a test that edits one builds its own)."""
    return _real_mesh


@pytest.fixture
def editor() -> Iterator[WeightEditor]:
    """A 400 x 400 :class:`WeightEditor` on a flat 2 x 2 square (21 x 21 vertices, centred on the
    origin, z = 0) with one empty deformer ``"d"``; closed after the test."""
    v, f, _, _ = grid(21, 21, 2.0, 2.0)
    ed = WeightEditor(Rig(Mesh(v - [1.0, 1.0, 0.0], f), [Deformer("d")]), width=400, height=400)
    ed.wait()
    yield ed
    ed.close()
