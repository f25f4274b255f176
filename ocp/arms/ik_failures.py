"""The errors of :func:`ocp.arms.ik_qp.inverse_kinematics_qp`, one text for both of its paths.

The reference path (Python, per sample) and the compiled kernel (:mod:`ocp.arms.ik_kernel`)
detect the same failures from the same data; these functions turn that data into the
:class:`~ocp.errors.ModelError` the caller sees, so that the two paths cannot word them apart.
"""
from __future__ import annotations

import numpy as np

from ocp.arms.model import Arm
from ocp.errors import ModelError


def blocked(arm: Arm, t: float, err: float, q, lo, hi, z) -> ModelError:
    """The error of a sample the bounds keep from its target, naming the binding limit."""
    at_lo, at_hi = q <= lo + 1e-9, q >= hi - 1e-9
    held = np.flatnonzero(at_lo | at_hi)
    if held.size == 0:
        return ModelError(
            f"arm {arm.name!r}: inverse kinematics failed at t = {t:.6g} s: pose error "
            f"{err:.3g} (m/rad) with no joint limit active: the target is out of reach or the "
            f"arm is at a singularity")
    j = int(held[np.argmax(np.abs(z[held]))])
    side = "lower" if at_lo[j] else "upper"
    bound = lo[j] if at_lo[j] else hi[j]
    limit = arm.position_lower[j] if side == "lower" else arm.position_upper[j]
    unit = "m" if arm.prismatic[j] else "rad"
    kind = f"position {side} limit {limit:.6g}" if np.isclose(bound, limit, atol=1e-12) else \
        f"velocity limit {arm.velocity_limit[j]:.6g} {unit}/s"
    return ModelError(
        f"arm {arm.name!r}: inverse kinematics blocked at t = {t:.6g} s: joint "
        f"{arm.joint_names[j]!r} is held at its {kind} (q = {q[j]:.6g} {unit}); pose error "
        f"{err:.3g} (m/rad) remains")


def position_failure(arm: Arm, t: float, err: float, tol: float, polish_tol: float,
                     q, lo, hi, z) -> ModelError:
    """A sample whose Newton QPs did not close after Levenberg-Marquardt reached ``q`` (pose
    error ``err``, the last step's box multipliers ``z`` within the bounds ``lo``, ``hi``)."""
    if err <= tol:
        return ModelError(
            f"arm {arm.name!r}: inverse kinematics at t = {t:.6g} s: the target "
            f"is reached (pose error {err:.3g} m/rad) but the posture iterations "
            f"did not converge to {polish_tol:g}")
    return blocked(arm, t, err, q, lo, hi, z)


def check_pose_errors(arm: Arm, t, residuals, tol: float) -> None:
    """ModelError at the first sample whose pose error (m or rad) exceeds ``tol``."""
    bad = np.flatnonzero(~(residuals <= tol))
    if bad.size:
        k = int(bad[0])
        raise ModelError(f"arm {arm.name!r}: inverse kinematics failed at t = {t[k]:.6g} s: pose "
                         f"error {residuals[k]:.3g} (m/rad) in rows the arm cannot move")


def singular(arm: Arm, t: float, sigma: float, sigma_tol: float) -> ModelError:
    """The error of a sample whose task Jacobian's smallest singular value is below ``sigma_tol``."""
    return ModelError(f"arm {arm.name!r}: singular task Jacobian at t = {t:.6g} s "
                      f"(smallest singular value {sigma:.3g} < {sigma_tol:g})")


def too_fast(arm: Arm, t: float, wanted, vmax) -> ModelError:
    """The error of a sample whose joint rates ``wanted`` exceed the velocity limits ``vmax``."""
    j = int(np.argmax(np.abs(wanted) / vmax))
    return ModelError(
        f"arm {arm.name!r}: joint velocities blocked at t = {t:.6g} s: joint "
        f"{arm.joint_names[j]!r} would exceed its velocity limit {vmax[j]:.6g} "
        f"{'m' if arm.prismatic[j] else 'rad'}/s")
