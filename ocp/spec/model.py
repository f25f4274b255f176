"""The spec's data model: frozen pydantic v2 models of every section of a spec file.

This is the bottom of the spec layer: it imports no method and no loader.  The models refuse
unknown keys, booleans where numbers belong and strings where numbers or booleans belong (they
are validated in strict mode by :func:`ocp.spec.parse`; only a string that YAML 1.2 reads as a
number, such as PyYAML's ``'20.0e3'``, counts as that number), ``.inf``/``.nan`` and names that
break the name rule (:mod:`ocp.core.names`).  Cross-field checks live in :mod:`ocp.spec.checks` and
:mod:`ocp.spec.checks_collocation`; loading in :mod:`ocp.spec`.

The sections of the methods' options (``collocation:``, ``distribution:``, ``sensitivity:``) are
in :mod:`ocp.spec.options`, the field types in :mod:`ocp.core.schema`.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Annotated, Literal, Optional, Union

from pydantic import Discriminator, Field, PrivateAttr, Tag, model_serializer

from ocp.core.input_files import read_bytes
from ocp.core.profiles import Table
from ocp.core.space import COORDS, POSITION_DIM, ROTATION_DIM  # noqa: F401 (re-exported)
from ocp.spec.options import (  # noqa: F401 (re-exported)
    CollocationSpec,
    DistributionSpec,
    ForceBound,
    JointLimits,
    ObjectiveSpec,
    SensitivitySpec,
)
from ocp.core.schema import Matrixish, Name, ProfileField, Scalar, Space, SpecName, Strict, Triple  # noqa: F401 (re-exported)
from ocp.elements import Elastic
from ocp.elements.base import as_array  # noqa: F401 (re-exported)
from ocp.elements.connections import ConnectionsElastic, ConnectionSpec  # noqa: F401 (re-exported)
from ocp.elements.matrix import MatrixElastic  # noqa: F401 (re-exported)


def _unset_left_out(data: dict, *keys: str) -> dict:
    """``data`` without the optional ``keys`` that are unset (None): what keeps old specs' hashes."""
    for key in keys:
        if data.get(key, 0) is None:
            del data[key]
    return data


class ObjectSpec(Strict):
    """The manipulated object: its mass centre is node 0."""

    name: Name = "object"
    mass: Scalar = Field(gt=0, description="kg")
    inertia: Optional[Matrixish] = Field(
        None, description="planar: I_yy (kg·m²); spatial: [Ixx, Iyy, Izz] or 3×3, body frame at the MC"
    )
    pose: list[Scalar] = Field(description="unloaded pose Y^u_0, one value per coordinate (m, rad)")
    support: Optional[bool] = Field(
        None, description="the object rests on a support through the gripping phases (released at the end of "
                          "gripping): the support carries F_e0 - G_0 (docs/method.md, 'Prescribed positions and a support')")

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # an unset support is left out, so that every spec written before it existed keeps its hash
        return _unset_left_out(handler(self), "support")


class Placement(Strict):
    """A rigid placement: translation xyz (m) and URDF roll-pitch-yaw (rad)."""

    xyz: Triple = [0.0, 0.0, 0.0]
    rpy: Triple = [0.0, 0.0, 0.0]


class ArmLimits(Strict):
    position_lower: Optional[list[Scalar]] = None
    position_upper: Optional[list[Scalar]] = None
    velocity: Optional[list[Scalar]] = None
    effort: Optional[list[Scalar]] = None


class ArmSpec(Strict):
    """A manipulator from URDF whose tool frame carries a contact node.

    The URDF is either a file (``urdf``) or an arm of the robot set by name (``robot``, from the
    optional example-robot-data package, docs/robots.md); exactly one of the two, checked with
    the URDF by :func:`ocp.arms.robots.arm_urdf` (the spec layer imports no arm).
    """

    urdf: Optional[str] = Field(None, description="path relative to the spec file's folder")
    robot: Optional[Name] = Field(None, description="an arm of the robot set (docs/robots.md), e.g. panda, ur5")
    frame: str = Field(description="tool frame name in the URDF")
    base: Placement = Placement()
    tool_offset: Placement = Field(Placement(), description="node frame expressed in the tool frame")
    q_guess: Optional[list[Scalar]] = None
    limits: Optional[ArmLimits] = None

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # an unset urdf/robot is left out, so that the hash of every spec written before robot:
        # existed stays what it was
        return _unset_left_out(handler(self), "urdf", "robot")


class ContactSpec(Strict):
    """A contact point CM_i: the end of a manipulator's elastic connection to the object."""

    name: Name
    pose: Optional[list[Scalar]] = Field(
        None, description="unloaded pose; derived from the connection's offset when omitted"
    )
    mass: Scalar = Field(0.0, ge=0, description="lumped connection mass, kg (0 = massless)")
    inertia: Optional[Matrixish] = None
    arm: Optional[ArmSpec] = None


