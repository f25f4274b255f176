"""``ocp export``: a result folder's nominal for ROS 2, as a rosbag2 or JointTrajectory YAML files
(docs/ros2.md)."""
from __future__ import annotations

import argparse
import decimal
import re
import time


#: Largest ``--start``: stamps are signed 64-bit nanoseconds (about the year 2262).
MAX_START_S = 9_000_000_000
#: ``--format`` and ``--storage`` choices: those of :mod:`ocp.outputs.export` (tests/outputs/test_export.py checks
#: they agree), repeated so that parsing a command line imports no numerical library.
FORMATS = ("rosbag2", "joint-trajectory")
STORAGES = ("mcap", "sqlite3")
_FRAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*(?:/[A-Za-z0-9_]+)*")


def start_time(text: str) -> int:
    """An argparse ``type=``: ``--start`` as integer nanoseconds since the Unix epoch, from a
    decimal number of seconds (read exactly, at most 9 decimals) or ``now``."""
    if text.strip() == "now":
        return time.time_ns()
    try:
        value = decimal.Decimal(text.strip())
    except decimal.InvalidOperation:
        value = None
    if value is None or not value.is_finite() or not 0 <= value <= MAX_START_S \
            or value != value.quantize(decimal.Decimal("1e-9"), rounding=decimal.ROUND_DOWN):
        raise argparse.ArgumentTypeError(f"expected seconds since the Unix epoch in [0, {MAX_START_S}] "
                                         f"with at most 9 decimals, or 'now', got {text!r}")
    return int(value * 1_000_000_000)


def frame_id(text: str) -> str:
    """An argparse ``type=``: a TF frame id (letters, digits, '_', inner '/'; no leading '/')."""
    if len(text) > 128 or not _FRAME.fullmatch(text):
        raise argparse.ArgumentTypeError("expected a frame id: a letter first, then letters, digits, "
                                         f"'_' or inner '/', at most 128 characters, got {text!r}")
    return text


def export_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``ocp export``."""
    parser.add_argument("dir", help="a result folder written by `ocp solve` (with joints); only read")
    parser.add_argument("--format", required=True, choices=FORMATS,
                        help="rosbag2: joint states, contact wrenches and node frames (TF); "
                        "joint-trajectory: one trajectory_msgs/JointTrajectory YAML per arm (required)")
    parser.add_argument("--out", required=True, metavar="BAG|DIR2",
                        help="the bag folder or the folder of YAML files: a new path, an empty "
                        "folder or an earlier export, replaced whole (required)")
    parser.add_argument("--start", type=start_time, default=0, metavar="SECONDS|now",
                        help="rosbag2: the stamp of t = 0 s, seconds since the Unix epoch; 0 makes "
                        "the stamps the nominal's times")
    parser.add_argument("--frame-id", type=frame_id, default="world",
                        help="the world frame: parent of the TF frames, header.frame_id of a trajectory")
    parser.add_argument("--storage", choices=STORAGES, default=STORAGES[0],
                        help="rosbag2: the storage plugin")


def _export(args) -> int:
    from ocp.outputs.export import export
    from ocp.cli.common import _wrote

    written = export(args.dir, args.format, args.out, start_ns=args.start, frame_id=args.frame_id,
                     storage=args.storage, command=getattr(args, "command_line", None))
    folder = written[0].parent
    # the last line: ``wrote BAG: BAG.mcap, metadata.yaml, summary.json`` (or the YAML files)
    print(_wrote(folder, only=[*(p.name for p in written), "summary.json"]))
    return 0
