"""The one place falloff touches files: atomic writes, file modes, bounded reads of regular files.

Every writer in the engine (project saves, weight exports, bake outputs and manifests, USD) goes
through :func:`atomic_write`, and every reader of a user-named file through :func:`open_regular`
or :func:`read_regular`, so the rules below hold everywhere:

- a write goes to a temporary file ``.NAME.<12 hex>.tmp`` in the target's folder, is fsynced and
  moved over the target with ``os.replace``: a reader sees the old file or the new one, never
  half of one. :func:`temp_files` finds exactly one target's temporaries (``.x.falloff.*.tmp``
  must not also match ``.x.falloff.v2.falloff.*.tmp``, the temporaries of another file);
- a symlink is written through (its final target is replaced, the link stays), as editors do;
- a read-only target (no write permission for its owner) is refused unless ``force=True``; the
  new file gets the old one's permissions, else 0666 less the umask;
- special files (FIFOs, devices, sockets, folders) are refused before anything blocks on them;
- a read never takes more than its stated limit, whatever the file declares.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import functools
import glob
import os
import re
import secrets
import stat
from collections.abc import Callable, Iterator
from importlib import metadata
from typing import BinaryIO

from .errors import FalloffError, clip

__all__ = [
    "atomic_write",
    "file_kind",
    "file_mode",
    "glob_files",
    "package_version",
    "open_regular",
    "read_regular",
    "remove_sidecars",
    "temp_files",
    "write_target",
]



@functools.cache
def package_version() -> str:
    """The installed falloff version (written into project files and bake keys), or "unknown".

    Returns
    -------
    str
    """
    try:
        return metadata.version("falloff")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


# ``.NAME.RANDOM.tmp``: RANDOM has no dot, so NAME is everything before it, and a temporary of
# ``x.falloff.v2.falloff`` never counts as one of ``x.falloff``.
_TEMP = re.compile(r"\.(?P<name>.+)\.[A-Za-z0-9_]+\.tmp\Z")


@functools.lru_cache(maxsize=1)
def _umask() -> int:
    mask = os.umask(0o022)  # reading it means setting it: done once per process
    os.umask(mask)
    return mask


def file_mode(path: str | os.PathLike[str]) -> int:
    """Permissions for a file about to replace ``path``: the old file's, else 0666 less the umask."""
    try:
        return os.stat(path).st_mode & 0o7777
    except OSError:
        return 0o666 & ~_umask()


def file_kind(mode: int) -> str:
    """A word for what a ``st_mode`` describes ("a FIFO", "a folder", ...)."""
    for test, word in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
    ):
        if test(mode):
            return word
    return "not a regular file"


def temp_files(target: str | os.PathLike[str]) -> list[str]:
    """The temporary files :func:`atomic_write` leaves for ``target`` when killed (and only those)."""
    target = os.fspath(target)
    folder, name = os.path.split(os.path.abspath(target))
    try:
        entries = os.listdir(folder)
    except OSError:
        return []
    out = []
    for e in entries:
        m = _TEMP.match(e)
        if m and m.group("name") == name:
            out.append(os.path.join(folder, e))
    return sorted(out)


