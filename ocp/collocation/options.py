"""The ``collocation:`` section of a spec (options of the collocation method).

Example (YAML)::

    collocation:
      scheme: radau            # radau (IIA, stiffly accurate, default) | legendre (Gauss)
      degree: 3                # collocation points per mesh interval
      intervals: 2000          # mesh intervals over the whole horizon (default: one per output step)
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

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class ObjectiveSpec(_Strict):
    """Weights of the optimal-mode objective (all terms are time integrals; 0 switches a term off)."""

    coordination: float = Field(
        0.0, ge=0, description="∫ |Y_i − Y_i^rigid|² over the unknown nodes: deviation from the end-of-gripping "
        "configuration transported rigidly with the prescribed node (m², rad²)")
    jerk: float = Field(0.0, ge=0, description="∫ |d³Y_i/dt³|² over the unknown contact nodes (needs degree ≥ 3)")
    force_rate: float = Field(0.0, ge=0, description="∫ |dF_s/dt|² of the free follower forces")
    internal_force: float = Field(
        0.0, ge=0, description="∫ |R_0ᵀ F_s − w_s^grip|²: the follower forces, in the object frame, stay at their "
        "end-of-gripping values (internal-force / squeeze tracking)")
    effort: float = Field(0.0, ge=0, description="∫ |τ|² of every arm's joint torques; needs joint_space")

    @property
    def active(self) -> bool:
        return any(getattr(self, k) > 0 for k in ("coordination", "jerk", "force_rate", "internal_force", "effort"))


class ForceBound(_Strict):
    """``lower <= F_contact,coord <= upper`` at every collocation and mesh point (N or N·m)."""

    contact: str
    coord: Literal["x", "y", "z", "rx", "ry", "rz"]
    frame: Literal["world", "object"] = "world"
    lower: Optional[float] = None
    upper: Optional[float] = None
    phases: Optional[list[str]] = Field(None, description="phase names where it applies (default: all)")

    @model_validator(mode="after")
    def _some_bound(self):
        if self.lower is None and self.upper is None:
            raise ValueError("a force bound needs 'lower', 'upper' or both")
        if self.lower is not None and self.upper is not None and self.lower > self.upper:
            raise ValueError(f"expected lower <= upper, got lower = {self.lower} > upper = {self.upper}")
        return self


class JointLimits(_Strict):
    """Which joint limits of the arms enter the NLP (joint_space only); a limit of 0 or ∞ is not given."""

    position: bool = Field(True, description="position_lower <= q <= position_upper (rad or m)")
    velocity: bool = Field(True, description="|dq| <= velocity (rad/s or m/s)")
    torque: bool = Field(True, description="|tau| <= effort (N·m or N)")


class CollocationSpec(_Strict):
    """Options of the direct-collocation method (see the module docstring)."""

    scheme: Literal["radau", "legendre"] = "radau"
    degree: int = Field(3, ge=1, le=9)
    intervals: Optional[int] = Field(None, gt=0, description="mesh intervals over the whole horizon; default: one per output step")
    mode: Literal["feasibility", "optimal"] = "feasibility"
    solver: Literal["ipopt", "fatrop", "proxqp", "newton"] = "ipopt"
    tol: float = Field(1e-8, gt=0, description="absolute constraint tolerance (N, N·m, m); rows are Newton residuals of "
                       "size K·y ~ 1e3 N, so round-off sits near 1e-10 N")
    optimality_tol: float = Field(
        1e-6, gt=0, description="optimal mode: IPOPT's (scaled) optimality tolerance; the dual residual of a "
        "weighted objective has a round-off floor far above 'tol'")
    max_iter: int = Field(500, gt=0)
    objective: ObjectiveSpec = ObjectiveSpec()
    bounds: list[ForceBound] = Field(default_factory=list)
    free_phases: Optional[list[str]] = Field(
        None, description="optimal mode: phases whose follower forces are free (default: every motion phase and "
        "every 'coordinated' phase; gripping phases keep their prescribed squeeze)")
    joint_space: bool = Field(
        False, description="the arms' joint positions are NLP unknowns, tied to the contact nodes by the closure "
        "(258); torques (259), limits and the effort objective then sit inside the NLP")
    limits: JointLimits = JointLimits()
    verbose: bool = Field(False, description="print the solver's iteration log")
    solver_options: dict[str, float | int | str] = Field(
        default_factory=dict, description="passed to the solver as is (e.g. {'ipopt.linear_solver': 'ma27'})")
