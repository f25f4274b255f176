"""The robot set: arms by name from the ``example-robot-data`` package, and every arm's URDF.

A contact's arm is either ``urdf: <file>`` (a path relative to the spec's folder) or
``robot: <name>``, one of :data:`ROBOTS`, whose URDF and meshes come from the optional
``example-robot-data`` package (``pip install 'ocp-nominals[robots]'``; docs/robots.md).
:func:`arm_urdf` is the one place that turns an arm spec into its URDF (file, YAML path, the
joints locked); everything that reads an arm's URDF goes through it, and :meth:`ArmUrdf.text`
gives the URDF text the arm model is built from.

The package ships its files under ``cmeel.prefix/share/example-robot-data/robots/`` of its
installation; the folder is found from the distribution's own file list
(:mod:`importlib.metadata`), not from a fixed path.  Gripper joints of a robot of the set are
*locked* (turned into fixed joints at 0, their links' inertia kept): a nominal carries the
object with a closed hand, and its joints are the arm's.  The visual geometry for drawing an
arm is :func:`visuals`, with ``package://`` URIs resolved by :func:`resolve_uri`.
"""
from __future__ import annotations

import difflib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ocp.errors import SpecError

__all__ = ["ROBOTS", "UNSUPPORTED", "PACKAGE", "INSTALL_HINT", "Robot", "RobotFiles", "ArmUrdf",
           "resolve", "arm_urdf", "package_version", "lock_joints"]

#: The distribution that ships the robot set, and the folder of its share/ holding the robots.
PACKAGE = "example-robot-data"
_ROBOTS_DIR = "share/example-robot-data/robots"
INSTALL_HINT = "pip install 'ocp-nominals[robots]'"


@dataclass(frozen=True)
class Robot:
    """One fixed-base arm of the set.

    Attributes
    ----------
    folder, file : str
        The URDF, relative to the package's ``robots/`` folder (``<folder>/<file>``).
    frames : tuple of str
        Tool frames worth naming in ``arm.frame`` (the flange first); any frame of the URDF works.
    locked : tuple of str
        Gripper joints fixed at 0 (their links' masses stay on the arm).
    """

    folder: str
    file: str
    frames: tuple[str, ...]
    locked: tuple[str, ...] = ()


#: The fixed-base arms of example-robot-data 6.0.0 that the bridge takes (revolute joints only).
#: The UR arms are the package's joint-limited variants (every joint +-pi, as models/urdf/ur5.urdf).
ROBOTS: dict[str, Robot] = {
    "panda": Robot("panda_description", "urdf/panda.urdf", ("panda_link8", "panda_hand", "panda_hand_tcp"),
                   ("panda_finger_joint1", "panda_finger_joint2")),
    "ur3": Robot("ur_description", "urdf/ur3_joint_limited_robot.urdf", ("tool0", "ee_link")),
    "ur5": Robot("ur_description", "urdf/ur5_joint_limited_robot.urdf", ("tool0", "ee_link")),
    "ur10": Robot("ur_description", "urdf/ur10_joint_limited_robot.urdf", ("tool0", "ee_link")),
    "xarm7": Robot("xarm_description", "urdf/xarm7.urdf", ("link_eef",)),
    "z1": Robot("z1_description", "urdf/z1.urdf", ("link06", "gripperMover"), ("jointGripper",)),
    "so100": Robot("so_arm_description", "urdf/so100.urdf", ("jaw",), ("gripper",)),
    "so101": Robot("so_arm_description", "urdf/so101.urdf", ("gripper_frame_link",), ("gripper",)),
}

#: Arms of the package left out, and why (named in the error when a spec asks for one).
UNSUPPORTED: dict[str, str] = {
    "kinova": "its URDF (kinova_description/robots/kinova.urdf, a Jaco j2s6s200) has continuous joints, "
              "whose configuration is (cos, sin) (nq != nv); the bridge takes revolute and prismatic joints only",
}


@dataclass(frozen=True)
class RobotFiles:
    """Where a robot of the set lives in the installed package.

    Attributes
    ----------
    name : str
        The robot's name in :data:`ROBOTS`.
    urdf : Path
        Absolute path of its URDF file.
    share : Path
        The package's ``share/`` folder: ``package://<pkg>/<rest>`` is ``share/<pkg>/<rest>``.
    package, version : str
        The distribution and its installed version (what a run records instead of copying).
    frames, locked : tuple of str
        As :class:`Robot`.
    """

    name: str
    urdf: Path
    share: Path
    package: str
    version: str
    frames: tuple[str, ...]
    locked: tuple[str, ...]


def _distribution():
    from importlib import metadata

    try:
        return metadata.distribution(PACKAGE)
    except metadata.PackageNotFoundError:
        return None


def package_version() -> str | None:
    """The installed version of ``example-robot-data``, or None without it."""
    dist = _distribution()
    return None if dist is None else dist.version


def _robots_folder(dist) -> Path | None:
    """The package's ``robots/`` folder, from the distribution's file list (``RECORD``)."""
    for f in dist.files or ():
        s = f.as_posix()
        k = s.find(_ROBOTS_DIR + "/")
        if k >= 0:
            return Path(dist.locate_file(s[:k + len(_ROBOTS_DIR)])).resolve()
    return None


