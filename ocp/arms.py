"""Manipulators from URDF: inverse kinematics (258) and driving torques (259).

Each contact may carry an arm (``ArmSpec``: URDF, tool frame, base placement, tool offset,
optional IK guess and limit overrides).  :func:`load_arm` turns it into an :class:`Arm`, whose
CasADi functions (from :mod:`ocp.bridge`, i.e. Pinocchio on ``casadi::SX``) are composed with
the base placement and the tool offset, so they give the *node* frame in the *world* and stay
symbolic for use inside an NLP.

Conventions (world frame, gravity along -z):

- ``line``: the node coordinate is the node frame's world z.
- ``planar``: (x, z, theta); the node frame's world rotation must be R_y(theta) and its world
  position (x, *, z).  Its rotation about world x and z must therefore stay zero.
- ``spatial``: (x, y, z, a) with a a rotation vector, R = exp([a]x).  The orientation rows of
  velocities and accelerations are the world angular velocity and acceleration.
- Contact forces ``F`` are the world wrench (force, then moment, at the node origin) that the
  contact applies to the elastic network.  The tool receives -F, so (259)
  ``tau = H(q) ddq + h(q, dq) + J^T F`` with J the node frame's Jacobian in world axes.
"""
from __future__ import annotations

import functools
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from .bridge import ArmFunctions, build_functions
from .errors import ModelError, SpecError
from .rotations import np_matrix_to_rotvec, np_rpy_to_matrix, rotvec_to_matrix

__all__ = [
    "Arm", "IKResult", "check_arm_spec", "load_arm", "forward_kinematics", "inverse_kinematics",
    "joint_torques", "joint_torques_transpose", "wrench_from_coords", "joint_columns",
    "joint_nominal_columns",
]

SPACES = ("line", "planar", "spatial")
# Rows of the 6-vector (v; omega) that a space constrains, ordered so that the first n rows
# match the space's coordinates; planar adds omega_x, omega_z (the node must stay in-plane).
_TASK_ROWS = {"line": (2,), "planar": (0, 2, 4, 3, 5), "spatial": (0, 1, 2, 3, 4, 5)}
_N = {"line": 1, "planar": 3, "spatial": 6}


def _get(obj: Any, name: str, default=None):
    """Field of a pydantic model or a mapping (specs may arrive as either)."""
    if obj is None:
        return default
    if isinstance(obj, dict):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _placement(p) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of a ``Placement`` (xyz m, URDF rpy rad); identity when ``p`` is None."""
    xyz = np.asarray(_get(p, "xyz", (0.0, 0.0, 0.0)), dtype=float)
    rpy = np.asarray(_get(p, "rpy", (0.0, 0.0, 0.0)), dtype=float)
    return np_rpy_to_matrix(rpy), xyz


@dataclass(frozen=True, eq=False)
class Arm:
    """One manipulator whose node frame (tool frame times tool offset) carries a contact node.

    Attributes
    ----------
    name : str
        The arm's name in the nominal (its contact's name).
    nq : int
        Number of joints.
    joint_names : tuple of str
    prismatic : tuple of bool
        Per joint: prismatic (m, N) rather than revolute (rad, N*m).
    position_lower, position_upper : numpy.ndarray, shape (nq,)
        Joint position limits (URDF, overridden by the spec), rad or m.
    velocity_limit, effort_limit : numpy.ndarray, shape (nq,)
        Joint velocity (rad/s or m/s) and effort (N*m or N) limits.
    base_rotation, base_translation : numpy.ndarray
        URDF root frame in the world (3x3, and 3 m).
    tool_rotation, tool_translation : numpy.ndarray
        Node frame in the tool frame (3x3, and 3 m).
    q_guess : numpy.ndarray or None
        IK initial guess at the first sample, and the redundancy reference.
    bridge : ArmFunctions
        The raw bridge functions (URDF root frame, tool frame).
    fk : casadi.Function
        ``(q) -> (p[3] m, R[3x3])``: node frame in the world.
    jacobian : casadi.Function
        ``(q) -> J[6 x nq]``: node frame Jacobian, world axes at the node origin, rows
        (v m/s; omega rad/s).
    rnea : casadi.Function
        ``(q, dq, ddq) -> tau``: H ddq + h (no contact wrench).
    torque : casadi.Function
        ``(q, dq, ddq, F[6]) -> tau``: (259), F the world wrench the contact applies to the
        network at the node origin (N; N*m).
    forward_dynamics : casadi.Function
        ``(q, dq, tau, F[6]) -> ddq``: the inverse of ``torque`` (ABA).
    mass_matrix : casadi.Function
        ``(q) -> H[nq x nq]`` (CRBA).
    """

    name: str
    nq: int
    joint_names: tuple[str, ...]
    prismatic: tuple[bool, ...]
    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray
    base_rotation: np.ndarray
    base_translation: np.ndarray
    tool_rotation: np.ndarray
    tool_translation: np.ndarray
    q_guess: np.ndarray | None
    bridge: ArmFunctions = field(repr=False)
    fk: ca.Function = field(repr=False)
    jacobian: ca.Function = field(repr=False)
    rnea: ca.Function = field(repr=False)
    torque: ca.Function = field(repr=False)
    forward_dynamics: ca.Function = field(repr=False)
    mass_matrix: ca.Function = field(repr=False)

    @property
    def q_reference(self) -> np.ndarray:
        """``q_guess`` if given, else the mid-point of the joint limits (0 where infinite)."""
        if self.q_guess is not None:
            return self.q_guess
        lo = np.where(np.isfinite(self.position_lower), self.position_lower, 0.0)
        hi = np.where(np.isfinite(self.position_upper), self.position_upper, 0.0)
        return 0.5 * (lo + hi)

    def pose(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Numeric node pose ``(p (3,) m, R (3, 3))`` at one configuration ``q`` (nq,)."""
        p, R = self.fk(_vector(q, self.nq, f"{self.name}: q"))
        return np.asarray(p).ravel(), np.asarray(R)


