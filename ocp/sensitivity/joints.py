"""Joint and torque sensitivities of both methods: the node columns' derivatives carried through
the IK and the torques linearized at the nominal (:mod:`ocp.arms.tangent`)."""
from __future__ import annotations

import numpy as np


def _block(columns: dict, kind: str, node: str, coords, j: int) -> np.ndarray:
    return np.column_stack([columns[f"{kind}.{node}.{c}"][:, j] for c in coords])


def with_joint_sensitivities(spec, nominal, columns: dict, units: dict, theta):
    """The nominal with its joints (:func:`ocp.solve.add_joints`) and the derivative columns
    extended by every arm's ``q``, ``dq``, ``ddq``, ``tau``.

    Raises
    ------
    ModelError
        An arm whose joints a limit shaped (no first-order sensitivity through the IK).
    """
    from ..arms import joint_columns, load_arm, wrench_from_coords
    from ..arms.tangent import joint_tangents
    from ..solve import add_joints

    nominal = add_joints(spec, nominal)
    columns, units = dict(columns), dict(units)
    k = len(theta)
    for i, contact in enumerate(spec.contacts):
        if contact.arm is None:
            continue
        arm = load_arm(contact.name, contact.arm, spec.base_dir, gravity=spec.gravity, yaml_path=f"contacts[{i}].arm")
        name, coords = contact.name, spec.coords
        q = np.column_stack([nominal[f"q.{arm.name}.{jn}"] for jn in arm.joint_names])
        Y, dY, ddY, F = (nominal.block(kind, name) for kind in ("Y", "dY", "ddY", "F"))
        d = [np.stack([_block(columns, kind, name, coords, j) for j in range(k)]) for kind in ("Y", "dY", "ddY", "F")]
        dF6 = np.stack([wrench_from_coords(spec.space, d[3][j]) for j in range(k)])
        dq, ddq_, dddq, dtau = joint_tangents(arm, spec.space, nominal.t, q, Y, dY, ddY,
                                              wrench_from_coords(spec.space, F), d[0], d[1], d[2], dF6)
        for j in range(k):
            cols, us = joint_columns(arm, dq[j], ddq_[j], dddq[j], dtau[j])
            for c, v in cols.items():
                columns.setdefault(c, np.zeros((nominal.t.size, k)))[:, j] = v
            units.update(us)
    return nominal, columns, units
