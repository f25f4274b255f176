"""Pinocchio's rigid-body algorithms as CasADi ``Function`` objects.

The compiled extension ``ocp._pinbridge`` (``src/``) instantiates Pinocchio's templated
algorithms with ``casadi::SX``.  It parses URDF text, runs the algorithms on SX symbols and
returns each result as a serialized ``casadi.Function``; this module deserializes them.  The
functions are plain SX expression graphs, so they can be evaluated numerically, differentiated
and embedded in an NLP like any other CasADi expression.

The extension is compiled against the C++ headers and libraries of one exact casadi version and
one exact Pinocchio version; it must run with the same ones.  That is checked at import time.

Conventions (Pinocchio's): the world frame is the URDF root link's frame; gravity is
``gravity`` in that frame (default (0, 0, -9.81) m/s^2); Jacobians are LOCAL_WORLD_ALIGNED
(the frame's origin, the root frame's axes), rows (linear; angular).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ocp.core import caches

__all__ = ["ArmFunctions", "build_functions", "compiled_versions", "running_versions"]


def _check_versions(compiled: dict[str, str], running: dict[str, str]) -> None:
    """Raise ``ImportError`` unless every library runs at the version it was compiled against.

    Parameters
    ----------
    compiled, running : dict of str to str
        Library name -> version string, as baked into the extension and as imported now.

    Raises
    ------
    ImportError
        Naming each mismatching library with both versions.
    """
    bad = [
        f"{name} {compiled[name]} (compiled against) != {running.get(name, 'missing')} (running)"
        for name in sorted(compiled)
        if running.get(name) != compiled[name]
    ]
    if bad:
        raise ImportError(
            "ocp._pinbridge was built against other library versions than the ones installed: "
            + "; ".join(bad)
            + ". Reinstall the package (pip install --force-reinstall --no-build-isolation .) "
            "with the versions pinned in pyproject.toml."
        )


def running_versions() -> dict[str, str]:
    """Versions of casadi and Pinocchio in this interpreter.

    Returns
    -------
    dict of str to str
        ``{"casadi": ..., "pinocchio": ...}``; Pinocchio's is that of the installed
        ``libpinocchio`` distribution (the C++ library the extension links), read without
        importing the ``pinocchio`` Python module.
    """
    from importlib import metadata

    try:
        pin_version = metadata.version("libpinocchio")
    except metadata.PackageNotFoundError:
        pin_version = "missing"
    return {"casadi": ca.__version__, "pinocchio": pin_version}


from ocp import _pinbridge  # noqa: E402  (after the helpers, which are testable without it)


def compiled_versions() -> dict[str, str]:
    """Versions of casadi and Pinocchio that ``ocp._pinbridge`` was compiled against."""
    return {"casadi": _pinbridge.casadi_version, "pinocchio": _pinbridge.pinocchio_version}


_check_versions(compiled_versions(), running_versions())


@dataclass(frozen=True)
class ArmFunctions:
    """The bridge's CasADi functions for one URDF and one tool frame.

    Attributes
    ----------
    name : str
        The URDF robot name.
    frame : str
        The tool frame.
    nq : int
        Number of joint coordinates (== number of joint velocities).
    joint_names : tuple of str
        Joint names, in the order of q.
    prismatic : tuple of bool
        Per joint: True for a prismatic joint (q in m, tau in N), False for a revolute one
        (rad, N*m).
    position_lower, position_upper : tuple of float
        URDF joint position limits, rad or m.
    velocity, effort : tuple of float
        URDF joint velocity (rad/s or m/s) and effort (N*m or N) limits.
    frame_placement : casadi.Function
        ``(q) -> (p[3] m, R[3x3])``: the tool frame in the root frame.
    frame_jacobian : casadi.Function
        ``(q) -> J[6 x nq]``: LOCAL_WORLD_ALIGNED, rows (v m/s; omega rad/s) per unit q-dot.
    rnea : casadi.Function
        ``(q, v, a) -> tau``: inverse dynamics, N*m or N.
    rnea_wrench : casadi.Function
        ``(q, v, a, w) -> tau``: inverse dynamics with the wrench ``w = (force N; moment N*m)``
        applied TO the robot at the tool frame origin, in root-frame axes:
        ``tau = rnea(q, v, a) - J^T w``.
    aba : casadi.Function
        ``(q, v, tau) -> a``: forward dynamics.
    crba : casadi.Function
        ``(q) -> M[nq x nq]``: joint-space inertia matrix, both triangles filled.
    gravity : tuple of float
        Gravity in the root frame, m/s^2.
    """

    name: str
    frame: str
    nq: int
    joint_names: tuple[str, ...]
    prismatic: tuple[bool, ...]
    position_lower: tuple[float, ...]
    position_upper: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]
    frame_placement: ca.Function
    frame_jacobian: ca.Function
    rnea: ca.Function
    rnea_wrench: ca.Function
    aba: ca.Function
    crba: ca.Function
    gravity: tuple[float, float, float]


_FUNCTIONS = ("frame_placement", "frame_jacobian", "rnea", "rnea_wrench", "aba", "crba")
_FUNCTIONS_OF = caches.cache("bridge.arm_functions", 32)  # (SHA-256 of the URDF, frame, gravity) -> ArmFunctions


def build_functions(
    urdf_xml: str, frame: str, gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
) -> ArmFunctions:
    """Build (or fetch from the cache) the CasADi functions of a URDF arm.

    Parameters
    ----------
    urdf_xml : str
        The URDF document's text (not a path).  Meshes are ignored.
    frame : str
        Name of the tool frame (a link, joint or fixed-joint frame of the URDF).
    gravity : tuple of 3 float, optional
        Gravity in the URDF root frame, m/s^2.

    Returns
    -------
    ArmFunctions
        Cached by (SHA-256 of the text, frame, gravity).

    Raises
    ------
    ValueError
        Malformed URDF, unknown frame, no moving joint, or a joint other than revolute or
        prismatic (continuous, floating, planar, mimic: nq != nv or unsupported type).
    """
    if not isinstance(urdf_xml, str) or not isinstance(frame, str):
        raise ValueError("build_functions expects the URDF text and the frame name as str")
    g = tuple(float(x) for x in gravity)
    if len(g) != 3:
        raise ValueError(f"gravity must have 3 components, got {len(g)}")
    key = (caches.text_digest(urdf_xml), frame, g)
    hit = _FUNCTIONS_OF.get(key)
    if hit is not None:
        return hit
    raw = _pinbridge.build(urdf_xml, frame, list(g))
    funcs = {name: ca.Function.deserialize(raw[name]) for name in _FUNCTIONS}
    result = ArmFunctions(
        name=raw["name"],
        frame=frame,
        nq=int(raw["nq"]),
        joint_names=tuple(raw["joint_names"]),
        prismatic=tuple(t.startswith("JointModelP") for t in raw["joint_types"]),
        position_lower=tuple(raw["position_lower"]),
        position_upper=tuple(raw["position_upper"]),
        velocity=tuple(raw["velocity"]),
        effort=tuple(raw["effort"]),
        gravity=g,
        **funcs,
    )
    _FUNCTIONS_OF.put(key, result)
    return result