def _vector(x, n: int, what: str) -> np.ndarray:
    x = np.asarray(x, dtype=float).ravel()
    if x.shape != (n,):
        raise ValueError(f"{what}: expected {n} values, got {x.size}")
    return x


def _compose(name: str, f: ArmFunctions, Rb, pb, Ro, po) -> dict[str, ca.Function]:
    """The bridge functions with the base placement and the tool offset folded in."""
    nq = f.nq
    q, dq, ddq = ca.SX.sym("q", nq), ca.SX.sym("dq", nq), ca.SX.sym("ddq", nq)
    tau, F = ca.SX.sym("tau", nq), ca.SX.sym("F", 6)
    Rb, pb, Ro, po = (ca.DM(np.atleast_2d(x).T if x.ndim == 1 else x) for x in (Rb, pb, Ro, po))
    pf, Rf = f.frame_placement(q)
    r = Rf @ po  # node origin relative to the tool frame origin, root axes
    p_node = pb + Rb @ (pf + r)
    R_node = Rb @ Rf @ Ro
    Jf = f.frame_jacobian(q)
    J_lin, J_ang = Jf[:3, :], Jf[3:, :]
    J_node = ca.vertcat(Rb @ (J_lin - ca.skew(r) @ J_ang), Rb @ J_ang)
    # The tool receives -F; express it at the tool frame origin in root-frame axes.
    f_root = -(Rb.T @ F[:3])
    n_root = -(Rb.T @ F[3:]) + ca.cross(r, f_root)
    w = ca.vertcat(f_root, n_root)
    tau_expr = f.rnea_wrench(q, dq, ddq, w)
    names = dict(q=["q"], qv=["q", "dq", "ddq"])
    return {
        "fk": ca.Function(f"{name}_fk", [q], [p_node, R_node], names["q"], ["p", "R"]),
        "jacobian": ca.Function(f"{name}_jacobian", [q], [J_node], names["q"], ["J"]),
        "rnea": ca.Function(f"{name}_rnea", [q, dq, ddq], [f.rnea(q, dq, ddq)], names["qv"],
                            ["tau"]),
        "torque": ca.Function(f"{name}_torque", [q, dq, ddq, F], [tau_expr],
                              names["qv"] + ["F"], ["tau"]),
        "forward_dynamics": ca.Function(
            f"{name}_forward_dynamics", [q, dq, tau, F], [f.aba(q, dq, tau - J_node.T @ F)],
            ["q", "dq", "tau", "F"], ["ddq"]),
        "mass_matrix": ca.Function(f"{name}_mass_matrix", [q], [f.crba(q)], names["q"], ["H"]),
    }


def _function_name(name: str) -> str:
    """A CasADi-safe identifier made from an arm name."""
    out = "".join(c if c.isalnum() else "_" for c in name)
    return out if out[:1].isalpha() else f"arm_{out}"


