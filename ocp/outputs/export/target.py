"""The ``--out`` of an export: built in a private folder beside it and swapped in whole.

An export is a folder (a rosbag2 is one too: ``metadata.yaml`` and its storage file), written
like a result folder (:class:`ocp.results.runfolder.Run`): into ``.<name>.tmp-<hex>`` beside the target,
then renamed over it, under the target's lock, so a killed or interrupted export leaves the
earlier one or none, never half of one.  Its head record ``summary.json`` says what it is
(``"export": "rosbag2"`` or ``"joint-trajectory"``, the source run) and lists every file with
its SHA-256; ROS tools ignore it.

Only a missing or empty folder or an earlier export of this tool is replaced.  Anything else
(a file, a folder of other files, a result folder of ``ocp solve``, the source folder or a
folder inside it) is refused with :class:`~ocp.outputs.export.source.ExportError` and left as it is.
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Callable, Iterator

from ocp.results.folder_reader import ManifestError, read_record
from ocp.results.runfolder import Run, write_json
from ocp.outputs.export.source import ExportError

#: The head record of an export (one of the tool's head records, so a Run can replace it).
HEAD = "summary.json"
#: What an export's head record names itself, per ``--format``.
KINDS = ("rosbag2", "joint-trajectory")


def check_target(out: str | os.PathLike, source: str | os.PathLike) -> None:
    """Refuse ``out`` unless it is missing, an empty folder or an earlier export of this tool.

    Raises
    ------
    ExportError
        Naming ``out`` and what it is; nothing is changed.
    """
    shown = str(out)
    target, src = Path(os.path.realpath(out)), Path(os.path.realpath(source))
    if target == src or src in target.parents:
        raise ExportError(f"--out {shown!r}: expected a path outside the result folder {str(source)!r}, "
                          "got the folder or a path inside it")
    if not os.path.lexists(target):
        return
    if not target.is_dir():
        raise ExportError(f"--out {shown!r}: expected a new path or an earlier export, got an existing "
                          "file; nothing was changed")
    if not any(target.iterdir()):
        return
    try:
        kind = read_record(target, HEAD).get("export")
    except (ManifestError, OSError):
        kind = None
    if kind not in KINDS:
        raise ExportError(f"--out {shown!r}: expected a new path or an earlier `ocp export`, got a "
                          "folder of other files (or a result folder); nothing was changed")


def write_export(out: str | os.PathLike, source: str | os.PathLike, record: dict,
                 build: Callable[[Path], list[str]], command: str | None = None) -> list[Path]:
    """Make ``out`` the export that ``build`` writes, whole or not at all.

    Parameters
    ----------
    out : path
        The export's folder (see the module docstring for what may already be there).
    source : path
        The result folder exported (never written; ``out`` may not be inside it).
    record : dict
        The head record's content (``export`` kind, source, ...); the manifest is added.
    build : callable
        ``build(folder) -> names``: writes the export's files into the private ``folder`` and
        returns the names of the ones to report, in order.
    command : str, optional
        What the lock records for a second export to the same path to report.

    Returns
    -------
    list of Path
        The reported files, inside ``out`` once it is swapped in.

    Raises
    ------
    ExportError
        ``out`` is not a path an export may replace (checked before and under the lock).
    ocp.results.runfolder.RunFolderError
        ``out`` cannot be written; :class:`~ocp.results.runfolder.BusyError` if another run holds it.
    """
    check_target(out, source)
    with Run(out, command=command) as run:
        check_target(out, source)  # again, under the lock
        names = build(run.dir)
        write_json(run.dir / HEAD, {**record, "files": list(names)})
        written = run.commit(HEAD)
    return [written / name for name in names]


@contextlib.contextmanager
def staging(folder: Path, name: str) -> Iterator[Path]:
    """A fresh path ``folder/<hidden>/name`` for a writer that creates its own folder (and
    names its files after it); on success its files are moved up into ``folder``."""
    holder = folder / ".staging"
    holder.mkdir()
    inner = holder / name
    yield inner
    for entry in sorted(inner.iterdir()):
        os.rename(entry, folder / entry.name)
    inner.rmdir()
    holder.rmdir()
