"""Reading the files a spec names (URDF, table CSVs) without trusting the path.

A spec may name any path.  Only regular files are read (no directories, FIFOs, devices or
``/proc`` entries such as ``/proc/self/mem``, whose reads block, never end or crash), with a size
cap, and a file that is not UTF-8 text is refused with the byte offset of the first bad byte.
Every failure is a :class:`~ocp.errors.SpecError` naming the YAML path that gave the file.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path

from ocp.errors import SpecError

#: Largest input file read for a spec (URDF, table CSV), bytes.  A UR5 URDF is ~15 kB, a
#: table of 10⁶ samples of a few columns is ~50 MB.
MAX_INPUT_BYTES = 64 * 1024 * 1024


def read_bytes(path: str | Path, yaml_path: str, what: str, max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``, or SpecError naming ``yaml_path``.

    Parameters
    ----------
    path : str or Path
        The file (already joined with the spec's folder).
    yaml_path : str
        The YAML path of the entry that names the file, e.g. ``contacts[0].arm.urdf``.
    what : str
        What the file is, for the message ("URDF file", "table file").
    max_bytes : int
        Size cap, bytes.
    """
    path = Path(path)
    try:
        # O_NONBLOCK: opening a FIFO without a writer must not hang before fstat can refuse it
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except FileNotFoundError:
        raise SpecError(yaml_path, f"expected an existing {what}, {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise SpecError(yaml_path, f"expected a regular {what}, {str(path)!r} is a directory") from None
    except OSError as err:
        raise SpecError(yaml_path, f"expected a readable {what}, {str(path)!r}: {err.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file (a device, FIFO or socket)"
            raise SpecError(yaml_path, f"expected a regular {what}, {str(path)!r} is {kind}")
        if st.st_size > max_bytes:
            raise SpecError(yaml_path, f"expected a {what} of at most {max_bytes} bytes, {str(path)!r} has {st.st_size}")
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while True:
            # /proc-like files report size 0 and may grow: the cap holds on what is read
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:
                raise SpecError(yaml_path, f"expected a {what} of at most {max_bytes} bytes, {str(path)!r} is longer")
        return b"".join(chunks)
    except OSError as err:
        raise SpecError(yaml_path, f"expected a readable {what}, {str(path)!r}: {err.strerror}") from None
    finally:
        os.close(fd)


def decode(data: bytes, path: str | Path, yaml_path: str, what: str) -> str:
    """``data`` as UTF-8 text, or SpecError naming the file and the first bad byte's offset."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise SpecError(yaml_path, f"expected a UTF-8 {what}, {str(path)!r} has an invalid byte 0x{data[err.start]:02x} "
                                   f"at byte offset {err.start}") from None


def read_text(path: str | Path, yaml_path: str, what: str, max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes`` (see :func:`read_bytes`)."""
    return decode(read_bytes(path, yaml_path, what, max_bytes), path, yaml_path, what)
