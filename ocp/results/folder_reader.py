"""Reading a result folder as a checked trust boundary: only what its manifest lists, as listed.

Result folders travel between people, so nothing in one is trusted because of where it sits.
A folder is a run of this tool when its head record (``summary.json``, ``comparison.json``,
``FAILED.json``, ``sweep.json``) is a JSON object that names the tool and the folder format
(:data:`TOOL`, :data:`FORMAT`) and holds a manifest: every other file of the run by its POSIX
relative name, with its size and SHA-256.  :func:`read_verified` checks all of it before a
caller reads a byte:

- every listed name is relative, inside the folder and plain (no ``..``, no absolute names, no
  backslashes, NUL or control characters), and every listed file is a regular file reached
  without a symbolic link (each component is opened with ``O_NOFOLLOW``);
- each file's size is compared with the manifest before it is read, then its SHA-256; a blank
  or missing hash is refused, not skipped;
- the folder holds nothing the manifest does not list (``exact``), so a planted file is
  refused rather than silently used;
- a caller reads a file only through :class:`Verified`, with a size cap of its own, and the
  file it gets is the one that was checked (same inode, else checked again).

Every refusal is a :class:`ManifestError` whose one-line message names the path and what was
expected; messages never quote a file's content.
"""
from __future__ import annotations  # noqa: F401 (re-exported)

import dataclasses
import io
import json
import os
import re
from pathlib import Path
from typing import BinaryIO, Mapping

from ocp.errors import OcpError  # noqa: F401 (the errors of this module derive from it)
from ocp.results.descriptors import _CHUNK, ManifestError, NoRunError, dir_fd, hash_fd, identity, open_inside

#: What the head record of a run names as its writer, and the folder format it follows.
TOOL = "ocp-nominals"
FORMAT = 1
#: The head records of the tool's folders (a sweep's is read by the sweep itself).
HEADS = ("summary.json", "comparison.json", "FAILED.json")
#: Largest head record read (a collocation summary with a long mesh history is a few MB).
MAX_HEAD_BYTES = 64 * 1024 * 1024
#: Largest size a manifest may declare for one file.
MAX_FILE_BYTES = 1 << 44
_MAX_NAME = 1024
_MAX_DEPTH = 16
_SHA = re.compile(r"^[0-9a-f]{64}$")
#: The temporary names of :func:`ocp.results.runfolder.atomic_path` (``mkstemp``: 8 random characters).
TEMPORARY = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")


def _show(name: str) -> str:
    """A listed name for a message: quoted, control characters escaped, shortened."""
    text = repr(name)
    return text if len(text) <= 80 else text[:77] + "..."


def check_manifest_name(name, where: str) -> tuple[str, ...]:
    """The components of a manifest name, or ManifestError if it could leave the folder.

    Parameters
    ----------
    name : object
        A key of a manifest (expected: a POSIX relative path of plain components).
    where : str
        The head record, for the message.
    """
    if not isinstance(name, str) or not 0 < len(name) <= _MAX_NAME:
        raise ManifestError(f"{where}: expected manifest names of 1 to {_MAX_NAME} characters, got {_show(str(name))}")
    bad = next((c for c in name if c in "\\\0" or ord(c) < 0x20 or ord(c) == 0x7F), None)
    if bad is not None or name.startswith("/"):
        raise ManifestError(f"{where}: manifest name {_show(name)} is not a plain relative path "
                            "(absolute, or holds a backslash, NUL or control character)")
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        raise ManifestError(f"{where}: manifest name {_show(name)} is not valid UTF-8") from None
    parts = tuple(name.split("/"))
    if len(parts) > _MAX_DEPTH or any(p in ("", ".", "..") or len(p.encode()) > 255 for p in parts):
        raise ManifestError(f"{where}: manifest name {_show(name)} does not name a file inside the "
                            "folder (empty, '.' or '..' components, or too deep)")
    return parts


def _check_entry(name: str, entry, where: str) -> dict:
    if not isinstance(entry, Mapping):
        raise ManifestError(f"{where}: manifest entry {_show(name)}: expected an object with sha256 and size")
    sha, size = entry.get("sha256"), entry.get("size")
    if not isinstance(sha, str) or not _SHA.match(sha):
        raise ManifestError(f"{where}: manifest entry {_show(name)}: expected a SHA-256 of 64 hex digits, "
                            "it is blank or missing, so the file cannot be checked")
    if type(size) is not int or not 0 <= size <= MAX_FILE_BYTES:
        raise ManifestError(f"{where}: manifest entry {_show(name)}: expected a size in bytes")
    return {"sha256": sha, "size": size}


