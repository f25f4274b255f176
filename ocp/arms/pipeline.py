"""The arms in the pipeline: IK (258) and torques (259) of every arm of a system, as nominal columns."""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

from ocp.core import progress
from ocp.errors import ModelError
from ocp.core.space import Space
from ocp.arms.ik import IKResult, inverse_kinematics_if
from ocp.arms.barrier import MARGIN, within_margins
from ocp.arms.ik_qp import inverse_kinematics_qp
from ocp.arms.model import Arm
from ocp.arms.torques import check_joint_arrays, joint_torques, joint_torques_transpose, wrench_from_coords

__all__ = ["joint_columns", "joint_nominal_columns", "limited_inverse_kinematics", "limit_violation"]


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
    check_joint_arrays(arm, **arrays)
    units_of = {"q": ("rad", "m"), "dq": ("rad/s", "m/s"), "ddq": ("rad/s^2", "m/s^2"),
                "tau": ("N*m", "N")}
    columns, units = OrderedDict(), {}
    for kind, a in arrays.items():
        for j, joint in enumerate(arm.joint_names):
            name = f"{kind}.{arm.name}.{joint}"
            columns[name] = a[:, j].copy()
            units[name] = units_of[kind][int(arm.prismatic[j])]
    return columns, units


def limit_violation(arm: Arm, q, dq) -> float:
    """Largest excess (rad or m, rad/s or m/s) of ``q`` (N, nq) over the position limits and of
    ``dq`` over the velocity limits; 0 inside them."""
    q, dq = np.atleast_2d(q), np.atleast_2d(dq)
    over = np.maximum(np.maximum(arm.position_lower - q, q - arm.position_upper), 0.0)
    vmax = np.where(np.isfinite(arm.velocity_limit) & (arm.velocity_limit > 0), arm.velocity_limit, np.inf)
    return float(max(over.max(initial=0.0), np.maximum(np.abs(dq) - vmax, 0.0).max(initial=0.0)))


def limited_inverse_kinematics(arm: Arm, space: str | Space, t, Y, dY, ddY, **kw) -> tuple[IKResult, str]:
    """IK (258) within the joint limits: the unconstrained IK, replaced where it needs to be.

    :func:`~ocp.arms.inverse_kinematics` runs first (Newton, faster than the QP IK:
    benchmarks/RESULTS.md, "Measurements behind the code's choices"); where its joints enter the
    margin of a position limit (``margin``, a fraction of the range, where the QP IK's barrier
    acts) or leave a velocity limit, or it fails (a redundant arm whose posture-nearest branch
    is out of reach), :func:`~ocp.arms.ik_qp.inverse_kinematics_qp`
    solves the trajectory again (the margins are checked on the Newton positions, so that their
    rates are computed only when they are kept).  Outside the margins the two give the same
    solution (to 1e-10), so the result does not depend on which one ran.

    Returns
    -------
    ik : IKResult
    route : {"newton", "qp"}
        Which inverse kinematics produced ``ik``.
    """
    margin = kw.pop("margin", MARGIN)
    try:
        # the margins are checked on the Newton positions before their rates are computed
        ik = inverse_kinematics_if(arm, space, t, Y, dY, ddY, lambda q: within_margins(arm, q, margin), **kw)
        if ik is not None and limit_violation(arm, ik.q, ik.dq) <= 1e-12:
            return ik, "newton"
    except ModelError:
        pass  # the QP IK reports its own, more specific, failure
    return inverse_kinematics_qp(arm, space, t, Y, dY, ddY, margin=margin, **kw), "qp"


def joint_nominal_columns(system, nominal) -> tuple[OrderedDict, dict, dict]:
    """IK (258) and torques (259) for every contact of ``system`` that has an arm.

    ``system`` is an :class:`ocp.model.system.System` (its ``arms``, loaded once, in the spec's
    contact order ``armed``, and its ``space``); this layer does not import it.

    Returns
    -------
    columns, units : as :func:`joint_columns`, all arms concatenated.
    residuals : dict of str to float
        ``ik.<arm>``: largest pose error (m or rad); ``torque_check.<arm>``: largest
        difference (N*m or N) between the RNEA-with-wrench torques and RNEA + J^T F;
        ``joint_limit.<arm>``: largest excess of q over the position limits and of dq over the
        velocity limits (rad or m, per s), 0 inside them.
    """
    columns, units, residuals = OrderedDict(), {}, {}
    space = system.space.name
    for name in progress.steps("inverse kinematics", system.armed, label=lambda a: a):
        arm = system.arms[name]
        ik, _ = limited_inverse_kinematics(
            arm, space, nominal.t, nominal.block("Y", name), nominal.block("dY", name), nominal.block("ddY", name))
        W = wrench_from_coords(space, nominal.block("F", name))
        tau = joint_torques(arm, ik.q, ik.dq, ik.ddq, W)
        check = joint_torques_transpose(arm, ik.q, ik.dq, ik.ddq, W)
        cols, us = joint_columns(arm, ik.q, ik.dq, ik.ddq, tau)
        columns.update(cols)
        units.update(us)
        residuals[f"ik.{arm.name}"] = ik.residual
        residuals[f"joint_limit.{arm.name}"] = limit_violation(arm, ik.q, ik.dq)
        residuals[f"torque_check.{arm.name}"] = float(np.abs(tau - check).max())
    return columns, units, residuals