def _read_urdf(arm_spec, base_dir, yaml_path: str) -> str:
    urdf = _get(arm_spec, "urdf")
    path = Path(base_dir) / str(urdf)
    if not path.is_file():
        raise SpecError(f"{yaml_path}.urdf", f"URDF file not found: {path}")
    from .files import read_text  # regular files only, size-capped, UTF-8 (a spec names the path)
    return read_text(path, f"{yaml_path}.urdf", "URDF file")


def _bridge(arm_spec, base_dir, yaml_path: str, gravity: float) -> ArmFunctions:
    xml = _read_urdf(arm_spec, base_dir, yaml_path)
    Rb, _ = _placement(_get(arm_spec, "base"))
    g_root = Rb.T @ np.array([0.0, 0.0, -float(gravity)])
    frame = str(_get(arm_spec, "frame"))
    try:
        return build_functions(xml, frame, tuple(g_root))
    except ValueError as exc:
        where = "frame" if "no frame named" in str(exc) else "urdf"
        raise SpecError(f"{yaml_path}.{where}", str(exc)) from None


def _limits(arm_spec, f: ArmFunctions, yaml_path: str) -> dict[str, np.ndarray]:
    urdf = {"position_lower": f.position_lower, "position_upper": f.position_upper,
            "velocity": f.velocity, "effort": f.effort}
    override = _get(arm_spec, "limits")
    out = {}
    for key, value in urdf.items():
        given = _get(override, key)
        if given is not None and len(given) != f.nq:
            raise SpecError(f"{yaml_path}.limits.{key}",
                            f"expected {f.nq} values (one per joint of {f.name}), got {len(given)}")
        out[key] = np.asarray(value if given is None else given, dtype=float)
    bad = np.flatnonzero(out["position_lower"] > out["position_upper"])
    if bad.size:
        raise SpecError(f"{yaml_path}.limits",
                        f"position_lower > position_upper for joint {f.joint_names[bad[0]]!r}")
    for key in ("velocity", "effort"):
        if np.any(out[key] < 0):
            raise SpecError(f"{yaml_path}.limits.{key}", "expected non-negative values")
    return out


def check_arm_spec(arm_spec, base_dir, yaml_path: str, gravity: float = 9.81) -> None:
    """Validate an ``ArmSpec`` against its URDF.

    Parameters
    ----------
    arm_spec : ArmSpec or mapping
    base_dir : path
        The spec file's folder (``urdf`` is relative to it).
    yaml_path : str
        Dotted YAML path of the arm entry, e.g. ``contacts[0].arm``.
    gravity : float, optional
        m/s^2 along -z (only used to build the functions, which are cached).

    Raises
    ------
    SpecError
        Missing URDF file, malformed URDF or unsupported joints, unknown frame, limit or
        ``q_guess`` vectors of the wrong length, inconsistent limits.
    """
    f = _bridge(arm_spec, base_dir, yaml_path, gravity)
    _limits(arm_spec, f, yaml_path)
    q_guess = _get(arm_spec, "q_guess")
    if q_guess is not None and len(q_guess) != f.nq:
        raise SpecError(f"{yaml_path}.q_guess",
                        f"expected {f.nq} values (one per joint of {f.name}), got {len(q_guess)}")


def load_arm(name: str, arm_spec, base_dir, gravity: float = 9.81,
             yaml_path: str = "arm") -> Arm:
    """Build the :class:`Arm` of one contact.

    Parameters
    ----------
    name : str
        The arm's name (its contact's name); names the CasADi functions and the columns.
    arm_spec : ArmSpec or mapping
    base_dir : path
        The spec file's folder.
    gravity : float, optional
        Magnitude of gravity along world -z, m/s^2.
    yaml_path : str, optional
        For error messages.

    Raises
    ------
    SpecError
        As :func:`check_arm_spec`.
    """
    check_arm_spec(arm_spec, base_dir, yaml_path, gravity)
    f = _bridge(arm_spec, base_dir, yaml_path, gravity)
    limits = _limits(arm_spec, f, yaml_path)
    Rb, pb = _placement(_get(arm_spec, "base"))
    Ro, po = _placement(_get(arm_spec, "tool_offset"))
    q_guess = _get(arm_spec, "q_guess")
    funcs = _compose(_function_name(name), f, Rb, pb, Ro, po)
    return Arm(
        name=name, nq=f.nq, joint_names=f.joint_names, prismatic=f.prismatic,
        position_lower=limits["position_lower"], position_upper=limits["position_upper"],
        velocity_limit=limits["velocity"], effort_limit=limits["effort"],
        base_rotation=Rb, base_translation=pb, tool_rotation=Ro, tool_translation=po,
        q_guess=None if q_guess is None else np.asarray(q_guess, dtype=float),
        bridge=f, **funcs,
    )


