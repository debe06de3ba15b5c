"""A lock file that makes two processes saving the same project take turns.

``.NAME.lock`` beside the file, held with ``fcntl.flock`` (``msvcrt.locking`` on Windows); one
that waits longer than its timeout gets a clear :class:`~falloff.engine.errors.ProjectFileError`.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator

from ..errors import ProjectFileError

__all__ = ["file_lock"]


@contextlib.contextmanager
def file_lock(path: str, timeout: float) -> Iterator[None]:
    """Hold an exclusive lock on ``.NAME.lock`` beside ``path`` (waits up to ``timeout`` s).

    Raises
    ------
    ProjectFileError
        When the lock file cannot be made or another process holds the lock past ``timeout``.
    """
    folder, name = os.path.split(os.path.abspath(path))
    lock_path = os.path.join(folder, f".{name}.lock")
    try:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ProjectFileError(f"cannot save {path}: cannot create its lock file ({exc.strerror})") from None
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                _lock(fd)
                break
            except (BlockingIOError, PermissionError):
                if time.monotonic() >= deadline:
                    raise ProjectFileError(
                        f"cannot save {path}: another process has been saving it for over {timeout:g} s "
                        f"(lock {lock_path}); try again when it is done"
                    ) from None
                time.sleep(0.005)
        try:
            yield
        finally:
            _unlock(fd)
    finally:
        os.close(fd)


if os.name == "nt":  # pragma: no cover - Windows
    import msvcrt

    def _lock(fd: int) -> None:
        os.lseek(fd, 0, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)

    def _unlock(fd: int) -> None:
        os.lseek(fd, 0, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_UNLCK, 1)

else:
    import fcntl

    def _lock(fd: int) -> None:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)

    def _unlock(fd: int) -> None:
        fcntl.flock(fd, fcntl.LOCK_UN)
