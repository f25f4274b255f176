"""The files a spec names besides itself (arm URDFs, table CSVs): what a self-contained copy of
the spec must carry along.  Arms given by robot name (``arm.robot``) name no file: their URDF
and meshes are the example-robot-data package's, which a copy records by version instead
(:func:`robot_names`, :mod:`ocp.cli.runcopy`).

A spec names files relative to its own folder; :func:`referenced_files` lists them in spec order
(each once) so that a result folder can copy them beside the spec's copy and the copy loads
with the same meaning (and the same hash).  Reading and copying is left to the caller.
"""
from __future__ import annotations

from ocp.core.profiles import Table
from ocp.spec.model import Spec


def referenced_files(spec: Spec) -> list[tuple[str, str]]:
    """``(yaml_path, file)`` of every file ``spec`` names, as written in the spec (relative to
    ``spec.base_dir`` unless absolute), each file once, in spec order.

    Covers every contact's ``arm.urdf`` (not an ``arm.robot``, see :func:`robot_names`) and every ``table`` profile of the phases' trajectories
    and forces (profiles made in memory, e.g. by a load distribution, name no file).
    """
    out: dict[str, str] = {}
    for i, c in enumerate(spec.contacts):
        # an arm by robot name names no file: its URDF is the package's (robot_packages)
        if c.arm is not None and c.arm.urdf is not None:
            out.setdefault(str(c.arm.urdf), f"contacts[{i}].arm.urdf")
    for ph in spec.phases:
        groups = [("trajectory", ph.trajectory)]
        if isinstance(ph.forces, dict):
            groups += [(f"forces.{name}", g) for name, g in ph.forces.items()]
        groups += [(f"positions.{name}", g) for name, g in (ph.positions or {}).items()]
        for where, group in groups:
            for coord, prof in group.given().items():
                if isinstance(prof, Table):
                    out.setdefault(str(prof.file), f"phases.{ph.name}.{where}.{coord}.file")
    return [(path, name) for name, path in out.items()]


def robot_names(spec: Spec) -> list[tuple[str, str]]:
    """``(yaml_path, robot)`` of every contact whose arm is given by robot name, in spec order."""
    return [(f"contacts[{i}].arm.robot", c.arm.robot) for i, c in enumerate(spec.contacts)
            if c.arm is not None and c.arm.robot is not None]