# ------------------------------------------------------------------------- kinematics

def _check_space(space: str) -> None:
    if space not in SPACES:
        raise ValueError(f"space: expected one of {SPACES}, got {space!r}")


def _target(space: str, Y: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Symbolic target (p, R) of a node pose in ``space``; unconstrained parts left at 0 / I."""
    if space == "line":
        return ca.vertcat(0, 0, Y[0]), ca.SX.eye(3)
    if space == "planar":
        c, s = ca.cos(Y[2]), ca.sin(Y[2])
        R = ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
        return ca.vertcat(Y[0], 0, Y[1]), R
    return Y[:3], rotvec_to_matrix(Y[3:6])


def _pose_error(space: str, p, R, Y) -> ca.SX:
    """Task error (k,) in the rows of ``_TASK_ROWS[space]``: position (m), then rotation.

    The rotation error of E = R R_t^T is 2 tan(angle / 2) * axis (world axes; twice the Gibbs
    vector, 2 vee(E - E^T) / (1 + tr E)): smooth, zero only at the target (sin(angle) * axis
    would also vanish half a turn away), with derivative the angular Jacobian there.
    """
    p_t, R_t = _target(space, Y)
    E = R @ R_t.T
    skew_part = ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])
    rot = 2 * skew_part / (1 + ca.trace(E))
    full = ca.vertcat(p - p_t, rot)
    return ca.vertcat(*[full[i] for i in _TASK_ROWS[space]])


def _task_rates(space: str, dY: np.ndarray) -> np.ndarray:
    """Node velocities or accelerations (N, n) as task rows (N, k)."""
    if space == "planar":
        return np.column_stack([dY, np.zeros((dY.shape[0], 2))])
    return dY


def _random_configs(arm: Arm, count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = np.clip(arm.position_lower, -np.pi, np.pi)
    hi = np.clip(arm.position_upper, -np.pi, np.pi)
    return lo + (hi - lo) * rng.random((count, arm.nq))


@dataclass(frozen=True, eq=False)
class _Kit:
    """CasADi functions of the IK of one arm in one space (see :func:`inverse_kinematics`)."""

    U: np.ndarray            # (k, s) basis of the task rows the arm can move
    redundant: bool          # s < nq
    error: ca.Function       # (q, Y) -> e_full (k)
    error_r: ca.Function     # (q, Y) -> U^T e_full (s)
    jac_r: ca.Function       # (q) -> U^T J_task (s x nq)
    solve: ca.Function       # rootfinder, (x0, p) -> x
    rates: ca.Function       # (x, xd) -> (Gx, C): Gx xd' = rhs - C


@functools.lru_cache(maxsize=64)
def _kit(arm: Arm, space: str) -> _Kit:
    nq, rows = arm.nq, _TASK_ROWS[space]
    q, Y = ca.SX.sym("q", nq), ca.SX.sym("Y", _N[space])
    p, R = arm.fk(q)
    J_task = arm.jacobian(q)[list(rows), :]
    jac_task = ca.Function("J_task", [q], [J_task])
    stacked = np.hstack([np.asarray(jac_task(c)) for c in _random_configs(arm, 12)])
    Us, sv, _ = np.linalg.svd(stacked, full_matrices=False)
    s = int(np.sum(sv > 1e-9 * max(sv[0], 1.0)))
    if s > nq:
        raise ModelError(
            f"arm {arm.name!r}: its {nq} joints move {s} of the coordinates that the {space!r} "
            f"space constrains; it cannot follow a general node trajectory")
    U = Us[:, :s]
    Ud = ca.DM(U)
    e_full = _pose_error(space, p, R, Y)
    e_r = Ud.T @ e_full
    J_r = Ud.T @ J_task
    error = ca.Function(f"{arm.fk.name()}_ik_error", [q, Y], [e_full], ["q", "Y"], ["e"])
    error_r = ca.Function("ik_error_r", [q, Y], [e_r], ["q", "Y"], ["e"])
    jac_r = ca.Function("ik_jac_r", [q], [J_r], ["q"], ["J"])
    opts = {"abstol": 1e-13, "abstolStep": 1e-15, "max_iter": 30, "error_on_fail": False}
    if s == nq:
        G = ca.Function("ik_residual", [q, Y], [e_r])
        x, xd = q, ca.SX.sym("dq", nq)
        Gx = J_r
    else:
        # Redundant: q is the configuration nearest to q_ref on the task manifold, i.e. the KKT
        # point of min |q - q_ref|^2 / 2 s.t. e_r(q) = 0: q - q_ref + J_r^T lam = 0.
        lam, q_ref = ca.SX.sym("lam", s), ca.SX.sym("q_ref", nq)
        x = ca.vertcat(q, lam)
        stat = q - q_ref + J_r.T @ lam
        G = ca.Function("ik_residual", [x, ca.vertcat(Y, q_ref)], [ca.vertcat(stat, e_r)])
        xd = ca.SX.sym("xd", nq + s)
        Gx = ca.blockcat([[ca.SX.eye(nq) + ca.jacobian(J_r.T @ lam, q), J_r.T],
                          [J_r, ca.SX.zeros(s, s)]])
    solve = ca.rootfinder(f"{_function_name(arm.name)}_ik", "newton", G, opts)
    C = ca.jtimes(Gx @ xd, x, xd)
    rates = ca.Function("ik_rates", [x, xd], [Gx, C], ["x", "xd"], ["Gx", "C"])
    return _Kit(U=U, redundant=s < nq, error=error, error_r=error_r, jac_r=jac_r,
                solve=solve, rates=rates)


def _batch(f: ca.Function, *args: np.ndarray) -> list[np.ndarray]:
    """Evaluate ``f`` column-wise on (N, m) arrays; returns one (N, ...) array per output."""
    N = args[0].shape[0]
    outs = f.map(N)(*[a.T for a in args])
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    res = []
    for k, o in enumerate(outs):
        rows, cols = f.size1_out(k), f.size2_out(k)
        a = np.asarray(o).reshape(rows, N, cols)  # map() puts the N results side by side
        res.append(np.transpose(a, (1, 0, 2)) if cols > 1 else a[:, :, 0].T)
    return res


def _pose_residual(space: str, e: np.ndarray) -> np.ndarray:
    """Per-sample pose error from task errors (N, k): max of |position| (m) and angle (rad)."""
    npos = {"line": 1, "planar": 2, "spatial": 3}[space]
    pos = np.abs(e[:, :npos]).max(axis=1)
    if space == "line":
        return pos
    rot = 2 * np.arctan(np.linalg.norm(e[:, npos:], axis=1) / 2)  # angle, from 2 tan(angle/2)
    return np.maximum(pos, rot)


def forward_kinematics(arm: Arm, space: str, q) -> np.ndarray:
    """Node coordinates (N, n) of the configurations ``q`` (N, nq), in ``space``'s convention.

    ``line``: z; ``planar``: (x, z, theta) with theta from the node rotation (assumed a rotation
    about y); ``spatial``: (x, y, z, rotation vector).
    """
    _check_space(space)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    p, R = _batch(arm.fk, q)
    if space == "line":
        return p[:, 2:3]
    if space == "planar":
        return np.column_stack([p[:, 0], p[:, 2], np.arctan2(R[:, 0, 2], R[:, 0, 0])])
    return np.column_stack([p, np.array([np_matrix_to_rotvec(r) for r in R])])


class IKResult(NamedTuple):
    """Joint trajectories from :func:`inverse_kinematics`.

    Attributes
    ----------
    q, dq, ddq : numpy.ndarray, shape (N, nq)
        Joint positions (rad or m), velocities and accelerations.
    residual : float
        Largest pose error over all samples: position (m) or rotation angle (rad), whichever
        is larger, including the rows the arm cannot move (e.g. in-plane rotation).
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    residual: float


def _sigma_min(kit: _Kit, q: np.ndarray) -> np.ndarray:
    (J,) = _batch(kit.jac_r, q)
    J = J.reshape(q.shape[0], -1, q.shape[1])
    return np.linalg.svd(J, compute_uv=False).min(axis=1)


def _out_of_reach(arm: Arm, t: float, sigma: float, err: float) -> ModelError:
    return ModelError(
        f"arm {arm.name!r}: inverse kinematics failed at t = {t:.6g} s: pose error {err:.3g} "
        f"(m/rad), smallest singular value of the task Jacobian {sigma:.3g}: the target is out "
        f"of reach or the arm is at a singularity")


def _first_sample(arm: Arm, kit: _Kit, Y0: np.ndarray, q0: np.ndarray, tol: float):
    """Levenberg-Marquardt from ``q0`` onto the task manifold at one sample.

    Steps are capped at 0.3 (rad or m) so that a far guess does not wander off into another
    branch; revolute angles end within half a turn of the reference configuration.
    """
    q, mu = q0.copy(), 1e-3
    e = np.asarray(kit.error_r(q, Y0)).ravel()
    for _ in range(300):
        if np.abs(e).max() < tol * 1e-3:
            break
        J = np.asarray(kit.jac_r(q))
        step = np.linalg.solve(J.T @ J + mu * np.eye(arm.nq), -J.T @ e)
        q_new = q + step * min(1.0, 0.3 / max(np.abs(step).max(), 1e-300))
        e_new = np.asarray(kit.error_r(q_new, Y0)).ravel()
        if np.linalg.norm(e_new) < np.linalg.norm(e):
            q, e, mu = q_new, e_new, max(mu / 10, 1e-12)
        else:
            mu *= 10
            if mu > 1e8:
                break
    revolute = ~np.asarray(arm.prismatic)
    ref = arm.q_reference
    q[revolute] = ref[revolute] + (q[revolute] - ref[revolute] + np.pi) % (2 * np.pi) - np.pi
    return q


def inverse_kinematics(arm: Arm, space: str, t, Y, dY, ddY, *, tol: float = 1e-9,
                       sigma_tol: float = 1e-6) -> IKResult:
    """Joint trajectories that put the arm's node frame on a node trajectory (eq. 258).

    Parameters
    ----------
    arm : Arm
    space : {"line", "planar", "spatial"}
    t : array_like, shape (N,)
        Times, s (for messages).
    Y, dY, ddY : array_like, shape (N, n)
        Node coordinates and their rates in ``space``'s convention (module docstring).
    tol : float, optional
        Largest admissible pose error, m or rad.
    sigma_tol : float, optional
        Smallest admissible singular value of the task Jacobian (m or rad per rad or m).

    Returns
    -------
    IKResult
        ``(q, dq, ddq, residual)``.

    Raises
    ------
    ModelError
        The target is out of reach (pose error above ``tol``) or the task Jacobian is singular
        at some sample; the message names the arm, the time and the smallest singular value.

    Notes
    -----
    Positions are solved sample by sample with Newton's method (a CasADi rootfinder run by
    ``mapaccum``, each sample warm-started at the previous one; the first from ``q_guess`` by
    Levenberg-Marquardt).  Only the task rows the arm can move are solved for (found from the
    Jacobian's column space at random configurations; a planar arm in ``planar`` cannot rotate
    about x or z, so those rows are checked, not solved).

    Velocities and accelerations follow from ``J dq = dY`` and ``J ddq = ddY - dJ dq``.

    **Redundancy rule.**  When the arm has more joints than movable task rows (e.g. a 3R arm in
    ``line``), q(t) is the configuration nearest to ``q_ref`` (``q_guess``, else the mid-point
    of the joint limits) on the task manifold: the KKT point of ``min |q - q_ref|^2 / 2``
    subject to the task, i.e. ``q - q_ref + J^T lam = 0``.  dq and ddq are the exact time
    derivatives of that q(t) (the KKT system differentiated once and twice), so they are
    consistent with q; dq is the minimum-norm solution of J dq = dY corrected by the
    null-space motion that keeps q nearest to q_ref.
    """
    _check_space(space)
    n = _N[space]
    t = np.asarray(t, dtype=float).ravel()
    Y, dY, ddY = (np.asarray(a, dtype=float) for a in (Y, dY, ddY))
    Y, dY, ddY = (a[:, None] if a.ndim == 1 else a for a in (Y, dY, ddY))
    for label, a in (("Y", Y), ("dY", dY), ("ddY", ddY)):
        if a.shape != (len(t), n):
            raise ValueError(f"{label}: expected shape ({len(t)}, {n}) for space {space!r}, "
                             f"got {a.shape}")
    kit = _kit(arm, space)
    N, nq = len(t), arm.nq
    q_ref = arm.q_reference
    q_start = arm.q_guess if arm.q_guess is not None else q_ref

    def params(k0: int, k1: int) -> np.ndarray:
        P = Y[k0:k1]
        return np.hstack([P, np.tile(q_ref, (k1 - k0, 1))]) if kit.redundant else P

    def initial(q: np.ndarray) -> np.ndarray:
        if not kit.redundant:
            return q
        J = np.asarray(kit.jac_r(q))
        lam = np.linalg.lstsq(J.T, -(q - q_ref), rcond=None)[0]
        return np.concatenate([q, lam])

    X = np.empty((N, nq + (kit.U.shape[1] if kit.redundant else 0)))
    k = 0
    x_prev = initial(_first_sample(arm, kit, Y[0], q_start, tol))
    while k < N:
        acc = kit.solve.mapaccum(N - k)
        X[k:] = np.asarray(acc(x_prev, params(k, N).T)).T
        (e,) = _batch(kit.error, X[k:, :nq], Y[k:])
        bad = np.flatnonzero(~(_pose_residual(space, e) <= tol))
        if bad.size == 0:
            break
        # A sample that Newton did not reach from its predecessor: restart there by LM.
        k_bad = k + int(bad[0])
        q_seed = X[k_bad - 1, :nq] if k_bad > 0 else q_start
        x_retry = initial(_first_sample(arm, kit, Y[k_bad], q_seed, tol))
        x_retry = np.asarray(kit.solve(x_retry, params(k_bad, k_bad + 1).T)).ravel()
        (e1,) = _batch(kit.error, x_retry[None, :nq], Y[k_bad:k_bad + 1])
        err = float(_pose_residual(space, e1)[0])
        if not err <= tol:
            sigma = float(_sigma_min(kit, x_retry[None, :nq])[0])
            raise _out_of_reach(arm, t[k_bad], sigma, err)
        X[k_bad], x_prev, k = x_retry, x_retry, k_bad + 1

    q = X[:, :nq]
    sigma = _sigma_min(kit, q)
    low = np.flatnonzero(sigma < sigma_tol)
    if low.size:
        raise ModelError(
            f"arm {arm.name!r}: singular task Jacobian at t = {t[low[0]]:.6g} s (smallest "
            f"singular value {sigma[low[0]]:.3g} < {sigma_tol:g})")
    (e,) = _batch(kit.error, q, Y)
    residual = float(_pose_residual(space, e).max())

    U = kit.U
    v_r = _task_rates(space, dY) @ U
    a_r = _task_rates(space, ddY) @ U
    zeros = np.zeros((N, X.shape[1] - v_r.shape[1]))
    rhs_v = np.hstack([zeros, v_r]) if kit.redundant else v_r
    Gx, _ = _batch(kit.rates, X, np.zeros_like(X))
    Gx = Gx.reshape(N, X.shape[1], X.shape[1])
    Xd = np.linalg.solve(Gx, rhs_v[..., None])[..., 0]
    _, C = _batch(kit.rates, X, Xd)
    rhs_a = (np.hstack([zeros, a_r]) if kit.redundant else a_r) - C
    Xdd = np.linalg.solve(Gx, rhs_a[..., None])[..., 0]
    return IKResult(q=q.copy(), dq=Xd[:, :nq].copy(), ddq=Xdd[:, :nq].copy(), residual=residual)


# --------------------------------------------------------------------------- torques

def wrench_from_coords(space: str, F) -> np.ndarray:
    """Contact forces (N, n) in ``space``'s coordinates as world wrenches (N, 6) (force; moment).

    ``line``: F_z; ``planar``: (F_x, F_z, M_y); ``spatial``: (F_x, F_y, F_z, M_x, M_y, M_z).
    """
    _check_space(space)
    F = np.atleast_2d(np.asarray(F, dtype=float))
    if F.shape[1] != _N[space]:
        raise ValueError(f"F: expected {_N[space]} columns for space {space!r}, got {F.shape[1]}")
    W = np.zeros((F.shape[0], 6))
    W[:, list(_TASK_ROWS[space][:_N[space]])] = F
    return W


def _check_joint_arrays(arm: Arm, **arrays) -> int:
    N = None
    for label, a in arrays.items():
        if a.ndim != 2 or a.shape[1] != arm.nq or (N is not None and a.shape[0] != N):
            raise ValueError(f"{label}: expected shape (N, {arm.nq}) for arm {arm.name!r}, "
                             f"got {a.shape}")
        N = a.shape[0]
    return N


def joint_torques(arm: Arm, q, dq, ddq, F) -> np.ndarray:
    """Driving torques (259) through the bridge's RNEA with the tool wrench.

    Parameters
    ----------
    arm : Arm
    q, dq, ddq : array_like, shape (N, nq)
        Joint positions (rad or m), velocities and accelerations.
    F : array_like, shape (N, 6)
        World wrench (N; N*m) that the contact applies to the elastic network at the node
        origin (see :func:`wrench_from_coords`).

    Returns
    -------
    numpy.ndarray, shape (N, nq)
        tau = H(q) ddq + h(q, dq) + J^T F, N*m or N.
    """
    q, dq, ddq, F = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, dq, ddq, F))
    N = _check_joint_arrays(arm, q=q, dq=dq, ddq=ddq)
    if F.shape != (N, 6):
        raise ValueError(f"F: expected shape ({N}, 6), got {F.shape}")
    return _batch(arm.torque, q, dq, ddq, F)[0]


