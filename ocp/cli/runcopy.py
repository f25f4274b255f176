"""A self-contained run: the spec and every file it names, copied into the result folder.

A result folder that only names its spec by an absolute path breaks when the spec moves or
travels without it.  :func:`copy_spec` copies the spec file and the files it names (arm URDFs,
table CSVs, :func:`ocp.spec.referenced.referenced_files`) into ``spec/`` of the run, keeping their
layout relative to each other so that the copy loads with the same meaning; the copies are
ordinary files of the run, listed in its manifest like any other.  The copy is checked by
loading it: when it does not reproduce the spec's hash (the spec was changed after loading,
e.g. by ``--solver-option``), the validated spec itself is written instead of the file.

An arm given by robot name (``arm.robot``, docs/robots.md) names no file: its URDF and meshes
(a whole robot-description package, far larger than any spec) are not copied; the copy records the
package's name and installed version instead (``"packages"``), so that the run says what it
needs to load again with the same meaning.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from ocp.errors import SpecError
from ocp.core.input_files import read_bytes
from ocp.spec.referenced import referenced_files, robot_names
from ocp.core.yamlio import MAX_SPEC_BYTES

#: The run's folder of spec copies.
SPEC_DIR = "spec"


def _lexical(path: str | os.PathLike) -> str:
    return os.path.normpath(os.path.abspath(path))


def copy_spec(spec, folder: str | os.PathLike) -> dict | None:
    """Copy ``spec``'s file and the files it names into ``folder/spec/``.

    Parameters
    ----------
    spec : Spec
        A spec loaded from a file (one parsed from a dict in memory has none: nothing is
        copied).
    folder : path
        The run's private folder.

    Returns
    -------
    dict or None
        ``{"name", "hash", "file", "source"}``: the spec's name and hash, the copy's name inside
        the run (POSIX, relative) and the original file's absolute path; plus ``"external"``,
        the absolute file names the spec gives, which stay outside the run, and, when an arm is
        given by robot name, ``"packages"``: ``{distribution: version}`` of the robot set.  None
        without a file.

    Raises
    ------
    SpecError
        A named file cannot be read (named by its YAML path).
    """
    from ocp.spec import load

    source = getattr(spec, "_source", "")
    if not source:
        return None
    src, base = _lexical(source), _lexical(spec.base_dir)
    named, external = [], []
    for yaml_path, name in referenced_files(spec):
        if os.path.isabs(name):
            external.append(name)
        else:
            named.append((yaml_path, _lexical(os.path.join(base, name))))
    root = os.path.commonpath([os.path.dirname(src), *(os.path.dirname(p) for _, p in named)])
    dest = Path(folder) / SPEC_DIR

    def put(path: str, data: bytes) -> str:
        rel = Path(os.path.relpath(path, root)).as_posix()
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
        return f"{SPEC_DIR}/{rel}"

    for yaml_path, path in named:
        put(path, read_bytes(path, yaml_path, "file named by the spec"))
    copy = put(src, read_bytes(source, "<file>", "spec file", MAX_SPEC_BYTES))
    if load(Path(folder) / copy).hash != spec.hash:
        dump = json.dumps(spec.model_dump(mode="json", warnings=False), indent=1) + "\n"
        put(src, dump.encode("utf-8"))
        if load(Path(folder) / copy).hash != spec.hash:
            raise SpecError("<file>", f"{source}: its copy in the run does not reproduce the spec's hash")
    out = {"name": spec.name, "hash": spec.hash, "file": copy, "source": src, "external": external}
    packages = _robot_packages(spec)
    if packages:
        out["packages"] = packages
    return out


def _robot_packages(spec) -> dict[str, str]:
    """``{distribution: version}`` of the packages the spec's arms by robot name come from."""
    names = robot_names(spec)
    if not names:
        return {}
    from ocp.arms.robots import resolve

    out = {}
    for yaml_path, robot in names:
        files = resolve(robot, yaml_path)
        out[files.package] = files.version
    return out
