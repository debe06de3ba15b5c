"""Project files as rigs: the public names of :mod:`falloff.engine.io.project` plus a Rig on each end.

:mod:`falloff.engine.io.project` reads and writes the SQLite file as a
:class:`~falloff.engine.record.RigRecord` and never imports the Rig; this module sits above both,
so ``store.open_rig`` / ``store.save_rig`` (and ``Rig.open`` / ``Rig.save``) keep working.
"""

from __future__ import annotations

import os

from .io.lock import file_lock
from .io.project import project_info, read_blended, write_record
from .io.schema import FORMAT, MESH_SCHEMA, SCHEMA_VERSION
from .rig import Rig

__all__ = [
    "FORMAT",
    "MESH_SCHEMA",
    "SCHEMA_VERSION",
    "file_lock",
    "open_rig",
    "project_info",
    "read_blended",
    "save_rig",
]


def save_rig(
    rig: Rig,
    path: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    lock_timeout: float = 30.0,
) -> None:
    """Write ``rig`` to an SQLite project file, atomically: ``write_record(rig.to_record(), path, ...)``.

    Parameters and errors are those of :func:`falloff.engine.io.project.write_record`: ``overwrite``
    (replace a file that is not an older-or-equal falloff project, or is read-only) and
    ``lock_timeout`` (seconds to wait for another process saving the same file).

    Raises
    ------
    ProjectFileError
        When the folder is not writable, the target is not ours or read-only, the lock is not
        obtained, or the disk is full (the old file is then untouched).
    """
    write_record(rig.to_record(), path, overwrite=overwrite, lock_timeout=lock_timeout)


def open_rig(path: str | os.PathLike[str]) -> Rig:
    """Read a project file written by :func:`save_rig` (or ``Rig.save``) into a new Rig.

    Returns
    -------
    Rig

    Raises
    ------
    ProjectFileError
        Missing, empty, truncated or damaged file; not SQLite; SQLite but not a falloff project;
        a newer schema; content of the wrong type or size. Never runs code from the file.
    """
    return Rig.open(path)
