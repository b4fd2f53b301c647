"""Files read within a size bound, and written whole or not at all; regular files only.

Every file a command reads (a problem, a result, a targets file) goes through
:func:`read_bytes`, and every file it writes through :func:`atomic_writer`.  Neither
touches anything but a regular file: reading a FIFO would block forever, reading a device
would not end, and renaming over a FIFO, a device node or a symbolic link would replace it
(as root, ``--out /dev/full`` replaced the device).
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import BinaryIO

__all__ = ["NotRegularFileError", "atomic_writer", "check_target", "kind_of", "owner_only", "read_bytes"]

#: What a file that is not a regular one is, by its ``stat`` type.
_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISLNK, "a symbolic link"),
)


class NotRegularFileError(OSError):
    """A path to read or write is not a regular file (a FIFO, a device, a socket, a link)."""


def kind_of(mode: int) -> str:
    """``"a FIFO (named pipe)"``, ``"a folder"``, … for a ``st_mode`` (``"a regular file"``)."""
    for test, name in _KINDS:
        if test(mode):
            return name
    return "a regular file" if stat.S_ISREG(mode) else "not a regular file"


def _size(count: int) -> str:
    """A byte count for messages: ``"12.3 MiB"``, ``"800 KiB"``, ``"17 bytes"``."""
    if count >= 1 << 20:
        return f"{count / (1 << 20):.3g} MiB"
    if count >= 1 << 10:
        return f"{count / (1 << 10):.3g} KiB"
    return f"{count} bytes"


def read_bytes(path: str | os.PathLike[str], limit: int, error: Callable[[str], Exception]) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    The file is checked before it is read: anything but a regular file (a FIFO, which would
    block forever, a device, a folder) and a file larger than ``limit`` are refused without
    reading a byte; it is opened non-blocking, and its type checked again on the open file.

    Args:
        path: the file.
        limit: the largest size accepted (bytes).
        error: makes the exception raised from a one-line reason (``"file not found"``).
    """
    try:
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode):
            raise error(f"is {kind_of(info.st_mode)}, not a regular file; not read")
        if info.st_size > limit:
            raise error(f"is {_size(info.st_size)}; larger than the limit of {_size(limit)}; not read")
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error("file not found") from None
    except OSError as exc:
        raise error(f"cannot read: {exc.strerror}") from None
    with os.fdopen(fd, "rb") as fh:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):  # replaced between the check and the open
            raise error(f"is {kind_of(mode)}, not a regular file; not read")
        try:
            data = fh.read(limit + 1)
        except OSError as exc:
            raise error(f"cannot read: {exc.strerror}") from None
    if len(data) > limit:  # grew since the check
        raise error(f"is larger than the limit of {_size(limit)}; not read")
    return data


def check_target(path: str | os.PathLike[str]) -> None:
    """Refuse to write over anything at ``path`` but a regular file (the link itself, not
    what a symbolic link points to).

    Raises:
        NotRegularFileError: with ``strerror`` saying what is there (``filename`` the path).
    """
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    except OSError:
        return  # the write itself will say why
    if not stat.S_ISREG(mode):
        raise NotRegularFileError(
            errno.EEXIST, f"it is {kind_of(mode)}, not a regular file; not replaced", os.fspath(path)
        )


def owner_only(path: str | os.PathLike[str], *, folder: bool = False) -> bool:
    """Whether ``path`` is this user's own folder (``folder``) or regular file, and no one else
    may write it (neither its group nor others); a file is judged itself, not what a symbolic
    link points to.  The one test of what this user's caches may trust (the URDF validation
    records, the generated kernels and numba's files beside them); off POSIX, that it is there.
    """
    try:
        info = os.stat(path) if folder else os.lstat(path)
    except OSError:
        return False
    if not (stat.S_ISDIR(info.st_mode) if folder else stat.S_ISREG(info.st_mode)):
        return False
    if os.name != "posix":
        return True
    return info.st_uid == os.getuid() and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _temporary_prefix(path: Path) -> str:
    """The name a writer's temporary file of ``path`` begins with: ``.NAME.``; the writer's
    process id follows (``.NAME.PID.RANDOM.tmp``), so that a later write knows a dead one's."""
    return f".{path.name}."


def _remove_stale_temporaries(path: Path) -> None:
    """Remove the temporaries of ``path`` (this user's regular files) whose writer has died.

    A writer killed mid-write (``kill -9``, a power cut) cannot remove its temporary; the next
    write to the same name does.  A temporary of a live process (another writer of the same
    name, or an unrelated process that has since got the same id) is left alone.
    """
    prefix = _temporary_prefix(path)
    try:
        entries = [
            e for e in os.scandir(path.parent) if e.name.startswith(prefix) and e.name.endswith(".tmp")
        ]
    except OSError:
        return
    for entry in entries:
        pid = entry.name[len(prefix) :].partition(".")[0]
        if not pid.isdigit() or int(pid) == os.getpid() or _alive(int(pid)):
            continue
        with suppress(OSError):
            info = entry.stat(follow_symlinks=False)
            if stat.S_ISREG(info.st_mode) and (os.name != "posix" or info.st_uid == os.getuid()):
                os.unlink(entry.path)


def _alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (one of another user's too)."""
    if os.name != "posix":
        return True  # no cheap test: never remove what may be a live writer's
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: it exists, another user's
        return True
    return True


@contextmanager
def atomic_writer(path: str | Path) -> Iterator[BinaryIO]:
    """A binary file that replaces ``path`` only when the ``with`` block ends normally.

    The data goes to a temporary file in the same folder (``.NAME.PID.RANDOM.tmp``), is
    flushed to disk, and is renamed over ``path`` (``os.replace``); on any error the temporary
    file is removed and ``path`` is left as it was.  A temporary that a killed writer left
    (its process is gone) is removed by the next write to ``path``
    (:func:`_remove_stale_temporaries`).  An existing ``path`` that is not a regular file (a
    FIFO, a device node, a socket, a symbolic link) is refused before anything is written
    (:func:`check_target`).

    Raises:
        NotRegularFileError: ``path`` exists and is not a regular file.
    """
    path = Path(path)
    check_target(path)
    folder = path.absolute().parent
    _remove_stale_temporaries(folder / path.name)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f"{_temporary_prefix(path)}{os.getpid()}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        check_target(path)  # made meanwhile
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