def joint_torques_transpose(arm: Arm, q, dq, ddq, F) -> np.ndarray:
    """The same torques by another route: RNEA without wrench plus J^T F (node Jacobian)."""
    q, dq, ddq, F = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, dq, ddq, F))
    _check_joint_arrays(arm, q=q, dq=dq, ddq=ddq)
    (tau,) = _batch(arm.rnea, q, dq, ddq)
    (J,) = _batch(arm.jacobian, q)
    J = J.reshape(q.shape[0], 6, arm.nq)
    return tau + np.einsum("nij,ni->nj", J, F)


def joint_columns(arm: Arm, q, dq, ddq, tau) -> tuple[OrderedDict, dict]:
    """Nominal columns ``q.<arm>.<joint>``, ``dq.``, ``ddq.``, ``tau.`` and their units.

    Returns
    -------
    columns : OrderedDict of str to numpy.ndarray, shape (N,)
        All q columns, then dq, ddq, tau, joints in URDF order.
    units : dict of str to str
        m, m/s, m/s^2, N for prismatic joints; rad, rad/s, rad/s^2, N*m for revolute ones.
    """
    arrays = {k: np.atleast_2d(np.asarray(a, dtype=float))
              for k, a in (("q", q), ("dq", dq), ("ddq", ddq), ("tau", tau))}
    _check_joint_arrays(arm, **arrays)
    units_of = {"q": ("rad", "m"), "dq": ("rad/s", "m/s"), "ddq": ("rad/s^2", "m/s^2"),
                "tau": ("N*m", "N")}
    columns, units = OrderedDict(), {}
    for kind, a in arrays.items():
        for j, joint in enumerate(arm.joint_names):
            name = f"{kind}.{arm.name}.{joint}"
            columns[name] = a[:, j].copy()
            units[name] = units_of[kind][int(arm.prismatic[j])]
    return columns, units


