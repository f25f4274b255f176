"""The compiled arm kernel of inverse_kinematics_qp (ocp.arms.ik_kernel, src/ik_kernel.cpp).

Reference: the same function's Python path (``kernel=False``), which runs the same mathematics
per sample from Python: the joints agree to 1e-10 rad, the torques through them to 1e-8 N*m, and
a failure gives the same error text.
"""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from ocp.arms import inverse_kinematics, joint_torques, load_arm, wrench_from_coords
from ocp.arms.barrier import MARGIN
from ocp.arms.ik_qp import inverse_kinematics_qp
from ocp.errors import ModelError
from test_arms import MODELS, PLANAR, UR5, _ur5_trajectory, planar_contact_trajectory, spec
from test_ik_qp import showcase_motion



def assert_same_joints(a, b, atol=1e-10):
    for name, x, y in zip(("q", "dq", "ddq"), a[:3], b[:3]):
        np.testing.assert_allclose(x, y, atol=atol, rtol=0, err_msg=name)
    assert a.residual == pytest.approx(b.residual, abs=1e-13)


def both_raise(*args, **kw) -> str:
    """The message of the ModelError both paths raise; they must be the same text."""
    messages = []
    for kernel in (True, False):
        with pytest.raises(ModelError) as info:
            inverse_kinematics_qp(*args, kernel=kernel, **kw)
        messages.append(str(info.value))
    assert messages[0] == messages[1]
    return messages[0]


@pytest.fixture(scope="module")
def showcase():
    """The showcase's book nominal (node motion and forces) and its three arms."""
    return showcase_motion()


@pytest.mark.heavy
def test_showcase_stretch_with_the_panda_wrist_in_its_barrier(showcase):
    """80 samples of the transport phase around the first where a Panda's wrist (joint 7) enters
    the margin of its lower limit, for every arm: each path starts from the kernel's own joints
    at the stretch's first sample (given as the start, the posture reference unchanged)."""
    nominal, arms = showcase
    t = nominal.t
    blocks = {name: tuple(nominal.block(b, name) for b in ("Y", "dY", "ddY", "F")) for name in arms}
    panda = arms["panda_left"]
    full = inverse_kinematics_qp(panda, "spatial", t, *blocks["panda_left"][:3])
    width = MARGIN * (panda.position_upper[6] - panda.position_lower[6])
    inside = full.q[:, 6] - panda.position_lower[6] < width
    k0 = int(np.flatnonzero(inside)[0]) - 40
    window = slice(k0, k0 + 80)
    assert 10 < inside[window].sum() < 80  # the barrier acts on part of the stretch
    for name, arm in arms.items():
        Y, dY, ddY, F = (b[window] for b in blocks[name])
        start = inverse_kinematics_qp(arm, "spatial", t, *blocks[name][:3]).q[k0]
        moved = dataclasses.replace(arm, q_guess=start)
        runs = [inverse_kinematics_qp(moved, "spatial", t[window], Y, dY, ddY,
                                      q_reference=arm.q_reference, kernel=kernel)
                for kernel in (True, False)]
        assert_same_joints(*runs)
        W = wrench_from_coords("spatial", F)
        tau = [joint_torques(arm, r.q, r.dq, r.ddq, W) for r in runs]
        np.testing.assert_allclose(tau[0], tau[1], atol=1e-8, rtol=0, err_msg=name)
        if name != "ur5":  # the Pandas: the barrier changes the joints against the plain IK
            free = inverse_kinematics(moved, "spatial", t[window], Y, dY, ddY)
            assert np.abs(runs[0].q - free.q).max() > 1e-5, name


@pytest.mark.parametrize("name, rho", [("arm1", -0.15), ("arm2", 0.15)])
def test_planar_arms(name, rho):
    arm = load_arm(name, PLANAR[name], MODELS)
    t, Y, dY, ddY = planar_contact_trajectory(rho, N=200)
    runs = [inverse_kinematics_qp(arm, "planar", t, Y, dY, ddY, kernel=k) for k in (True, False)]
    assert_same_joints(*runs)
    assert runs[0].residual < 1e-12


def test_a_redundant_planar_arm_on_its_limit():
    """A 3R arm in ``line`` (redundant: the posture level decides) with the elbow's lower limit
    at the median of its free motion: the barrier and the limit act over half the samples."""
    arm = load_arm("arm1", PLANAR["arm1"], MODELS)
    t, Y, dY, ddY = planar_contact_trajectory(-0.15, N=200)
    Y, dY, ddY = Y[:, 1:2], dY[:, 1:2], ddY[:, 1:2]
    free = inverse_kinematics(arm, "line", t, Y, dY, ddY)
    q_lim = float(np.median(free.q[:, 1]))
    tight = load_arm("arm1", spec("planar_3r", q_guess=[-1.9, 2.0, -0.1],
                                  limits={"position_lower": [-np.pi, q_lim, -np.pi]}), MODELS)
    runs = [inverse_kinematics_qp(tight, "line", t, Y, dY, ddY, kernel=k) for k in (True, False)]
    assert_same_joints(*runs)
    assert np.abs(runs[0].q - free.q).max() > 1e-3  # the limit changed the joints


def test_a_limit_blocked_sample_names_arm_time_joint_and_limit():
    """Planar 3R (not redundant in planar): its elbow descends from 1.97 to 1.0 rad; a lower
    limit at the median blocks it at the first sample below."""
    arm = load_arm("arm1", PLANAR["arm1"], MODELS)
    t, Y, dY, ddY = planar_contact_trajectory(-0.15, N=200)
    free = inverse_kinematics(arm, "planar", t, Y, dY, ddY)
    q_lim = float(np.median(free.q[:, 1]))
    tight = load_arm("arm1", spec("planar_3r", q_guess=[-1.9, 2.0, -0.1],
                                  limits={"position_lower": [-np.pi, q_lim, -np.pi]}), MODELS)
    k = int(np.flatnonzero(free.q[:, 1] < q_lim)[0])
    msg = both_raise(tight, "planar", t, Y, dY, ddY)
    assert "arm 'arm1'" in msg and "inverse kinematics blocked" in msg, msg
    assert f"t = {t[k]:.6g} s" in msg, msg
    assert "joint 'joint2'" in msg and f"position lower limit {q_lim:.6g}" in msg, msg


def test_a_velocity_blocked_sample_names_the_velocity_limit():
    arm = load_arm("arm1", spec("planar_3r", q_guess=[-1.9, 2.0, -0.1],
                                limits={"velocity": [0.05, 0.05, 0.05]}), MODELS)
    t, Y, dY, ddY = planar_contact_trajectory(-0.15, N=200)
    msg = both_raise(arm, "planar", t, Y, dY, ddY)
    assert re.search(r"arm 'arm1'.*t = [0-9.]+ s.*joint 'joint\d'.*velocity limit 0\.05 rad/s", msg), msg


def test_out_of_reach_without_an_active_limit():
    arm = load_arm("ur", UR5, MODELS)
    t, _, _, _, Y, dY, ddY = _ur5_trajectory(arm, N=30)
    Y = Y.copy()
    Y[:, 0] += 3.0
    msg = both_raise(arm, "spatial", t, Y, dY, ddY)
    assert re.search(r"arm 'ur'.*t = 0 s.*out of reach", msg), msg
