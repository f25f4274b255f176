"""The spec's method options: the ``collocation:``, ``distribution:`` and ``sensitivity:`` sections.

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

from dataclasses import dataclass
from typing import Literal, Optional, Union

from pydantic import Field, model_serializer, model_validator

from ocp.spec.solvers import SOLVERS, auto_solver, solver_names
from ocp.core.schema import INT32_MAX, Name, Scalar, Strict


# ---------------------------------------------------------------- collocation: section

@dataclass(frozen=True)
class TermNeeds:
    """What an objective term needs of the ``collocation:`` options and the phases, with the reason
    each check names (the load-time checks of :mod:`ocp.spec.checks_collocation` read these)."""

    joint_space: str = ""       # non-empty: needs joint_space: true; the text says why
    min_degree: int = 1         # the polynomial degree whose derivative the term reads
    gripping_phase: str = ""    # non-empty: needs a gripping phase with prescribed forces; the text says why


@dataclass(frozen=True)
class ObjectiveTerm:
    """One objective term as the spec knows it: its name (the weight's field of
    :class:`ObjectiveSpec`), the SI unit of its integrand, and what it needs.  Its value at a
    collocation point is the term class of the same name in :mod:`ocp.methods.collocation.objectives`."""

    name: str
    units: str
    needs: TermNeeds = TermNeeds()


#: Every objective term, in the order of :class:`ObjectiveSpec`'s fields (the density's order).
OBJECTIVE_TERMS: dict[str, ObjectiveTerm] = {t.name: t for t in (
    ObjectiveTerm("coordination", "m², rad²"),
    ObjectiveTerm("jerk", "(m/s³)², (rad/s³)²", TermNeeds(min_degree=3)),
    ObjectiveTerm("force_rate", "(N/s)², (N·m/s)²"),
    ObjectiveTerm("internal_force", "N², (N·m)²", TermNeeds(
        gripping_phase="the target is the squeeze at the end of a gripping phase with prescribed forces")),
    ObjectiveTerm("effort", "(N·m)², N²", TermNeeds(
        joint_space="the torques are NLP expressions only with collocation.joint_space: true")),
    ObjectiveTerm("posture", "rad², m²", TermNeeds(
        joint_space="the joints are NLP unknowns only with collocation.joint_space: true")),
)}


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
        return any(getattr(self, k) > 0 for k in OBJECTIVE_TERMS)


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
    intervals: Optional[int] = Field(None, gt=0, le=INT32_MAX, description="a fixed mesh of this many uniform intervals over the whole "
                                     "horizon (split among the phases by duration); implies mesh: fixed")
    mesh: Optional[Literal["adaptive", "fixed"]] = Field(
        None, description="'adaptive' (the default without 'intervals'): a coarse mesh from the phases, refined where "
        "Newton's law between the collocation points misses mesh_tol; 'fixed': 'intervals' uniform intervals "
        "(default one per output step)")
    mesh_tol: Scalar = Field(2e-8, gt=0, lt=1, description="adaptive mesh: the largest |Newton residual| allowed on "
                             "the output grid, relative to the force scale (the largest contact force or weight, as "
                             "summary.json's equilibrium_relative); intervals above it (at their midpoints too) are split")
    mesh_max_iterations: int = Field(10, ge=1, le=100, description="adaptive mesh: solves at most, the first included")
    mesh_max_intervals: Optional[int] = Field(None, gt=0, le=INT32_MAX, description="adaptive mesh: intervals at most over the "
                                              "horizon; default: one per output step (the fixed mesh's default), and at least 64 starting meshes up to 512")
    mode: Literal["feasibility", "optimal"] = "feasibility"
    solver: Literal[("auto", *solver_names())] = Field(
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
    max_iter: int = Field(500, gt=0, le=INT32_MAX, description="solver iterations at most (a C int of the solver: at most 2³¹ − 1)")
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
        default_factory=dict, description="'<solver>.<option>': value, from the allow-list of ocp.spec.solvers "
        "(e.g. {'ipopt.hessian_approximation': 'limited-memory'}); options that touch files or load code are refused")
    guess: Optional[Literal["book", "equilibrium"]] = Field(
        None, description="the NLP's initial guess: 'book' (the default in optimal mode with joint_space) the book "
        "nominal of the same spec (its load distribution's forces for 'forces: distributed'), joints, node poses and "
        "free follower forces interpolated onto the mesh; 'equilibrium' (the default otherwise) the start "
        "equilibrium carried rigidly with the prescribed node")
    regularization: Optional[Scalar] = Field(
        None, ge=0, description="optimal mode with joint_space: the weight of ∫ |q̈|² (rad²/s⁴·s) added to every "
        "objective so that the optimum is unique and smooth (default 1e-4; 0 switches it off)")
    end_at_rest: Optional[bool] = Field(
        None, description="optimal mode with joint_space: when the prescribed motion ends at rest, the joint and "
        "node rates are zero at the end (terminal rows); default true")

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # unset keys are left out, so that the hash of every spec written before they existed stays what it was
        data = handler(self)
        for key in ("guess", "regularization", "end_at_rest"):
            if data.get(key, 0) is None:
                del data[key]
        return data

    @property
    def mesh_kind(self) -> str:
        """'adaptive' or 'fixed': ``mesh``, or its default (fixed when ``intervals`` is given)."""
        return self.mesh or ("fixed" if self.intervals else "adaptive")

    @property
    def solver_is_auto(self) -> bool:
        """``solver: auto``: no solver named, :attr:`chosen_solver` picks one."""
        return self.solver not in SOLVERS

    @property
    def chosen_solver(self) -> str:
        """The solver that runs: ``solver``, with 'auto' resolved by the solver options' prefix
        (options of one solver ask for it) or else by the mode."""
        if not self.solver_is_auto:
            return self.solver
        return auto_solver(self.mode, self.solver_options)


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
