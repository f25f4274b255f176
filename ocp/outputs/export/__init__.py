"""Nominals where a lab uses them: ROS 2 (docs/ros2.md).

``ocp export DIR --format rosbag2 --out BAG`` writes a rosbag2 of joint states, contact
wrenches and node frames (:mod:`ocp.outputs.export.rosbag2`); ``--format joint-trajectory --out DIR2``
one ``trajectory_msgs/JointTrajectory`` YAML per arm, the body of a ``FollowJointTrajectory``
goal (:mod:`ocp.outputs.export.joint_trajectory`).

The result folder is read only through the checked reader (:mod:`ocp.outputs.export.source`): a failed
run or one without joints is refused.  The export is built beside ``--out`` and swapped in
whole; only an earlier export is ever replaced (:mod:`ocp.outputs.export.target`).
"""
from __future__ import annotations

import os
from pathlib import Path

from ocp.outputs.export.source import ExportError, Source, read_source
from ocp.outputs.export.target import KINDS, check_target, write_export

__all__ = ["FORMATS", "ExportError", "Source", "export", "read_source"]

#: The ``--format`` choices.
FORMATS = KINDS


def export(folder: str | os.PathLike, fmt: str, out: str | os.PathLike, start_ns: int = 0,
           frame_id: str = "world", storage: str = "mcap", command: str | None = None) -> list[Path]:
    """Export the nominal of the result folder ``folder`` as ``fmt`` into ``out``.

    Parameters
    ----------
    folder : path
        A result folder of ``ocp solve`` with joints.
    fmt : {"rosbag2", "joint-trajectory"}
    out : path
        The bag folder or the folder of YAML files: new, empty or an earlier export.
    start_ns : int
        rosbag2 only: the stamp of t = 0 s, nanoseconds since the Unix epoch (0: stamps are the
        nominal's times).
    frame_id : str
        The world frame: parent of the node transforms, ``header.frame_id`` of a trajectory.
    storage : {"mcap", "sqlite3"}
        rosbag2 only: the storage plugin.
    command : str, optional
        What the output's lock records (default: this process's argv).

    Returns
    -------
    list of Path
        The files written: the bag's ``metadata.yaml`` and storage file, or the YAML files.

    Raises
    ------
    ExportError
        A failed run, no joints, a bad format, or an ``out`` that is not an earlier export.
    ocp.results.folder_reader.ManifestError
        A result folder whose files do not match its manifest.
    """
    if fmt not in FORMATS:
        raise ExportError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    check_target(out, folder)
    source = read_source(folder)
    record = {"export": fmt, "source": source.record(), "frame_id": frame_id}
    if fmt == "rosbag2":
        from ocp.outputs.export import rosbag2

        rosbag2._typestore()  # the package is there, before anything is written
        name = Path(os.path.realpath(out)).name
        record.update(storage=storage, rosbag2_version=rosbag2.BAG_VERSION, start_ns=start_ns,
                      topics=rosbag2.topics(source))

        def build(dest: Path) -> list[str]:
            return rosbag2.build(source, dest, name, start_ns, frame_id, storage)
    else:
        from ocp.outputs.export import joint_trajectory

        def build(dest: Path) -> list[str]:
            return joint_trajectory.build(source, dest, frame_id)
    return write_export(out, folder, record, build, command=command)
