"""The Franka Emika Panda URDF (models/urdf/panda.urdf) against its published parameters.

References: a modified-DH chain written here in numpy from Franka's published table (it shares
no code with the URDF parser, Pinocchio or the bridge), numeric Pinocchio, Franka's published
joint limits, and a gravity-torque recursion over the identified masses and centres of mass of
Gaz et al. (RA-L 2019) written here from the link frames of the DH chain.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ocp.arms import load_arm
from ocp.arms.bridge import build_functions
from ocp.spec import ArmSpec

MODELS = Path(__file__).parents[2] / "models"
URDF = MODELS / "urdf" / "panda.urdf"

# Franka's modified-DH table: (a_{i-1} m, d_i m, alpha_{i-1} rad); the eighth row is the flange.
DH = [(0.0, 0.333, 0.0), (0.0, 0.0, -np.pi / 2), (0.0, 0.316, np.pi / 2),
      (0.0825, 0.0, np.pi / 2), (-0.0825, 0.384, -np.pi / 2), (0.0, 0.0, np.pi / 2),
      (0.088, 0.0, np.pi / 2), (0.0, 0.107, 0.0)]
Q_MIN = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
Q_MAX = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
DQ_MAX = [2.175] * 4 + [2.61] * 3
TAU_MAX = [87.0] * 4 + [12.0] * 3
READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
# Gaz et al. 2019, supplementary Tables VIII-IX: link masses (kg), centres of mass (m) in the
# link (DH) frames.
MASS = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]
COM = [(3.875e-3, 2.081e-3, 0.0), (-3.141e-3, -2.872e-2, 3.495e-3),
       (2.7518e-2, 3.9252e-2, -6.6502e-2), (-5.317e-2, 1.04419e-1, 2.7454e-2),
       (-1.1953e-2, 4.1065e-2, -3.8437e-2), (6.0149e-2, -1.4117e-2, -1.0517e-2),
       (1.0517e-2, -4.252e-3, 6.1597e-2)]


def dh_frames(q):
    """World poses (4x4) of DH frames 1..7 and the flange by Craig's convention:
    T_{i-1,i} = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)."""
    T, out = np.eye(4), []
    for i, (a, d, alpha) in enumerate(DH):
        th = q[i] if i < 7 else 0.0
        ca_, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(th), np.sin(th)
        A = np.array([[ct, -st, 0, a],
                      [st * ca_, ct * ca_, -sa, -d * sa],
                      [st * sa, ct * sa, ca_, d * ca_],
                      [0, 0, 0, 1]])
        T = T @ A
        out.append(T.copy())
    return out


def dh_gravity(q, g=9.81):
    """tau_i = sum over links j >= i of (z_i x (c_j - o_i)) . (m_j g e_z): the torque that holds
    the links beyond joint i against gravity along -z."""
    frames = dh_frames(q)[:7]
    c = [F[:3, :3] @ np.array(COM[j]) + F[:3, 3] for j, F in enumerate(frames)]
    tau = np.zeros(7)
    for i, F in enumerate(frames):
        z, o = F[:3, 2], F[:3, 3]
        for j in range(i, 7):
            tau[i] += np.cross(z, c[j] - o) @ np.array([0.0, 0.0, MASS[j] * g])
    return tau


def random_configs(count, seed):
    rng = np.random.default_rng(seed)
    return np.array(Q_MIN) + (np.array(Q_MAX) - np.array(Q_MIN)) * rng.random((count, 7))


@pytest.fixture(scope="module")
def panda():
    return load_arm("panda", ArmSpec(urdf="urdf/panda.urdf", frame="contact"), MODELS)


@pytest.fixture(scope="module")
def pin_model():
    model = pin.buildModelFromXML(URDF.read_text())
    return model, model.createData()


def test_zero_pose_flange_is_the_sum_of_the_table():
    """At q = 0 the flange sits at x = a_4 + a_5 + a_7 = 0.088 m,
    z = d_1 + d_3 + d_5 - d_F = 0.926 m, pointing down."""
    f = build_functions(URDF.read_text(), "panda_link8")
    p, R = f.frame_placement(np.zeros(7))
    np.testing.assert_allclose(np.asarray(p).ravel(), [0.088, 0.0, 0.926], atol=1e-15)
    np.testing.assert_allclose(np.asarray(R), np.diag([1.0, -1.0, -1.0]), atol=1e-15)


@pytest.mark.parametrize("which", ["zero", "ready", "random"])
def test_flange_and_link_frames_match_the_dh_chain(which, panda, pin_model):
    model, data = pin_model
    qs = {"zero": np.zeros((1, 7)), "ready": READY[None],
          "random": random_configs(50, seed=3)}[which]
    link_ids = [model.getFrameId(f"panda_link{i}") for i in range(1, 9)]
    for q in qs:
        frames = dh_frames(q)
        p, R = panda.pose(q)
        np.testing.assert_allclose(p, frames[-1][:3, 3], atol=1e-12)
        np.testing.assert_allclose(R, frames[-1][:3, :3], atol=1e-12)
        pin.framesForwardKinematics(model, data, q)
        for fid, T in zip(link_ids, frames):
            np.testing.assert_allclose(data.oMf[fid].homogeneous, T, atol=1e-12)


def test_ready_pose_hand_tcp():
    """Franka's "ready" pose: the hand's TCP 0.1034 m beyond the flange along its z, at
    (0.3069, 0, 0.4869) m (the pose Franka's examples start from), turned -pi/4 about z."""
    f = build_functions(URDF.read_text(), "panda_hand_tcp")
    p, R = f.frame_placement(READY)
    flange = dh_frames(READY)[-1]
    tcp = flange[:3, 3] + 0.1034 * flange[:3, 2]
    np.testing.assert_allclose(np.asarray(p).ravel(), tcp, atol=1e-12)
    np.testing.assert_allclose(tcp, [0.30689, 0.0, 0.48688], atol=5e-5)
    c, s = np.cos(-np.pi / 4), np.sin(-np.pi / 4)
    np.testing.assert_allclose(np.asarray(R), flange[:3, :3] @ [[c, -s, 0], [s, c, 0], [0, 0, 1]],
                               atol=1e-12)


def test_limits_read_back_equal_the_published_ones(panda):
    assert panda.nq == 7
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_array_equal(panda.position_lower, Q_MIN)
    np.testing.assert_array_equal(panda.position_upper, Q_MAX)
    np.testing.assert_array_equal(panda.velocity_limit, DQ_MAX)
    np.testing.assert_array_equal(panda.effort_limit, TAU_MAX)


def test_gravity_torques_match_the_identified_masses(panda):
    zero = np.zeros(7)
    for q in np.vstack([np.zeros(7), READY, random_configs(30, seed=4)]):
        got = np.asarray(panda.rnea(q, zero, zero)).ravel()
        np.testing.assert_allclose(got, dh_gravity(q), atol=1e-10)


def test_link_inertias_are_physically_consistent(pin_model):
    """Positive definite and the triangle inequality at each link's centre of mass; total
    moving mass 16.06 kg."""
    model, _ = pin_model
    masses = [model.inertias[j].mass for j in range(1, 8)]
    np.testing.assert_allclose(masses, MASS, rtol=0, atol=1e-12)
    assert sum(masses) == pytest.approx(16.062132, abs=1e-9)
    for j in range(1, 8):
        ev = np.linalg.eigvalsh(model.inertias[j].inertia)
        assert ev[0] > 0 and ev[0] + ev[1] >= ev[2]
