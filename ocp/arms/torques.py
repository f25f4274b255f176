"""Driving torques (259): ``tau = H(q) ddq + h(q, dq) + J^T F`` through the bridge's RNEA.

``F`` is the world wrench (force; moment at the node origin) that the contact applies to the
elastic network; the tool receives -F.
"""
from __future__ import annotations

import numpy as np

from ocp.core.space import Space
from ocp.arms.ik import as_space
from ocp.arms.model import Arm, batch

__all__ = ["wrench_from_coords", "joint_torques", "joint_torques_transpose", "check_joint_arrays"]


def wrench_from_coords(space: str | Space, F) -> np.ndarray:
    """Contact forces (N, n) in ``space``'s coordinates as world wrenches (N, 6) (force; moment).

    ``line``: F_z; ``planar``: (F_x, F_z, M_y); ``spatial``: (F_x, F_y, F_z, M_x, M_y, M_z).
    """
    space = as_space(space)
    F = np.atleast_2d(np.asarray(F, dtype=float))
    if F.shape[1] != space.n:
        raise ValueError(f"F: expected {space.n} columns for space {space.name!r}, got {F.shape[1]}")
    return space.embed6(F)


def check_joint_arrays(arm: Arm, **arrays) -> int:
    """Number of samples N of joint arrays that must all be (N, nq); ValueError naming the array."""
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
    N = check_joint_arrays(arm, q=q, dq=dq, ddq=ddq)
    if F.shape != (N, 6):
        raise ValueError(f"F: expected shape ({N}, 6), got {F.shape}")
    return batch(arm.torque, q, dq, ddq, F)[0]


def joint_torques_transpose(arm: Arm, q, dq, ddq, F) -> np.ndarray:
    """The same torques by another route: RNEA without wrench plus J^T F (node Jacobian)."""
    q, dq, ddq, F = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, dq, ddq, F))
    check_joint_arrays(arm, q=q, dq=dq, ddq=ddq)
    (tau,) = batch(arm.rnea, q, dq, ddq)
    (J,) = batch(arm.jacobian, q)
    J = J.reshape(q.shape[0], 6, arm.nq)
    return tau + np.einsum("nij,ni->nj", J, F)