class CoordProfiles(Strict):
    x: ProfileField = None
    y: ProfileField = None
    z: ProfileField = None
    rx: ProfileField = None
    ry: ProfileField = None
    rz: ProfileField = None

    def given(self) -> dict:
        return {k: getattr(self, k) for k in ("x", "y", "z", "rx", "ry", "rz") if getattr(self, k) is not None}


class ForceProfiles(CoordProfiles):
    """A follower's prescribed contact force; ``frame: object`` rotates it with the object."""

    frame: Literal["world", "object"] = "world"


def _forces_kind(v) -> str:
    return ("distributed" if v == "distributed" else "coordinated") if isinstance(v, str) else "explicit"


# One branch per input type, so that a bad force profile reports only its own error (a plain
# union would also report "Input should be 'coordinated'" for every mistake inside the mapping).
Forces = Annotated[
    Union[
        Annotated[Literal["coordinated"], Tag("coordinated")],
        Annotated[Literal["distributed"], Tag("distributed")],
        Annotated[dict[Name, ForceProfiles], Tag("explicit")],
    ],
    Discriminator(_forces_kind),
]


class PhaseSpec(Strict):
    name: Name
    kind: Literal["gripping", "motion"]
    t_end: Scalar = Field(description="end time of the phase, s")
    trajectory: CoordProfiles = Field(
        CoordProfiles(), description="object (conditions: object) or leader (conditions: leader) pose; omitted coordinates hold"
    )
    forces: Forces = Field(
        description="follower forces (world-frame force/moment the contact applies to the network), 'coordinated', "
                    "or 'distributed' (motion phases, m >= 3 contacts: one QP per output sample, see 'distribution')"
    )
    positions: Optional[dict[Name, CoordProfiles]] = Field(
        None, description="contact coordinates prescribed in the world frame instead of their forces (a follower; "
                          "the leader only in a supported phase under conditions: object)")

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # unset positions are left out, so that every spec written before they existed keeps its hash
        return _unset_left_out(handler(self), "positions")


# ---------------------------------------------------------------- the spec

class Spec(Strict):
    """A cooperative system and its nominal task."""

    name: SpecName
    description: str = ""
    space: Space
    gravity: Scalar = Field(9.81, ge=0, description="m/s², acting along −z")
    object: ObjectSpec
    contacts: list[ContactSpec] = Field(min_length=2)
    leader: Name
    elastic: Elastic
    conditions: Literal["object", "leader"]
    damping: bool = Field(False, description="damping forces enter the nominal")
    dt: Scalar = Field(gt=0, description="output time step, s")
    t_start: Scalar = 0.0
    reference: Literal["unloaded", "loaded"] = Field(
        "unloaded", description="what the poses are: 'unloaded' (the unloaded state) or 'loaded' (measured at "
                                "t_start under gravity and the start forces; the unloaded state is derived)")
    phases: list[PhaseSpec] = Field(min_length=1)
    collocation: CollocationSpec = CollocationSpec()
    distribution: DistributionSpec = DistributionSpec()
    sensitivity: SensitivitySpec = SensitivitySpec()
    _base_dir: Path = PrivateAttr(default=Path("."))
    _source: str = PrivateAttr(default="")

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # the default reference is left out, so that the hash of every spec written before
        # reference: existed stays what it was (docs/spec.md, "reference")
        data = handler(self)
        if data.get("reference") == "unloaded":
            del data["reference"]
        return data

    # ----------------------------------------------------------------- derived facts
    @property
    def n(self) -> int:
        return len(COORDS[self.space])

    @property
    def coords(self) -> tuple[str, ...]:
        return COORDS[self.space]

    @property
    def base_dir(self) -> Path:
        return self._base_dir

    @property
    def contact_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.contacts)

    @property
    def followers(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.contacts if c.name != self.leader)

    @property
    def node_names(self) -> tuple[str, ...]:
        """Internal node order: leader, followers (spec order), object (Y = col(Y_v, Y_s, Y_0))."""
        return (self.leader, *self.followers, self.object.name)

    def contact(self, name: str) -> ContactSpec:
        return next(c for c in self.contacts if c.name == name)

    def phase_times(self) -> list[tuple[float, float]]:
        t0, out = self.t_start, []
        for ph in self.phases:
            out.append((t0, ph.t_end))
            t0 = ph.t_end
        return out

    @property
    def t_end(self) -> float:
        return self.phases[-1].t_end

    @property
    def hash(self) -> str:
        """SHA-256 of the canonical JSON of the validated spec (and of any table files)."""
        h = hashlib.sha256(json.dumps(self.model_dump(mode="json", warnings=False), sort_keys=True).encode())
        for ph in self.phases:
            for prof in _phase_profiles(ph):
                if isinstance(prof, Table):
                    h.update(read_bytes(self._base_dir / prof.file, f"phases.{ph.name}", "table file"))
        return h.hexdigest()


def _phase_profiles(ph: PhaseSpec):
    yield from ph.trajectory.given().values()
    if isinstance(ph.forces, dict):
        for fp in ph.forces.values():
            yield from fp.given().values()
    for cp in (ph.positions or {}).values():
        yield from cp.given().values()