def joint_nominal_columns(spec, nominal) -> tuple[OrderedDict, dict, dict]:
    """IK (258) and torques (259) for every contact of ``spec`` that has an arm.

    Returns
    -------
    columns, units : as :func:`joint_columns`, all arms concatenated.
    residuals : dict of str to float
        ``ik.<arm>``: largest pose error (m or rad); ``torque_check.<arm>``: largest
        difference (N*m or N) between the RNEA-with-wrench torques and RNEA + J^T F.
    """
    columns, units, residuals = OrderedDict(), {}, {}
    for i, contact in enumerate(spec.contacts):
        if contact.arm is None:
            continue
        arm = load_arm(contact.name, contact.arm, spec.base_dir, gravity=spec.gravity,
                       yaml_path=f"contacts[{i}].arm")
        ik = inverse_kinematics(arm, spec.space, nominal.t, nominal.block("Y", contact.name),
                                nominal.block("dY", contact.name),
                                nominal.block("ddY", contact.name))
        W = wrench_from_coords(spec.space, nominal.block("F", contact.name))
        tau = joint_torques(arm, ik.q, ik.dq, ik.ddq, W)
        check = joint_torques_transpose(arm, ik.q, ik.dq, ik.ddq, W)
        cols, us = joint_columns(arm, ik.q, ik.dq, ik.ddq, tau)
        columns.update(cols)
        units.update(us)
        residuals[f"ik.{arm.name}"] = ik.residual
        residuals[f"torque_check.{arm.name}"] = float(np.abs(tau - check).max())
    return columns, units, residuals