def _checked_fd(root_fd: int, name: str, entry: dict, folder: Path, head: str) -> tuple[int, tuple]:
    shown = folder / name
    try:
        fd = open_inside(root_fd, check_manifest_name(name, str(folder / head)), shown)
    except NoRunError:
        raise ManifestError(f"{shown} is listed in the manifest of {head} but missing: the folder "
                            "does not hold one complete run") from None
    try:
        st = os.fstat(fd)
        if st.st_size != entry["size"]:
            raise ManifestError(f"{shown} does not match the manifest of {head} (size {st.st_size} vs "
                                f"{entry['size']} bytes): the folder does not hold one complete run")
        os.set_blocking(fd, True)
        if hash_fd(fd, entry["size"]) != entry["sha256"]:
            raise ManifestError(f"{shown} does not match the manifest of {head} (SHA-256 differs): "
                                "the folder does not hold one complete run")
        os.lseek(fd, 0, os.SEEK_SET)
        return fd, identity(st)
    except BaseException:
        os.close(fd)
        raise


def unlisted(folder: Path, files, head: str) -> str | None:
    """The first entry under ``folder`` that is neither ``head``, a listed file, a folder on the
    way to one, nor a temporary name of the tool, described for a message; None if there is none.

    Symbolic links are never entered and never count as listed.
    """
    files = set(files) | {head}
    dirs = {"/".join(n.split("/")[:k]) for n in files for k in range(1, n.count("/") + 1)}

    def walk(fd: int, prefix: str) -> str | None:
        with os.scandir(fd) as it:
            entries = sorted(it, key=lambda e: e.name)
        for e in entries:
            rel = prefix + e.name
            if e.is_symlink():
                return f"{rel!r} (a symbolic link)"
            if e.is_dir(follow_symlinks=False):
                if rel not in dirs:
                    return f"{rel + '/'!r} (a folder)"
                try:
                    sub = os.open(e.name, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=fd)
                except OSError:
                    return f"{rel + '/'!r} (an unreadable folder)"
                try:
                    found = walk(sub, rel + "/")
                finally:
                    os.close(sub)
                if found:
                    return found
            elif not (e.is_file(follow_symlinks=False) and (rel in files or TEMPORARY.match(e.name))):
                return f"{_show(rel)}" + ("" if e.is_file(follow_symlinks=False) else " (not a regular file)")
        return None

    with dir_fd(folder) as fd:
        try:
            return walk(fd, "")
        except OSError as err:
            raise ManifestError(f"{folder}: cannot list the folder ({err.strerror})") from None


def read_record(folder: Path, head: str, max_bytes: int = MAX_HEAD_BYTES) -> dict:
    """The head record ``folder/head`` as a JSON object of this tool's format, with its manifest
    checked for form (names and entries); no listed file is opened.

    Raises
    ------
    NoRunError
        If ``head`` is missing.
    ManifestError
        If it is not such a record.  An old-format record (no tool or format) says so.
    """
    folder, shown = Path(folder), Path(folder) / head
    with dir_fd(folder) as root:
        fd = open_inside(root, check_manifest_name(head, str(folder)), shown)
    try:
        size = os.fstat(fd).st_size
        if size > max_bytes:
            raise ManifestError(f"{shown}: expected a record of at most {max_bytes} bytes, it has {size}")
        os.set_blocking(fd, True)
        data = b"".join(iter(lambda: os.read(fd, _CHUNK), b""))[:max_bytes + 1]
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise ManifestError(f"{shown}: expected a record of at most {max_bytes} bytes, it is longer")
    try:
        record = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise ManifestError(f"{shown}: expected a UTF-8 JSON record, it is not UTF-8") from None
    except json.JSONDecodeError as err:
        raise ManifestError(f"{shown}: expected a JSON record, it is not JSON (line {err.lineno}, "
                            f"column {err.colno})") from None
    except RecursionError:
        raise ManifestError(f"{shown}: expected a JSON record, it nests too deeply") from None
    if not isinstance(record, dict):
        raise ManifestError(f"{shown}: expected a JSON object")
    if "tool" not in record and "format" not in record:
        raise ManifestError(f"{shown} names no tool and folder format: an old-format or foreign "
                            "folder, which this version does not read or replace; run again into "
                            "another folder (or remove this one yourself)")
    if record.get("tool") != TOOL or type(record.get("format")) is not int:
        raise ManifestError(f"{shown}: expected a record written by {TOOL} (tool and format), "
                            "it names another")
    if record["format"] != FORMAT:
        raise ManifestError(f"{shown}: folder format {record['format']}, this version reads "
                            f"format {FORMAT}; run again into another folder")
    listed = record.get("manifest")
    if not isinstance(listed, dict):
        raise ManifestError(f"{shown} has no manifest of its files, so they cannot be checked")
    checked = {}
    for name, entry in listed.items():
        check_manifest_name(name, str(shown))
        if name == head:
            raise ManifestError(f"{shown}: the manifest lists the record itself")
        checked[name] = _check_entry(name, entry, str(shown))
    record["manifest"] = checked
    return record


