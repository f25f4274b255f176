"""Result folders that hold exactly one complete run, or say that they don't.

A run never writes into its target folder.  It writes into a fresh temporary folder beside
the target (``.<name>.tmp-<hex>``, same file system), lists every file it wrote with its
SHA-256 and size in the folder's head record (``summary.json``, ``comparison.json`` or
``FAILED.json``) and then swaps the whole folder in with one rename (an atomic exchange where
the kernel offers it); the previous folder is moved aside and removed only after the swap.
A killed, failed or interrupted run therefore leaves either the previous run or its own
complete one, never a mix, and readers (:func:`verify`, :func:`ocp.results.folder_reader.read_verified`)
refuse a folder whose files don't match its manifest.

Only a folder of this tool is ever replaced: missing, empty, or a run whose head record names
the tool and its folder format (:data:`~ocp.results.folder_reader.TOOL`, :data:`~ocp.results.folder_reader.FORMAT`)
and which holds exactly the files its manifest lists (and the tool's temporary names).  Anything
else (a folder of other files, a run with a file added, an old-format run) is refused with
:class:`RunFolderError` and left as it is, and replacing a run removes only what its manifest
lists: a file that appears in the folder during the run is kept (the rest of the previous run
is removed around it, and the folder that holds it is left beside the target as
``<name>.kept-<hex>``).

Two runs aimed at one folder are kept apart by an ``fcntl`` lock on ``.<name>.lock`` beside
it; the second is refused with :class:`BusyError`, which names the holder (pid, command,
start time).  Leftover temporary folders of killed runs are removed by the next run.
SIGINT and SIGTERM (see :mod:`ocp.core.interrupts`) are held back while a folder is being swapped,
so a swap is never cut in half.
"""
from __future__ import annotations

import contextlib
import ctypes
import datetime
import errno
import fcntl
import json
import os
import re
import secrets
import shutil
import sys
import time
from pathlib import Path

from ocp.errors import OcpError
from ocp.results.folder_reader import (  # noqa: F401 (re-exported)
    FORMAT,
    HEADS,
    TEMPORARY,
    TOOL,
    ManifestError,
    NoRunError,
    Verified,
    read_record,
    read_verified,
    unlisted,
)
from ocp.results.manifest import atomic_path, digest, manifest, seal, umask, verify, write_json  # noqa: F401 (re-exported)
from ocp.core.interrupts import Interrupted, check_interrupted, held, interrupts  # noqa: F401 (re-exported)

EXIT_BUSY = 3
# The suffix of a Run's private folders beside its target: ``.<name>.tmp-<hex>`` while it is
# written, ``.<name>.old-<hex>`` for the run it replaced (see :meth:`Run._fresh`).
_PRIVATE = r"\.(tmp|old)-[0-9a-f]{8}"
#: Any Run's private folder, whatever its target's name (for a folder of many runs: a sweep's).
PRIVATE = re.compile(rf"^\..+{_PRIVATE}$")
_CHUNK = 1 << 20


class RunFolderError(OcpError):
    """An output folder that cannot be used (an existing file, unwritable, not a run)."""


class BusyError(RunFolderError):
    """Another live run holds the output folder's lock."""


# ------------------------------------------------------------------------------ the swap

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths (Linux renameat2); False where not available."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EPERM):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _run_files(out: Path) -> set[str] | None:
    """The files of the run in ``out`` that a replacement may remove (its manifest and head),
    None if ``out`` is missing or empty; RunFolderError if it is anything but one of our runs."""
    if not out.is_dir() or not any(out.iterdir()):
        return None
    heads = [h for h in HEADS if os.path.lexists(out / h)]
    if not heads:
        raise RunFolderError(f"output folder {str(out)!r} holds files that are not an ocp run (no "
                             f"{', '.join(HEADS)}); nothing was changed: choose a new or empty folder")
    try:
        record = read_record(out, heads[0])
    except ManifestError as err:
        raise RunFolderError(f"output folder {str(out)!r} is not a run this version replaces "
                             f"({err}); nothing was changed") from None
    files = set(record["manifest"]) | {heads[0]}
    extra = unlisted(out, files, heads[0])
    if extra:
        raise RunFolderError(f"output folder {str(out)!r} holds {extra}, which its run's manifest "
                             "does not list; nothing was removed: move it out, or choose another folder")
    return files


