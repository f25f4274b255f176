"""The spec's data model: frozen pydantic v2 models of every section of a spec file.

This is the bottom of the spec layer: it imports no method and no loader.  The models refuse
unknown keys, booleans where numbers belong and strings where numbers or booleans belong (they
are validated in strict mode by :func:`ocp.spec.parse`; only a string that YAML 1.2 reads as a
number, such as PyYAML's ``'20.0e3'``, counts as that number), ``.inf``/``.nan`` and names that
break the name rule (:mod:`ocp.names`).  Cross-field checks live in :mod:`ocp.checks` and
:mod:`ocp.checks_collocation`; loading in :mod:`ocp.spec`.

The ``collocation:`` section (options of the collocation method)::

    collocation:
      scheme: radau            # radau (IIA, stiffly accurate, default) | legendre (Gauss)
      degree: 3                # collocation points per mesh interval
      mesh: adaptive           # adaptive (default): refined until mesh_tol is met | fixed
      mesh_tol: 2.0e-8         # Newton's law on the output grid, relative to the largest force
      mesh_max_iterations: 10  # solves at most (adaptive)
      mesh_max_intervals: 8000 # intervals at most (adaptive; default one per output step, or more on a coarse dt)
      # intervals: 2000        # instead: a fixed uniform mesh of this many intervals
      mode: optimal            # feasibility (follower forces prescribed) | optimal (free)
      solver: ipopt            # ipopt | fatrop | proxqp (linear-quadratic only) | newton (feasibility)
      objective: {coordination: 1.0e4, jerk: 1.0e-6}
      bounds:
        - {contact: arm2, coord: x, frame: object, upper: -10.0}   # squeeze stays compressive
        - {contact: arm1, coord: x, frame: object, lower: 10.0}
      joint_space: true        # the arms' joints are NLP unknowns (closure (258), torques (259))
      limits: {position: true, velocity: true, torque: true}      # URDF / spec limits in the NLP

With ``joint_space: true`` every contact with an ``arm:`` carries its joint positions in the NLP
(q̇, q̈ are their polynomials' rates), tied to the node by the closure (258); the torques (259)
are symbolic, so ``limits`` (from the URDF, overridden by the arm's ``limits:``) are path
inequalities (named ``torque_limit[phase=…, k=…, tau=…, arm=arm1, joint=…]``) and the
``effort`` objective works.  The nominal's q/dq/ddq/tau columns come from the NLP solution.

Every weight multiplies a time integral (s) of a squared quantity in SI units, so a weight's
unit is the inverse of that integrand's: coordination (m² or rad²)·s, jerk (m/s³)²·s, force
rate (N/s)²·s, internal force N²·s, effort (N·m or N)²·s.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Annotated, Literal, Optional, Union

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    model_validator,
)

from .errors import SpecError
from .space import COORDS, POSITION_DIM, ROTATION_DIM  # noqa: F401 (re-exported)
from .files import read_bytes
from .names import check_name
from .profiles import Profile, Table, _coerce
from .yamlio import NUMBER

Space = Literal["line", "planar", "spatial"]
# the coordinate tables are the Space's (ocp.space, the bottom layer)



def _number(value):
    """Before strict validation: a boolean is not a number; a number written as a string by a
    YAML 1.1 reader (PyYAML reads ``20.0e3`` as a string) is read as YAML 1.2 reads it."""
    if isinstance(value, bool):
        raise ValueError("expected a number, got a boolean")
    if isinstance(value, str) and NUMBER.fullmatch(value.strip()):
        return float(value)
    return value


#: A finite real number (int or float; not a boolean, not a string such as ``yes`` or ``1:30``).
Scalar = Annotated[float, BeforeValidator(_number), Field(allow_inf_nan=False)]
Triple = Annotated[list[Scalar], Field(min_length=3, max_length=3)]
#: A node, contact, arm or phase name (see :mod:`ocp.names`).
Name = Annotated[str, AfterValidator(check_name)]
Matrixish = Union[Scalar, list[Scalar], list[list[Scalar]]]
ProfileField = Annotated[Optional[Profile], BeforeValidator(_coerce)]


class Strict(BaseModel):
    """Base of every spec model: unknown keys refused, frozen, no inf/NaN."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class ObjectSpec(Strict):
    """The manipulated object: its mass centre is node 0."""

    name: Name = "object"
    mass: Scalar = Field(gt=0, description="kg")
    inertia: Optional[Matrixish] = Field(
        None, description="planar: I_yy (kg·m²); spatial: [Ixx, Iyy, Izz] or 3×3, body frame at the MC"
    )
    pose: list[Scalar] = Field(description="unloaded pose Y^u_0, one value per coordinate (m, rad)")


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
    """A manipulator from URDF whose tool frame carries a contact node."""

    urdf: str = Field(description="path relative to the spec file's folder")
    frame: str = Field(description="tool frame name in the URDF")
    base: Placement = Placement()
    tool_offset: Placement = Field(Placement(), description="node frame expressed in the tool frame")
    q_guess: Optional[list[Scalar]] = None
    limits: Optional[ArmLimits] = None


