"""Writing a run's files: atomic files with the modes an ordinary ``open`` gives, and the
manifest (SHA-256 and size of every file) that seals a folder into a run.

:mod:`ocp.results.runfolder` swaps sealed folders into place; :mod:`ocp.results.folder_reader` reads them back.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Iterator

from ocp.results.folder_reader import FORMAT, TOOL, read_verified

_CHUNK = 1 << 20


def umask() -> int:
    """The process umask (read without changing it where /proc allows)."""
    with contextlib.suppress(OSError, ValueError, StopIteration):
        with open("/proc/self/status", encoding="ascii") as fh:
            return int(next(ln for ln in fh if ln.startswith("Umask:")).split()[1], 8)
    old = os.umask(0o022)
    os.umask(old)
    return old


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    The folder is created.  On error the temporary file is removed and ``path`` is untouched.
    The file gets the mode an ordinary ``open`` would give (0666 less the umask), not
    ``mkstemp``'s 0600.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~umask())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def write_json(path: str | os.PathLike, data) -> Path:
    """Write ``data`` as indented JSON (no NaN/inf) atomically; return the path."""
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)



def digest(path: str | os.PathLike) -> dict:
    """``{"sha256": hex digest, "size": bytes}`` of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    return {"sha256": h.hexdigest(), "size": os.path.getsize(path)}


def manifest(folder: str | os.PathLike, head: str) -> dict[str, dict]:
    """Digest of every regular file under ``folder`` but ``head`` itself, by POSIX relative path
    (symbolic links are not followed and not listed)."""
    folder = Path(folder)
    files = sorted(p for p in folder.rglob("*")
                   if p.is_file() and not p.is_symlink() and p != folder / head)
    return {p.relative_to(folder).as_posix(): digest(p) for p in files}


def seal(folder: str | os.PathLike, head: str, extra: dict | None = None) -> Path:
    """Add the manifest of ``folder``, the tool's name and its folder format (and ``extra``
    entries) to the head record ``head`` (a JSON object): what makes the folder a run."""
    path = Path(folder) / head
    record = json.loads(path.read_text(encoding="utf-8"))
    record.update(extra or {})
    record.update(tool=TOOL, format=FORMAT, manifest=manifest(folder, head))
    return write_json(path, record)


def verify(folder: str | os.PathLike, head: str = "summary.json", exact: bool = True) -> dict:
    """The head record of a result folder, its every listed file checked (see
    :func:`ocp.results.folder_reader.read_verified`, which also gives the checked files to read).

    Raises
    ------
    NoRunError
        If ``head`` is missing (a FileNotFoundError too).
    ManifestError
        If the record, a listed file or the folder's content does not match (named).
    """
    return read_verified(folder, head, exact=exact).record
