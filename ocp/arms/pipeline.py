"""The arms in the pipeline: IK (258) and torques (259) of every arm of a spec, as nominal columns."""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

from .ik import inverse_kinematics
from .model import Arm, load_arm
from .torques import check_joint_arrays, joint_torques, joint_torques_transpose, wrench_from_coords

__all__ = ["joint_columns", "joint_nominal_columns"]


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
