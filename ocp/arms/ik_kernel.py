"""The compiled arm kernel of :func:`ocp.arms.ik_qp.inverse_kinematics_qp`: all samples of one arm
in one call.

``ocp._pinbridge.IKKernel`` (src/ik_kernel.cpp) runs the per-sample loop of the reference path
in C++: the Newton QPs of the posture problem with the margin barrier, Levenberg-Marquardt where
they do not close, the velocity QP and the KKT solves of the rates.  It evaluates the same CasADi
functions of the pose task (:class:`ocp.arms.ik_qp._PoseRows`, passed serialized and deserialized
once per task), solves the same proxsuite QPs with the same settings and warm starts, and so
gives the reference path's joints to round-off.  It raises nothing: this module reads its status
and raises the reference path's errors (:mod:`ocp.arms.ik_failures`) from its data.
"""
from __future__ import annotations

import numpy as np

from ocp import _pinbridge
from ocp.arms.ik import IKResult, _pose_residual
from ocp.arms.ik_failures import check_pose_errors, position_failure, singular, too_fast
from ocp.arms.model import Arm
from ocp.core import caches
from ocp.core.space import Space

__all__ = ["kernel_inverse_kinematics"]

_OK, _POSITION_FAILED, _RATES_QP_FAILED, _RATES_TOO_FAST = 0, 1, 2, 3  # IKKernel.solve's status


@caches.memoize("arms.ik_kernels", 64)
def _kernel(task) -> _pinbridge.IKKernel:
    """The kernel of one pose task (an ``ik_qp._PoseRows``, cached there per arm and space)."""
    return _pinbridge.IKKernel(task.error.serialize(), task.newton.serialize(),
                               task.hessian.serialize(), task.rates.serialize())


def kernel_inverse_kinematics(arm: Arm, space: Space, task, margin, q_ref, q0, bounds, t, Y,
                              v_r, a_r, *, tol: float, sigma_tol: float,
                              polish_tol: float) -> IKResult:
    """The joints of :func:`~ocp.arms.ik_qp.inverse_kinematics_qp` by the compiled kernel.

    ``task``: the arm's ``_PoseRows``; ``margin``: its ``_Margin``; ``q0``: the first sample's
    start; ``bounds``: (lower, upper, vmax), +-1e20 where absent; ``v_r``, ``a_r``: the task rates
    in the movable rows (N, s).  Raises the reference path's ModelError where it would.
    """
    lower, upper, vmax = bounds
    out = _kernel(task).solve(t, Y, v_r, a_r, q0, q_ref, lower, upper, vmax, margin.lower,
                              margin.upper, margin.delta, tol, polish_tol)
    status = out["status"]
    if status == _POSITION_FAILED:
        k = out["k"]
        e = np.asarray(task.error(out["q"], Y[k])[0]).ravel()
        err = float(_pose_residual(space, e[None, :])[0])
        raise position_failure(arm, t[k], err, tol, polish_tol, out["q"], out["lo"], out["hi"],
                               out["z"])
    residuals = _pose_residual(space, out["E"])
    check_pose_errors(arm, t, residuals, tol)
    J = out["J"].reshape(len(t), v_r.shape[1], arm.nq)
    sigma = np.linalg.svd(J, compute_uv=False).min(axis=1)
    low = np.flatnonzero(sigma < sigma_tol)
    if low.size:
        raise singular(arm, t[low[0]], sigma[low[0]], sigma_tol)
    if status == _RATES_QP_FAILED:
        k = out["k"]
        raise too_fast(arm, t[k], np.linalg.lstsq(J[k], v_r[k], rcond=None)[0], vmax)
    if status == _RATES_TOO_FAST:
        raise too_fast(arm, t[out["k"]], out["wanted"], vmax)
    return IKResult(q=out["q"], dq=out["dq"], ddq=out["ddq"], residual=float(residuals.max()))