def _unknown(robot: str) -> str:
    near = difflib.get_close_matches(robot, [*ROBOTS, *UNSUPPORTED], n=1, cutoff=0.6)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    return f"expected one of {', '.join(ROBOTS)}, got {robot!r}{hint}"


def resolve(robot: str, yaml_path: str = "robot") -> RobotFiles:
    """The files of the robot ``robot`` of the set.

    Parameters
    ----------
    robot : str
        A name of :data:`ROBOTS`.
    yaml_path : str, optional
        The YAML path that gave the name, for errors (e.g. ``contacts[0].arm.robot``).

    Raises
    ------
    SpecError
        An unknown name (with the nearest known one and the list), an arm of the package that
        is not supported (and why), the package not installed (and how to install it), or a
        package without the robot's URDF.
    """
    if robot in UNSUPPORTED:
        raise SpecError(yaml_path, f"robot {robot!r} is not supported: {UNSUPPORTED[robot]}; expected one of "
                                   f"{', '.join(ROBOTS)}")
    entry = ROBOTS.get(robot)
    if entry is None:
        raise SpecError(yaml_path, _unknown(str(robot)))
    dist = _distribution()
    if dist is None:
        raise SpecError(yaml_path, f"robot {robot!r} comes from the {PACKAGE} package, which is not installed; "
                                   f"install it with {INSTALL_HINT} (or give the arm's file as urdf:)")
    folder = _robots_folder(dist)
    urdf = None if folder is None else folder / entry.folder / entry.file
    if urdf is None or not urdf.is_file():
        raise SpecError(yaml_path, f"expected {PACKAGE} to hold {entry.folder}/{entry.file}, it does not "
                                   f"(version {dist.version}; this set is that of 6.0.0: {INSTALL_HINT})")
    return RobotFiles(name=robot, urdf=urdf, share=folder.parents[1], package=PACKAGE,
                      version=dist.version, frames=entry.frames, locked=entry.locked)


def lock_joints(xml: str, names: tuple[str, ...]) -> str:
    """URDF text ``xml`` with the joints ``names`` turned into fixed joints at position 0.

    A fixed joint places its child where the moving joint does at 0; the child's inertia stays,
    so the arm's dynamics carry it (a closed gripper).  Their ``limit``, ``mimic`` and
    ``dynamics`` elements go with the motion.
    """
    if not names:
        return xml
    root = ET.fromstring(xml)
    for joint in root.iter("joint"):
        if joint.get("name") in names and joint.get("type") is not None:
            joint.set("type", "fixed")
            for tag in ("limit", "mimic", "dynamics", "safety_controller", "calibration"):
                for child in joint.findall(tag):
                    joint.remove(child)
    return ET.tostring(root, encoding="unicode")


def _get(obj: Any, name: str):
    if obj is None:
        return None
    return obj.get(name) if isinstance(obj, dict) else getattr(obj, name, None)


@dataclass(frozen=True)
class ArmUrdf:
    """The URDF of one arm spec: its file, the YAML path that gave it, and the robot if any.

    Attributes
    ----------
    path : Path
        The URDF file (the spec's folder joined with ``urdf``, or the package's file).
    yaml_path : str
        ``<arm>.urdf`` or ``<arm>.robot``: where errors about the file point.
    robot : RobotFiles or None
        The robot of the set, for ``robot:``.
    """

    path: Path
    yaml_path: str
    robot: RobotFiles | None = None

    def text(self) -> str:
        """The URDF text the arm is built from (a robot's gripper joints locked).

        Raises
        ------
        SpecError
            The file is missing, not a regular file, too large or not UTF-8 (:mod:`ocp.core.input_files`).
        """
        from ocp.core.input_files import read_text  # regular files only, size-capped, UTF-8

        if not self.path.exists():
            raise SpecError(self.yaml_path, f"URDF file not found: {self.path}")
        xml = read_text(self.path, self.yaml_path, "URDF file")
        if self.robot is None or not self.robot.locked:
            return xml
        return lock_joints(xml, self.robot.locked)


def arm_urdf(arm_spec, base_dir, yaml_path: str = "arm") -> ArmUrdf:
    """The URDF of an arm spec: ``urdf:`` relative to ``base_dir``, or ``robot:`` from the set.

    The one function that maps an arm spec to its URDF: the arm model, the spec's checks, the
    run copy and the 3-D view all take it from here.

    Parameters
    ----------
    arm_spec : ArmSpec or mapping
    base_dir : path
        The spec file's folder.
    yaml_path : str, optional
        The arm's YAML path, e.g. ``contacts[0].arm``.

    Raises
    ------
    SpecError
        Both or neither of ``urdf`` and ``robot`` (naming ``<arm>.robot``), or as :func:`resolve`.
    """
    urdf, robot = _get(arm_spec, "urdf"), _get(arm_spec, "robot")
    if (urdf is None) == (robot is None):
        got = "both" if urdf is not None else "neither"
        raise SpecError(f"{yaml_path}.robot", f"expected exactly one of urdf (a file) or robot (one of "
                                              f"{', '.join(ROBOTS)}), got {got}")
    if robot is not None:
        files = resolve(str(robot), f"{yaml_path}.robot")
        return ArmUrdf(files.urdf, f"{yaml_path}.robot", files)
    return ArmUrdf(Path(base_dir) / str(urdf), f"{yaml_path}.urdf")