def _part_of(out: Path) -> Path | None:
    """The head record of a run in ``out``'s parent that lists files inside ``out``, or None.

    A compare run holds ``book/`` and ``collocation/``, each a run of its own and also files of
    the compare run's manifest: a command that changed one of them would leave the outer
    manifest stale (and its lock file would be a file the outer run does not list).
    """
    parent, prefix = out.parent, out.name + "/"
    for head in HEADS:
        if not os.path.lexists(parent / head):
            continue
        try:
            record = read_record(parent, head)
        except (ManifestError, OSError):
            continue
        if any(name.startswith(prefix) for name in record.get("manifest", {})):
            return parent / head
    return None


def _remove_listed(folder: Path, files: set[str]) -> bool:
    """Remove ``files`` (relative names), the tool's temporary names, then the emptied folders
    and ``folder`` itself; True if all of it went (anything else is kept where it is)."""
    for name in files:
        with contextlib.suppress(OSError):
            os.unlink(folder / name)
    for sub in sorted((p for p in folder.rglob("*") if p.is_dir() and not p.is_symlink()),
                      key=lambda p: -len(p.parts)) + [folder]:
        with contextlib.suppress(OSError):
            for entry in sub.iterdir():
                if TEMPORARY.match(entry.name) and entry.is_file() and not entry.is_symlink():
                    entry.unlink()
        with contextlib.suppress(OSError):
            sub.rmdir()
    return not os.path.lexists(folder)