@dataclasses.dataclass(frozen=True)
class Verified:
    """A result folder whose head record and every listed file were checked.

    Attributes
    ----------
    folder : Path
    head : str
        The head record's name.
    record : dict
        The head record (its ``manifest`` normalised to ``{name: {"sha256", "size"}}``).
    """

    folder: Path
    head: str
    record: dict
    _ids: Mapping[str, tuple] = dataclasses.field(repr=False)

    @property
    def manifest(self) -> Mapping[str, dict]:
        """The listed files: ``{name: {"sha256": ..., "size": ...}}``."""
        return self.record["manifest"]

    def has(self, name: str) -> bool:
        """Whether the manifest lists ``name``."""
        return name in self.manifest

    def _entry(self, name: str, max_bytes: int | None) -> dict:
        if name not in self.manifest:
            raise ManifestError(f"{self.folder / name}: not listed in the manifest of {self.head}, "
                                "so it is not read")
        entry = self.manifest[name]
        if max_bytes is not None and entry["size"] > max_bytes:
            raise ManifestError(f"{self.folder / name}: expected at most {max_bytes} bytes, the "
                                f"manifest lists {entry['size']}")
        return entry

    def path(self, name: str) -> Path:
        """The path of a listed, checked file (for readers that take a path, e.g. a spec copy)."""
        self._entry(name, None)
        return self.folder / name

    def open(self, name: str, max_bytes: int | None = None) -> BinaryIO:
        """The listed file ``name`` opened for reading (binary), at most ``max_bytes``.

        The file is the one checked (same inode, size and times), else it is checked again.
        """
        entry = self._entry(name, max_bytes)
        with dir_fd(self.folder) as root:
            fd = open_inside(root, check_manifest_name(name, str(self.folder / self.head)), self.folder / name)
        if identity(os.fstat(fd)) != self._ids.get(name):
            os.close(fd)
            with dir_fd(self.folder) as root:
                fd, _ = _checked_fd(root, name, entry, self.folder, self.head)
        try:
            os.set_blocking(fd, True)
            return os.fdopen(fd, "rb")
        except BaseException:
            os.close(fd)
            raise

    def bytes(self, name: str, max_bytes: int) -> bytes:
        """The content of the listed file ``name``, at most ``max_bytes``."""
        with self.open(name, max_bytes) as fh:
            data = fh.read(self.manifest[name]["size"] + 1)
        if len(data) != self.manifest[name]["size"]:
            raise ManifestError(f"{self.folder / name}: changed while it was read")
        return data

    def text(self, name: str, max_bytes: int) -> str:
        """The UTF-8 text of the listed file ``name``, at most ``max_bytes``."""
        try:
            return self.bytes(name, max_bytes).decode("utf-8")
        except UnicodeDecodeError as err:
            raise ManifestError(f"{self.folder / name}: expected UTF-8 text, invalid byte at offset "
                                f"{err.start}") from None

    def stream(self, name: str, max_bytes: int) -> io.BytesIO:
        """:meth:`bytes` as an in-memory file."""
        return io.BytesIO(self.bytes(name, max_bytes))


def read_verified(folder: str | os.PathLike, head: str = "summary.json", exact: bool = True) -> Verified:
    """Check the run in ``folder`` whose head record is ``head``; see the module docstring.

    Parameters
    ----------
    folder : path
        The result folder (itself may be a symbolic link: the user named it).
    head : str
        The head record's name, e.g. ``"summary.json"`` or ``"sweep.json"``.
    exact : bool
        Refuse a folder holding anything its manifest does not list (default).  A folder that
        grows in place between seals (a sweep's journal) passes False.

    Raises
    ------
    NoRunError
        If the folder or its head record is missing (a FileNotFoundError too).
    ManifestError
        If the record, a listed file or the folder's content does not match.
    """
    folder = Path(folder)
    record = read_record(folder, head)
    if exact:
        extra = unlisted(folder, record["manifest"], head)
        if extra:
            raise ManifestError(f"{folder} holds {extra}, which the manifest of {head} does not "
                                "list: refused, a result folder holds its run and nothing else")
    ids = {}
    with dir_fd(folder) as root:
        for name, entry in record["manifest"].items():
            fd, ids[name] = _checked_fd(root, name, entry, folder, head)
            os.close(fd)
    return Verified(folder=folder, head=head, record=record, _ids=ids)