class ContactSpec(Strict):
    """A contact point CM_i: the end of a manipulator's elastic connection to the object."""

    name: Name
    pose: Optional[list[Scalar]] = Field(
        None, description="unloaded pose; derived from the connection's offset when omitted"
    )
    mass: Scalar = Field(0.0, ge=0, description="lumped connection mass, kg (0 = massless)")
    inertia: Optional[Matrixish] = None
    arm: Optional[ArmSpec] = None


class ConnectionSpec(Strict):
    """One spring/damper between a contact and the object (docs/spec.md, `kind: connections`)."""

    contact: Name
    stiffness: Matrixish = Field(description="C_i in the object frame: scalar (line), diagonal list or n×n")
    damping: Matrixish = 0.0
    offset: Union[Scalar, list[Scalar]] = Field(description="ρ_i: unloaded contact position in the object frame (m)")
    angle: Union[Scalar, list[Scalar]] = Field(0.0, description="φ_i: planar angle (rad) or spatial rotation vector")


class ConnectionsElastic(Strict):
    kind: Literal["connections"]
    connections: list[ConnectionSpec]


class MatrixElastic(Strict):
    """Full K (and D) over the nodes, in the order ``order`` (docs/spec.md, `kind: matrix`)."""

    kind: Literal["matrix"]
    order: list[Name]
    K: list[list[Scalar]]
    D: Optional[list[list[Scalar]]] = None


Elastic = Annotated[Union[ConnectionsElastic, MatrixElastic], Field(discriminator="kind")]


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


# ---------------------------------------------------------------- collocation: section

class ObjectiveSpec(Strict):
    """Weights of the optimal-mode objective (all terms are time integrals; 0 switches a term off)."""

    coordination: Scalar = Field(
        0.0, ge=0, description="∫ |Y_i − Y_i^rigid|² over the unknown nodes: deviation from the end-of-gripping "
        "configuration transported rigidly with the prescribed node (m², rad²)")
    jerk: Scalar = Field(0.0, ge=0, description="∫ |d³Y_i/dt³|² over the unknown contact nodes (needs degree ≥ 3)")
    force_rate: Scalar = Field(0.0, ge=0, description="∫ |dF_s/dt|² of the free follower forces")
    internal_force: Scalar = Field(
        0.0, ge=0, description="∫ |R_0ᵀ F_s − w_s^grip|²: the follower forces, in the object frame, stay at their "
        "end-of-gripping values (internal-force / squeeze tracking)")
    effort: Scalar = Field(0.0, ge=0, description="∫ |τ|² of every arm's joint torques; needs joint_space")
    posture: Scalar = Field(0.0, ge=0, description="∫ |q − q_ref|² of the redundant arms' joints (q_ref: q_guess, else "
                                                   "the middle of the limits); needs joint_space")

    @property
    def active(self) -> bool:
        return any(getattr(self, k) > 0 for k in ("coordination", "jerk", "force_rate", "internal_force", "effort", "posture"))