class Run:
    """A run's private folder, swapped in whole over ``out`` by :meth:`commit`.

    Use as a context manager; leaving the block without :meth:`commit` (an exception, an
    interrupt) removes the private folder and leaves ``out`` exactly as it was.

    Parameters
    ----------
    out : path
        The target folder.  It may be missing, empty or hold an earlier run of this tool with
        exactly the files its manifest lists; anything else (a file, a folder of other files,
        a run with a file added, an old-format run, the current directory) is refused.
    update : bool
        Start from a copy of the files ``out``'s current run lists, each checked against its
        manifest (:func:`~ocp.results.folder_reader.read_verified`), instead of an empty folder: for
        adding files (figures, a simulation) to a run.  Nothing unlisted is carried over.
    command : str, optional
        What the lock records for a second run to report (default: this process's argv).

    Attributes
    ----------
    dir : Path
        The private folder to write into (valid inside the block).

    Raises
    ------
    RunFolderError
        ``out`` unusable; :class:`BusyError` if another run holds it.
    """

    def __init__(self, out: str | os.PathLike, update: bool = False, command: str | None = None):
        # A symlinked target is followed: the run is built beside (and swapped onto) the real
        # folder, on its file system, and the link stays.
        self.out = Path(os.path.realpath(out))
        self.update = update
        self.command = command if command is not None else " ".join(sys.argv)
        self.dir: Path | None = None
        self.committed = False
        self._lock_fd: int | None = None
        self._replaced: set[str] | None = None  # the files of the run in ``out``
        self._stem = f".{self.out.name}"
        self._leftover = re.compile(rf"^{re.escape(self._stem)}{_PRIVATE}$")

    # -- checks and lock
    def _check_target(self) -> None:
        out = self.out
        if not out.name or out.name in (".", ".."):
            raise RunFolderError(f"output folder {str(out)!r}: expected a folder name, got a root")
        if out.exists() and not out.is_dir():
            raise RunFolderError(f"output folder {str(out)!r}: expected a folder, it is an existing file")
        with contextlib.suppress(OSError):
            cwd = Path.cwd().resolve()
            if out.exists() and (cwd == out.resolve() or out.resolve() in cwd.parents):
                raise RunFolderError(f"output folder {str(out)!r} is (or holds) the current "
                                     "directory; choose a folder beside it")
        outer = _part_of(out)
        if outer is not None:
            raise RunFolderError(f"{str(out)!r} is part of the run in {str(out.parent)!r} ({outer.name} lists "
                                 "its files), and changing it would break that run's manifest; nothing was "
                                 f"changed: copy it out first (cp -r {str(out)!r} NEW) or redo the outer run")
        if self.update and not (out.is_dir() and os.path.lexists(out / "summary.json")):
            raise RunFolderError(f"{str(out)!r}: expected a result folder with summary.json")
        self._replaced = _run_files(out)

    def _lock(self) -> None:
        path = self.out.parent / f"{self._stem}.lock"
        try:
            self.out.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as err:
            raise RunFolderError(f"output folder {str(self.out)!r}: cannot write beside it "
                                 f"({err.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            # the holder writes its name right after taking the lock: give it a moment
            for _ in range(50):
                holder = os.pread(fd, 4096, 0).decode("utf-8", "replace")
                if holder:
                    break
                time.sleep(0.02)
            os.close(fd)
            try:
                h = json.loads(holder)
                who = f"pid {h['pid']} ({h['command']}), started {h['started']}"
            except (ValueError, KeyError, TypeError):
                who = "a process that has not yet written its name"
            raise BusyError(f"output folder {str(self.out)!r} is in use by another run: {who}; "
                            "wait for it to end or choose another folder") from None
        info = {"pid": os.getpid(), "command": self.command,
                "started": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        self._lock_fd = fd

    def _unlock(self) -> None:
        if self._lock_fd is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(self._lock_fd, 0)
            os.close(self._lock_fd)
            self._lock_fd = None

    @contextlib.contextmanager
    def locked(self):
        """Hold ``out``'s lock without a private folder: for a folder that grows in place (a
        sweep's journal), which is never swapped.  Raises :class:`BusyError` like a run."""
        self._lock()
        try:
            yield self
        finally:
            self._unlock()

    def _clean_leftovers(self) -> None:
        """Remove the temporary folders of dead runs (we hold the lock: no live run owns one).

        A swap killed between its two renames leaves the previous run aside and no target:
        that folder is put back.  A previous run left aside otherwise loses only what its
        manifest lists.
        """
        for entry in sorted(self.out.parent.iterdir()):
            m = self._leftover.match(entry.name)
            if not m or not entry.is_dir() or entry.is_symlink():
                continue
            if m.group(1) == "old" and not self.out.exists():
                os.rename(entry, self.out)
            elif m.group(1) == "old":
                self._drop_previous(entry, _listed_in(entry))
            else:
                shutil.rmtree(entry, ignore_errors=True)

    def _drop_previous(self, old: Path, files: set[str]) -> None:
        """Remove a previous run moved aside; what it holds beyond ``files`` is kept, visibly."""
        if not _remove_listed(old, files):
            with contextlib.suppress(OSError):
                os.rename(old, self.out.parent / f"{self.out.name}.kept-{secrets.token_hex(4)}")

    def _fresh(self, kind: str) -> Path:
        while True:
            path = self.out.parent / f"{self._stem}.{kind}-{secrets.token_hex(4)}"
            try:
                os.mkdir(path, 0o777)  # the umask applies, as for any folder
                return path
            except FileExistsError:
                continue

    # -- context
    def __enter__(self) -> "Run":
        self._check_target()
        self._lock()
        try:
            self._clean_leftovers()
            checked = read_verified(self.out, "summary.json") if self.update else None
            self.dir = self._fresh("tmp")
            if checked is not None:
                _copy_checked(checked, self.dir)
        except OSError as err:
            self._discard()
            raise RunFolderError(f"output folder {str(self.out)!r}: cannot prepare a run beside it "
                                 f"({err.strerror or err})") from None
        except BaseException:
            self._discard()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self._discard()

    def _discard(self) -> None:
        with held() as late:
            if self.dir is not None:
                shutil.rmtree(self.dir, ignore_errors=True)
                self.dir = None
            self._unlock()
        if late:
            raise Interrupted(late[0], written=self.out if self.committed else None)

    def commit(self, head: str) -> Path:
        """Seal the private folder's manifest into ``head`` and swap it in over ``out``.

        Raises :class:`Interrupted` instead if a signal arrived during the run (see
        :func:`interrupts`); ``out`` is then untouched.  Returns ``out``.
        """
        if self.dir is None:
            raise RuntimeError("Run.commit: not inside the run's block, or committed already")
        seal(self.dir, head)
        with held() as late:
            check_interrupted()
            if self.out.exists():
                if _exchange(self.dir, self.out):
                    old = self.dir          # the exchange put the previous run here
                else:
                    old = self._fresh("old")
                    os.rmdir(old)
                    os.rename(self.out, old)
                    os.rename(self.dir, self.out)
            else:
                os.rename(self.dir, self.out)
                old = None
            self.dir = None
            self.committed = True
            if old is not None:
                self._drop_previous(old, self._replaced or set())
        if late:
            # held back during the swap: the run is complete, and the caller is told so
            raise Interrupted(late[0], written=self.out)
        return self.out


def _listed_in(folder: Path) -> set[str]:
    """The files a run's own head record names (head and manifest); empty if it has none."""
    for head in HEADS:
        with contextlib.suppress(ManifestError, OSError):
            return set(read_record(folder, head)["manifest"]) | {head}
    return set()


def _copy_checked(checked: Verified, dest: Path) -> None:
    """Copy the listed files of a checked run and its head record into ``dest``: the start of
    a run that adds files to it (nothing unlisted is carried over)."""
    for name in checked.manifest:
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        with checked.open(name) as src, open(target, "xb") as dst:
            shutil.copyfileobj(src, dst, _CHUNK)
    write_json(dest / checked.head, checked.record)