def write_target(path: str | os.PathLike[str], error: type[FalloffError], *, force: bool = False) -> str:
    """The file a write to ``path`` replaces: through symlinks, refusing special and read-only files.

    Raises
    ------
    error
        When the folder does not exist, the path is a folder, a special file or a symlink loop,
        or the target is read-only and ``force`` is False.
    """
    p = os.fspath(path)
    target = p
    if os.path.islink(p):
        try:
            target = os.path.realpath(p, strict=True)
        except FileNotFoundError:  # a dangling link: create the file it names
            target = os.path.realpath(p)
        except OSError as exc:
            raise error(f"cannot write {clip(p)}: {exc.strerror or exc} (a symlink loop?)") from None
    folder = os.path.dirname(os.path.abspath(target))
    if not os.path.isdir(folder):
        raise error(f"cannot write {clip(p)}: the folder {clip(folder)} does not exist")
    try:
        st = os.stat(target)
    except FileNotFoundError:
        return target
    except OSError as exc:
        raise error(f"cannot write {clip(p)}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"cannot write {clip(p)}: it is {file_kind(st.st_mode)}, not a file")
    if not force and not st.st_mode & stat.S_IWUSR:
        raise error(
            f"cannot write {clip(p)}: the file is read-only (mode {st.st_mode & 0o777:o}); "
            "make it writable, or force the write"
        )
    return target


def _new_temp(target: str, error: type[FalloffError]) -> str:
    folder, name = os.path.split(os.path.abspath(target))
    for _ in range(16):
        tmp = os.path.join(folder, f".{name}.{secrets.token_hex(6)}.tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:
            continue
        except OSError as exc:
            raise error(
                f"cannot write {clip(target)}: {exc.strerror}; check the folder exists and is writable"
            ) from None
        os.close(fd)
        return tmp
    raise error(f"cannot write {clip(target)}: no free temporary name in {clip(folder)}")  # pragma: no cover


def remove_sidecars(target: str, suffixes: tuple[str, ...]) -> None:
    """Delete ``target + suffix`` files (SQLite's ``-wal``, ``-shm``, ``-journal``) if present."""
    for s in suffixes:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(target + s)


def fsync_dir(folder: str) -> None:
    """Make a rename in ``folder`` durable (POSIX; a no-op where folders cannot be opened)."""
    if os.name == "nt":  # pragma: no cover
        return
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(
    path: str | os.PathLike[str],
    data: bytes | Callable[[str], None],
    error: type[FalloffError],
    *,
    force: bool = False,
    sidecars: tuple[str, ...] = (),
) -> str:
    """Write ``data`` to ``path`` atomically; returns the file actually replaced (a link's target).

    Parameters
    ----------
    path : path
        The file to write (a symlink is written through).
    data : bytes or callable
        The content, or ``fill(tmp_path)`` that writes the temporary file itself (SQLite).
    error : FalloffError subclass
        Raised, naming ``path``, for every OS-level failure (full disk, no permission, ...).
    force : bool
        Replace a read-only file.
    sidecars : tuple of str
        Suffixes of files beside the target that belong to its old content (``"-wal"``) and are
        removed just before the new file is moved in.
    """
    p = os.fspath(path)
    target = write_target(p, error, force=force)
    tmp = _new_temp(target, error)
    try:
        if isinstance(data, bytes | bytearray | memoryview):
            with open(tmp, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        else:
            data(tmp)
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
        os.chmod(tmp, file_mode(target))
        remove_sidecars(target, sidecars)
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, FalloffError):
            why = exc.strerror or str(exc)
            if exc.errno in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT):
                why += "; free some disk space and save again (the old file is untouched)"
            raise error(f"cannot write {clip(p)}: {why}") from None
        raise
    fsync_dir(os.path.dirname(os.path.abspath(target)))
    return target


@contextlib.contextmanager
def open_regular(path: str | os.PathLike[str], what: str, error: type[FalloffError]) -> Iterator[BinaryIO]:
    """Open a regular file for reading without ever blocking on a FIFO or a device.

    The file is opened non-blocking and checked with ``fstat`` before any read, so a FIFO, a
    socket or a device fails at once with ``error``.
    """
    p = os.fspath(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(p, flags)
    except FileNotFoundError:
        raise error(f"no such {what}: {clip(p)}") from None
    except IsADirectoryError:
        raise error(f"{clip(p)} is a folder, not a {what}") from None
    except PermissionError:
        raise error(f"cannot read {clip(p)}: permission denied") from None
    except OSError as exc:
        raise error(f"cannot read {clip(p)}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{clip(p)} is {file_kind(st.st_mode)}, not a {what}; pass a regular file")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        f = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with f:
        yield f


def check_regular(path: str | os.PathLike[str], what: str, error: type[FalloffError]) -> None:
    """Raise ``error`` unless ``path`` is a readable regular file (never blocks)."""
    with open_regular(path, what, error):
        pass


def read_regular(path: str | os.PathLike[str], what: str, error: type[FalloffError], limit: int) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (larger files are refused unread)."""
    p = os.fspath(path)
    with open_regular(p, what, error) as f:
        size = os.fstat(f.fileno()).st_size
        if size > limit:
            raise error(f"{clip(p)} is {size} bytes, more than falloff reads for a {what} ({limit}); refusing it")
        try:
            data = f.read(limit + 1)
        except OSError as exc:
            raise error(f"cannot read {clip(p)}: {exc.strerror or exc}") from None
    if len(data) > limit:  # grew while being read
        raise error(f"{clip(p)} is more than {limit} bytes; refusing it")
    return data


def glob_files(pattern: str, *, limit: int = 1_000_000) -> list[str]:
    """Regular files matching a glob (``**`` recurses), sorted, each real file once, never looping.

    Symlinked folders are followed, but under ``**`` each real folder (device, inode) is entered
    once, so a link back up the tree (``d/l -> .``) neither repeats files nor runs on; hits that
    are the same file by another path are kept once (the smallest path seen). At most
    ``limit`` files are returned, counted as distinct real files while walking, so aliases never
    use up the limit while more distinct files exist.
    """
    by_real: dict[str, str] = {}  # real path -> the path kept for it
    if "**" in pattern:
        _walk_glob(pattern, limit, by_real)
    else:
        for h in glob.glob(pattern):
            _keep(h, by_real)
    return sorted(by_real.values())[:limit]


def _keep(path: str, by_real: dict[str, str]) -> None:
    """Record ``path`` if it is a regular file, one path per real file (the smallest name)."""
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return
    except OSError:
        return
    real = os.path.realpath(path)
    if real not in by_real or path < by_real[real]:
        by_real[real] = path


def _visible(name: str, seg: str) -> bool:
    return not name.startswith(".") or seg.startswith(".")  # glob's rule for hidden names


def _walk_glob(pattern: str, limit: int, found: dict[str, str]) -> None:
    parts = pattern.replace(os.sep, "/").split("/") if os.sep != "/" else pattern.split("/")
    i = 0
    while i < len(parts) - 1 and not glob.has_magic(parts[i]):
        i += 1
    root = "/".join(parts[:i])
    if pattern.startswith("/") and not root:
        root = "/"
    visited: set[tuple[int, int, int]] = set()

    def listing(folder: str) -> list[os.DirEntry[str]]:
        try:
            with os.scandir(folder or ".") as it:
                return list(it)
        except OSError:
            return []

    def is_dir(entry: os.DirEntry[str]) -> bool:
        try:
            return entry.is_dir()  # follows symlinks
        except OSError:
            return False

    def walk(folder: str, k: int) -> None:
        if len(found) >= limit or k >= len(parts):
            return
        seg, last = parts[k], k == len(parts) - 1
        if seg == "**":
            try:
                st = os.stat(folder or ".")
            except OSError:
                return
            key = (st.st_dev, st.st_ino, k)
            if key in visited:  # this real folder was already searched from here: a loop
                return
            visited.add(key)
            if last:
                for e in listing(folder):
                    if _visible(e.name, "") and not is_dir(e):
                        _keep(os.path.join(folder, e.name), found)
            else:
                walk(folder, k + 1)
            for e in listing(folder):
                if _visible(e.name, "") and is_dir(e):
                    walk(os.path.join(folder, e.name), k)
            return
        if not glob.has_magic(seg):
            path = os.path.join(folder, seg) if folder else seg
            if last:
                _keep(path, found)
            elif os.path.isdir(path):
                walk(path, k + 1)
            return
        for e in listing(folder):
            if not _visible(e.name, seg) or not fnmatch.fnmatch(e.name, seg):
                continue
            path = os.path.join(folder, e.name) if folder else e.name
            if last:
                _keep(path, found)
            elif is_dir(e):
                walk(path, k + 1)

    walk(root, i)
