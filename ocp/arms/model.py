"""The arm model: a manipulator from URDF, its limits, and its node-frame functions.

Each contact may carry an arm (``ArmSpec``: URDF file or robot name, tool frame, base placement,
tool offset, optional IK guess and limit overrides).  :func:`load_arm` turns it into an :class:`Arm`, whose
CasADi functions (from :mod:`ocp.arms.bridge`, i.e. Pinocchio on ``casadi::SX``) are composed with
the base placement and the tool offset, so they give the *node* frame in the *world* and stay
symbolic for use inside an NLP.

Contact forces ``F`` are the world wrench (force, then moment, at the node origin) that the
contact applies to the elastic network.  The tool receives -F, so (259)
``tau = H(q) ddq + h(q, dq) + J^T F`` with J the node frame's Jacobian in world axes.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ocp.core import caches
from ocp.arms.bridge import ArmFunctions, build_functions
from ocp.errors import SpecError
from ocp.core.maps import evaluate
from ocp.core.rotations import np_rpy_to_matrix

__all__ = ["Arm", "check_arm_spec", "load_arm", "batch", "function_name"]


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
    urdf : ocp.arms.robots.ArmUrdf or None
        Where its URDF came from (the file, and the robot of the set when the spec names one):
        what draws the arm (its meshes) or hands it to another engine reads the same file.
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
    urdf: Any = field(default=None, repr=False)  # ocp.arms.robots.ArmUrdf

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


def function_name(name: str) -> str:
    """A CasADi-safe identifier made from an arm name."""
    out = "".join(c if c.isalnum() else "_" for c in name)
    return out if out[:1].isalpha() else f"arm_{out}"


def _urdf_of(arm_spec, base_dir, yaml_path: str):
    """The :class:`~ocp.arms.robots.ArmUrdf` of an arm spec (its file or the robot set's)."""
    from ocp.arms.robots import arm_urdf  # the one map from an arm spec to its URDF (file or robot set)

    return arm_urdf(arm_spec, base_dir, yaml_path)


def _read_urdf(arm_spec, base_dir, yaml_path: str) -> tuple[str, str]:
    """The URDF text of an arm spec and the YAML path of its ``urdf`` or ``robot`` key."""
    src = _urdf_of(arm_spec, base_dir, yaml_path)
    return src.text(), src.yaml_path


def _bridge(arm_spec, base_dir, yaml_path: str, gravity: float) -> ArmFunctions:
    xml, where_urdf = _read_urdf(arm_spec, base_dir, yaml_path)
    Rb, _ = _placement(_get(arm_spec, "base"))
    g_root = Rb.T @ np.array([0.0, 0.0, -float(gravity)])
    frame = str(_get(arm_spec, "frame"))
    try:
        return build_functions(xml, frame, tuple(g_root))
    except ValueError as exc:
        frame_error = "no frame named" in str(exc) or "Several frames match" in str(exc)
        where = f"{yaml_path}.frame" if frame_error else where_urdf
        raise SpecError(where, str(exc)) from None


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
        The spec file's folder (``urdf`` is relative to it; ``robot`` names an arm of the set,
        :mod:`ocp.arms.robots`).
    yaml_path : str
        Dotted YAML path of the arm entry, e.g. ``contacts[0].arm``.
    gravity : float, optional
        m/s^2 along -z (only used to build the functions, which are cached).

    Raises
    ------
    SpecError
        Both or neither of ``urdf`` and ``robot``, an unknown robot, missing URDF file,
        malformed URDF or unsupported joints, unknown frame, limit or ``q_guess`` vectors of the
        wrong length, inconsistent limits.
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
    # the same functions (cached by the URDF text, frame and gravity) and the same numbers: the
    # same Arm, so that what is cached per arm (its inverse-kinematics kit, its maps) is reused.
    # f is the one object of its URDF content (ocp.arms.bridge), held here so that its id is not reused;
    # the file itself is part of the key, as the arm names it (its meshes are found beside it).
    urdf = _urdf_of(arm_spec, base_dir, yaml_path)
    key = (name, id(f), _spec_key(arm_spec), str(urdf.path))
    hit = _ARMS.get(key)
    if hit is not None and hit[0] is f:
        return hit[1]
    arm = _new_arm(name, arm_spec, f, limits, urdf)
    _ARMS.put(key, (f, arm))
    return arm


_ARMS = caches.cache("arms.arms", 64)  # (name, id of its ArmFunctions, arm spec, URDF file) -> (ArmFunctions, Arm)


def _spec_key(arm_spec) -> str:
    data = arm_spec if isinstance(arm_spec, dict) else arm_spec.model_dump(mode="json")
    return json.dumps(data, sort_keys=True, default=repr)


def _new_arm(name: str, arm_spec, f: ArmFunctions, limits: dict, urdf=None) -> Arm:
    Rb, pb = _placement(_get(arm_spec, "base"))
    Ro, po = _placement(_get(arm_spec, "tool_offset"))
    q_guess = _get(arm_spec, "q_guess")
    funcs = _compose(function_name(name), f, Rb, pb, Ro, po)
    return Arm(
        name=name, nq=f.nq, joint_names=f.joint_names, prismatic=f.prismatic,
        position_lower=limits["position_lower"], position_upper=limits["position_upper"],
        velocity_limit=limits["velocity"], effort_limit=limits["effort"],
        base_rotation=Rb, base_translation=pb, tool_rotation=Ro, tool_translation=po,
        q_guess=None if q_guess is None else np.asarray(q_guess, dtype=float),
        bridge=f, urdf=urdf, **funcs,
    )


def batch(f: ca.Function, *args: np.ndarray) -> list[np.ndarray]:
    """Evaluate ``f`` column-wise on (N, m) arrays; returns one (N, ...) array per output."""
    N = args[0].shape[0]
    outs = evaluate(f, N, *[a.T for a in args])  # the map made once per function and size
    res = []
    for k, o in enumerate(outs):
        rows, cols = f.size1_out(k), f.size2_out(k)
        a = o.reshape(rows, N, cols)  # map() puts the N results side by side
        res.append(np.transpose(a, (1, 0, 2)) if cols > 1 else a[:, :, 0].T)
    return res
