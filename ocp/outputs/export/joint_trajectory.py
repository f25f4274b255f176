"""A nominal as one ``trajectory_msgs/msg/JointTrajectory`` per arm, in YAML (docs/ros2.md).

``<arm>.yaml`` is the ``trajectory`` of a ``control_msgs/action/FollowJointTrajectory`` goal,
what a ``joint_trajectory_controller`` executes:

- ``header``: ``stamp`` 0 (start when received) and ``frame_id`` (the world frame given);
- ``joint_names``: the arm's joints, in the nominal's column order;
- ``points``: one per output sample, ``positions``/``velocities``/``accelerations``/``effort``
  the columns ``q``/``dq``/``ddq``/``tau`` (m or rad and their rates; N or N*m), exact doubles
  (YAML floats written as Python's shortest round-trip form), and ``time_from_start``
  ``{sec, nanosec}``: the sample's time ``t`` in integer nanoseconds.

Each file is a plain YAML mapping, block style with the per-point lists in flow style, so
``yaml.safe_load`` (or ``rosidl_runtime_py.set_message_fields``) reads it back as it is.
"""
from __future__ import annotations

from pathlib import Path

import yaml

from ocp.outputs.export.source import Source, split_ns, stamps_ns

_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's emitter where installed


def trajectory(source: Source, arm: str, frame_id: str = "world") -> dict:
    """The JointTrajectory of ``arm`` as plain data (dicts, lists, floats, ints)."""
    cols = {k: source.joints(k, arm).tolist() for k in ("q", "dq", "ddq", "tau")}
    points = []
    for k, ns in enumerate(stamps_ns(source.nominal.t)):
        sec, nanosec = split_ns(ns)
        points.append({"positions": cols["q"][k], "velocities": cols["dq"][k],
                       "accelerations": cols["ddq"][k], "effort": cols["tau"][k],
                       "time_from_start": {"sec": sec, "nanosec": nanosec}})
    return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame_id},
            "joint_names": list(source.arms[arm]), "points": points}


def build(source: Source, folder: Path, frame_id: str = "world") -> list[str]:
    """Write ``<arm>.yaml`` for every arm into the private export ``folder``
    (:func:`ocp.outputs.export.target.write_export`); return the file names, in arm order."""
    names = []
    for arm in source.arms:
        text = yaml.dump(trajectory(source, arm, frame_id), Dumper=_DUMPER, default_flow_style=None,
                         sort_keys=False, width=120)
        (folder / f"{arm}.yaml").write_text(text, encoding="utf-8")
        names.append(f"{arm}.yaml")
    return names