class ForceBound(Strict):
    """``lower <= F_contact,coord <= upper`` at every collocation and mesh point (N or N·m)."""

    contact: Name
    coord: Literal["x", "y", "z", "rx", "ry", "rz"]
    frame: Literal["world", "object"] = "world"
    lower: Optional[Scalar] = None
    upper: Optional[Scalar] = None
    phases: Optional[list[Name]] = Field(None, description="phase names where it applies (default: all)")

    @model_validator(mode="after")
    def _some_bound(self):
        if self.lower is None and self.upper is None:
            raise ValueError("a force bound needs 'lower', 'upper' or both")
        if self.lower is not None and self.upper is not None and self.lower > self.upper:
            raise ValueError(f"expected lower <= upper, got lower = {self.lower} > upper = {self.upper}")
        return self


class JointLimits(Strict):
    """Which joint limits of the arms enter the NLP (joint_space only); a limit of 0 or ∞ is not given."""

    position: bool = Field(True, description="position_lower <= q <= position_upper (rad or m)")
    velocity: bool = Field(True, description="|dq| <= velocity (rad/s or m/s)")
    torque: bool = Field(True, description="|tau| <= effort (N·m or N)")


class CollocationSpec(Strict):
    """Options of the direct-collocation method (see the module docstring)."""

    scheme: Literal["radau", "legendre"] = "radau"
    degree: int = Field(3, ge=1, le=9)
    intervals: Optional[int] = Field(None, gt=0, description="a fixed mesh of this many uniform intervals over the whole "
                                     "horizon (split among the phases by duration); implies mesh: fixed")
    mesh: Optional[Literal["adaptive", "fixed"]] = Field(
        None, description="'adaptive' (the default without 'intervals'): a coarse mesh from the phases, refined where "
        "Newton's law between the collocation points misses mesh_tol; 'fixed': 'intervals' uniform intervals "
        "(default one per output step)")
    mesh_tol: Scalar = Field(2e-8, gt=0, lt=1, description="adaptive mesh: the largest |Newton residual| allowed on "
                             "the output grid, relative to the force scale (the largest contact force or weight, as "
                             "summary.json's equilibrium_relative); intervals above it (at their midpoints too) are split")
    mesh_max_iterations: int = Field(10, ge=1, le=100, description="adaptive mesh: solves at most, the first included")
    mesh_max_intervals: Optional[int] = Field(None, gt=0, description="adaptive mesh: intervals at most over the "
                                              "horizon; default: one per output step (the fixed mesh's default), and at least 64 starting meshes up to 512")
    mode: Literal["feasibility", "optimal"] = "feasibility"
    solver: Literal["auto", "ipopt", "fatrop", "proxqp", "newton"] = Field(
        "auto", description="'auto': newton in mode feasibility (a square system; limits and bounds are checked on "
        "its solution), ipopt in mode optimal")
    derivatives: Literal["interval", "casadi"] = Field(
        "interval", description="'interval': each phase's interval differentiated once and its blocks scattered into "
        "the NLP's sparsity; 'casadi': CasADi's own derivatives of the whole NLP (slower on arms, the reference)")
    hessian: Literal["exact", "limited-memory", "equality"] = Field(
        "exact", description="ipopt: the exact Lagrangian Hessian, IPOPT's limited-memory approximation, or the "
        "Hessian of the cost and the equality rows only (inequality curvature left out)")
    tol: Scalar = Field(1e-8, gt=0, description="absolute constraint tolerance (N, N·m, m); rows are Newton residuals of "
                       "size K·y ~ 1e3 N, so round-off sits near 1e-10 N")
    optimality_tol: Scalar = Field(
        1e-6, gt=0, description="optimal mode: IPOPT's (scaled) optimality tolerance; the dual residual of a "
        "weighted objective has a round-off floor far above 'tol'")
    max_iter: int = Field(500, gt=0)
    objective: ObjectiveSpec = ObjectiveSpec()
    bounds: list[ForceBound] = Field(default_factory=list)
    free_phases: Optional[list[Name]] = Field(
        None, description="optimal mode: phases whose follower forces are free (default: every motion phase and "
        "every 'coordinated' phase; gripping phases keep their prescribed squeeze)")
    joint_space: bool = Field(
        False, description="the arms' joint positions are NLP unknowns, tied to the contact nodes by the closure "
        "(258); torques (259), limits and the effort objective then sit inside the NLP")
    limits: JointLimits = JointLimits()
    verbose: bool = Field(False, description="print the solver's iteration log")
    solver_options: dict[str, Union[bool, int, float, str]] = Field(
        default_factory=dict, description="'<solver>.<option>': value, from the allow-list of ocp.solver_options "
        "(e.g. {'ipopt.hessian_approximation': 'limited-memory'}); options that touch files or load code are refused")

    @property
    def mesh_kind(self) -> str:
        """'adaptive' or 'fixed': ``mesh``, or its default (fixed when ``intervals`` is given)."""
        return self.mesh or ("fixed" if self.intervals else "adaptive")

    @property
    def chosen_solver(self) -> str:
        """The solver that runs: ``solver``, with 'auto' resolved by the solver options' prefix
        (options of one solver ask for it) or else by the mode."""
        if self.solver != "auto":
            return self.solver
        asked = {str(k).partition(".")[0] for k in self.solver_options}
        if len(asked) == 1 and next(iter(asked)) in ("ipopt", "fatrop", "proxqp"):
            return next(iter(asked))
        return "newton" if self.mode == "feasibility" else "ipopt"


