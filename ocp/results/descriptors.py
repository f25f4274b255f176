"""Files under a folder opened by descriptor, no symbolic link followed: the primitives of
:mod:`ocp.results.folder_reader` (the trust boundary of result folders) and its errors."""
from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import stat
from pathlib import Path

from ocp.errors import OcpError

_CHUNK = 1 << 20


class ManifestError(OcpError, ValueError):
    """A result folder that is not one complete run of this tool, as its manifest describes it."""


class NoRunError(ManifestError, FileNotFoundError):
    """A folder without the head record asked for (nothing of a run to read)."""



@contextlib.contextmanager
def dir_fd(folder: Path):
    """A read-only descriptor of the folder itself, closed on exit (NoRunError when it is missing)."""
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except FileNotFoundError:
        raise NoRunError(f"{folder}: no such folder") from None
    except NotADirectoryError:
        raise ManifestError(f"{folder}: expected a result folder, it is a file") from None
    except OSError as err:
        raise ManifestError(f"{folder}: cannot read the folder ({err.strerror})") from None
    try:
        yield fd
    finally:
        os.close(fd)


def open_inside(root_fd: int, parts: tuple[str, ...], shown: Path) -> int:
    """A read-only descriptor of the regular file ``parts`` under ``root_fd``, no link followed.

    Raises
    ------
    NoRunError
        If the file (or a folder on its way) is missing.
    ManifestError
        If a component is a symbolic link or the file is not a regular file.
    """
    fds = [root_fd]
    try:
        for part in parts[:-1]:
            try:
                fds.append(os.open(part, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC,
                                   dir_fd=fds[-1]))
            except FileNotFoundError:
                raise NoRunError(f"{shown}: missing") from None
            except OSError as err:
                if err.errno in (errno.ELOOP, errno.ENOTDIR):
                    raise ManifestError(f"{shown}: expected a regular file inside the folder, a "
                                        "folder on its way is a symbolic link or a file") from None
                raise ManifestError(f"{shown}: cannot be read ({err.strerror})") from None
        try:
            st = os.stat(parts[-1], dir_fd=fds[-1], follow_symlinks=False)
        except FileNotFoundError:
            raise NoRunError(f"{shown}: missing") from None
        except OSError as err:
            raise ManifestError(f"{shown}: cannot be read ({err.strerror})") from None
        if stat.S_ISLNK(st.st_mode):
            raise ManifestError(f"{shown}: expected a regular file, it is a symbolic link (not followed)")
        if not stat.S_ISREG(st.st_mode):
            raise ManifestError(f"{shown}: expected a regular file, it is a folder, device, FIFO or socket")
        flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0)
        try:
            fd = os.open(parts[-1], flags, dir_fd=fds[-1])
        except OSError as err:
            raise ManifestError(f"{shown}: cannot be read ({err.strerror})") from None
        st2 = os.fstat(fd)
        if not stat.S_ISREG(st2.st_mode) or (st2.st_dev, st2.st_ino) != (st.st_dev, st.st_ino):
            os.close(fd)
            raise ManifestError(f"{shown}: changed while it was opened; expected a regular file")
        return fd
    finally:
        for fd in fds[1:]:
            os.close(fd)


def identity(st: os.stat_result) -> tuple:
    """What changes when a file is replaced or rewritten: device, inode, size and time stamps."""
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def hash_fd(fd: int, size: int) -> str | None:
    """SHA-256 of the first ``size`` bytes, None if the file is shorter or longer."""
    h, left = hashlib.sha256(), size
    while left > 0:
        chunk = os.read(fd, min(_CHUNK, left))
        if not chunk:
            return None
        h.update(chunk)
        left -= len(chunk)
    return h.hexdigest() if not os.read(fd, 1) else None