# ---------------------------------------------------------------- load distribution

class DistributionSpec(Strict):
    """Options of ``forces: distributed`` (the per-sample QP of :mod:`ocp.distribution`)."""

    min_squeeze: Scalar = Field(0.0, ge=0, description="N: every contact's force towards the object's origin is at least this")
    weights: list[Scalar] = Field(
        default_factory=lambda: [1.0] * 6, min_length=1, max_length=6,
        description="per coordinate (forces 1/N², moments 1/(N·m)²), the weights of the followers' deviation from "
                    "their end-of-gripping object-frame wrenches; one per coordinate of the space",
    )


# ---------------------------------------------------------------- sensitivities

class SensitivitySpec(Strict):
    """What ``ocp sensitivity`` differentiates the nominal in, unless the command line says (docs/spec.md)."""

    wrt: list[str] = Field(default_factory=list, description="spec leaf paths (object.mass, "
                           "elastic.connections[0].stiffness, phases[2].trajectory.z.amplitude, ...)")
    delta: Scalar = Field(0.1, gt=0, description="δp of the bands and the ranking: this fraction of each "
                          "parameter's value (this value in SI units where the parameter is 0)")


# ---------------------------------------------------------------- the spec

class Spec(Strict):
    """A cooperative system and its nominal task."""

    name: str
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
    phases: list[PhaseSpec] = Field(min_length=1)
    collocation: CollocationSpec = CollocationSpec()
    distribution: DistributionSpec = DistributionSpec()
    sensitivity: SensitivitySpec = SensitivitySpec()
    _base_dir: Path = PrivateAttr(default=Path("."))
    _source: str = PrivateAttr(default="")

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

    def connection(self, name: str) -> ConnectionSpec:
        return next(c for c in self.elastic.connections if c.contact == name)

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
                if isinstance(prof, Table) and not getattr(prof, "in_memory", False):
                    h.update(read_bytes(self._base_dir / prof.file, f"phases.{ph.name}", "table file"))
        return h.hexdigest()


def _phase_profiles(ph: PhaseSpec):
    yield from ph.trajectory.given().values()
    if isinstance(ph.forces, dict):
        for fp in ph.forces.values():
            yield from fp.given().values()


def as_array(value, n: int, path: str, what: str, allow_scalar: bool) -> np.ndarray:
    """Scalar / diagonal list / full matrix → n×n array, or SpecError naming ``path``."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        if not allow_scalar and n > 1:
            raise SpecError(path, f"{what}: a scalar is ambiguous here (mixed units); expected a list of {n} or a {n}×{n} matrix")
        return float(a) * np.eye(n)
    if a.ndim == 1:
        if a.size != n:
            raise SpecError(path, f"{what}: expected {n} diagonal entries, got {a.size}")
        return np.diag(a)
    if a.shape != (n, n):
        raise SpecError(path, f"{what}: expected a {n}×{n} matrix, got {a.shape[0]}×{a.shape[1]}")
    return a
