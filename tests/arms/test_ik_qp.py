"""The limited, redundancy-resolving inverse kinematics of ocp.arms.ik_qp.

References: the unconstrained inverse kinematics of ocp.arms where no limit is active (another
method: Newton by CasADi's rootfinder with the same redundancy rule), forward kinematics of the
result, the limits themselves, finite differences in time.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from ocp.arms import (
    forward_kinematics,
    inverse_kinematics,
    joint_torques,
    joint_torques_transpose,
    load_arm,
    wrench_from_coords,
)
from ocp.arms import limit_violation, limited_inverse_kinematics
from ocp.arms.barrier import MARGIN, _Margin, within_margins
from ocp.arms.ik_qp import inverse_kinematics_qp
from ocp.pipeline import solve
from ocp.spec import ArmSpec, load
from test_arms import MODELS, PLANAR, UR5, _ur5_trajectory, planar_contact_trajectory, spec

# several seconds a test (or a module fixture that is): `make test-fast` leaves them out
pytestmark = pytest.mark.heavy

SHOWCASE = MODELS / "two_panda_ur5.yaml"
PANDAS = ("panda_left", "panda_right")


def assert_same(a, b, atol=1e-10):
    for name, x, y in zip(("q", "dq", "ddq"), a[:3], b[:3]):
        np.testing.assert_allclose(x, y, atol=atol, rtol=0, err_msg=name)


def pose_error(arm, q, Y):
    """Largest position (m) and rotation (rad) error of the node frame against spatial Y."""
    err = 0.0
    for qk, yk in zip(q, Y):
        p, R = arm.pose(qk)
        R_t = pin.exp3(yk[3:])
        err = max(err, np.abs(p - yk[:3]).max(), np.linalg.norm(pin.log3(R_t.T @ R)))
    return err


# ------------------------------------------------------- where no limit is active: as ocp.arms

@pytest.mark.parametrize("name, rho", [("arm1", -0.15), ("arm2", 0.15)])
def test_reproduces_the_planar_ik(name, rho):
    arm = load_arm(name, PLANAR[name], MODELS)
    t, Y, dY, ddY = planar_contact_trajectory(rho, N=800)
    ref = inverse_kinematics(arm, "planar", t, Y, dY, ddY)
    got = inverse_kinematics_qp(arm, "planar", t, Y, dY, ddY)
    assert got.residual < 1e-12
    assert_same(got, ref)


def test_reproduces_the_ur5_ik():
    arm = load_arm("ur", UR5, MODELS)
    t, q, dq, ddq, Y, dY, ddY = _ur5_trajectory(arm, N=800)
    ref = inverse_kinematics(arm, "spatial", t, Y, dY, ddY)
    got = inverse_kinematics_qp(arm, "spatial", t, Y, dY, ddY)
    assert_same(got, ref)
    np.testing.assert_allclose(got.q, q, atol=1e-10)


def test_prismatic_arm_closed_form():
    """The book's 1-DOF arm: q = z, dq = dz, ddq = ddz exactly."""
    arm = load_arm("arm1", spec("prismatic_1dof"), MODELS)
    t = np.linspace(0.0, 4.0, 801)
    z, dz, ddz = 0.2 + 0.05 * np.sin(3 * t), 0.15 * np.cos(3 * t), -0.45 * np.sin(3 * t)
    ik = inverse_kinematics_qp(arm, "line", t, z, dz, ddz)
    np.testing.assert_allclose(ik.q[:, 0], z, atol=1e-12)
    np.testing.assert_allclose(ik.dq[:, 0], dz, atol=1e-12)
    np.testing.assert_allclose(ik.ddq[:, 0], ddz, atol=1e-12)


def test_reproduces_the_redundancy_rule_of_a_3r_arm_in_line():
    arm = load_arm("arm3r", spec("planar_3r", q_guess=[-1.2, 1.5, 0.2]), MODELS)
    t = np.linspace(0.0, 4.0, 800)
    z, dz, ddz = 0.4 + 0.1 * np.sin(t), 0.1 * np.cos(t), -0.1 * np.sin(t)
    assert_same(inverse_kinematics_qp(arm, "line", t, z, dz, ddz),
                inverse_kinematics(arm, "line", t, z, dz, ddz))


def test_reproduces_the_redundancy_rule_of_a_panda():
    """7 joints, 6 task rows: the posture-nearest configuration, as ocp.arms, when no limit is
    reached.  The node follows a smooth joint motion around Franka's ready pose (tool offset
    tilted so that no node orientation is a half turn)."""
    ready = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    arm = load_arm("panda", ArmSpec(urdf="urdf/panda.urdf", frame="contact", q_guess=list(ready),
                                    tool_offset={"rpy": [0.4, 0.3, 0.2]}), MODELS)
    t = np.linspace(0.0, 2.0, 400)
    w = np.array([1.0, 0.7, 1.3, 0.5, 0.9, 1.1, 0.8])
    q = ready + 0.2 * np.sin(np.outer(t, w))
    dq, ddq = 0.2 * w * np.cos(np.outer(t, w)), -0.2 * w**2 * np.sin(np.outer(t, w))
    qs, vs = ca.SX.sym("q", 7), ca.SX.sym("v", 7)
    acc = ca.Function("acc", [qs, vs], [ca.jtimes(arm.jacobian(qs) @ vs, qs, vs)])
    J = np.array([np.asarray(arm.jacobian(qk)) for qk in q])
    Y = forward_kinematics(arm, "spatial", q)
    dY = np.einsum("nij,nj->ni", J, dq)
    ddY = np.einsum("nij,nj->ni", J, ddq) + np.asarray(acc.map(len(t))(q.T, dq.T)).T
    ref = inverse_kinematics(arm, "spatial", t, Y, dY, ddY)
    assert np.all(ref.q > arm.position_lower + 0.05) and np.all(ref.q < arm.position_upper - 0.05)
    got = inverse_kinematics_qp(arm, "spatial", t, Y, dY, ddY)
    assert_same(got, ref)
    assert np.abs(got.q - q).max() > 1e-3  # posture-nearest, not the joint motion itself


# -------------------------------------------------------------------------- the showcase

def showcase_motion():
    """The showcase's book nominal (node motion and forces, no joints) and its three arms."""
    spec_ = load(SHOWCASE)
    nominal = solve(spec_, method="book", joints=False)
    return nominal, {c.name: load_arm(c.name, c.arm, spec_.base_dir, gravity=spec_.gravity) for c in spec_.contacts}


@pytest.fixture(scope="module")
def showcase():
    nominal, arms = showcase_motion()
    out = {}
    for name, arm in arms.items():
        args = (arm, "spatial", nominal.t, nominal.block("Y", name), nominal.block("dY", name),
                nominal.block("ddY", name))
        out[name] = (arm, args, inverse_kinematics(*args), inverse_kinematics_qp(*args))
    return nominal, out


def test_showcase_unconstrained_ik_leaves_the_panda_wrist_range(showcase):
    _, out = showcase
    for name in PANDAS:
        arm, _, free, _ = out[name]
        below = arm.position_lower - free.q
        assert below[:, 6].max() > 0.1, name  # joint 7 beyond -2.8973 rad by over 0.1 rad
        assert free.residual < 1e-9


def test_showcase_qp_ik_keeps_every_joint_inside_its_limits(showcase):
    _, out = showcase
    for name, (arm, args, free, lim) in out.items():
        assert np.all(lim.q >= arm.position_lower - 1e-12), name
        assert np.all(lim.q <= arm.position_upper + 1e-12), name
        assert np.all(np.abs(lim.dq) <= arm.velocity_limit + 1e-12), name
        assert lim.residual < 1e-9
        assert pose_error(arm, lim.q, args[3]) < 1e-9, name
    for name in PANDAS:
        arm, _, free, lim = out[name]
        # joint 7 enters the barrier zone (5 % of its 5.79 rad range) for over a second and is
        # stopped strictly inside the limit, where the plain IK goes 0.1 rad beyond it
        width = MARGIN * (arm.position_upper[6] - arm.position_lower[6])
        inside = lim.q[:, 6] - arm.position_lower[6]
        assert (inside < width).sum() > 250, name
        assert 0.0 < inside.min() < 0.5 * width, name
        assert np.abs(lim.q - free.q).max() > 0.1  # the redundancy was used
    # The UR5 (non-redundant, inside its limits): the same joints as ocp.arms.
    _, _, free, lim = out["ur5"]
    assert_same(lim, free)


def test_showcase_rates_are_the_time_derivatives_of_q(showcase):
    """Everywhere, also where joint 7 enters its limit's margin and slows down (the barrier makes
    q a C2 function of time): dq and ddq against central differences of q and dq, and no jump of
    dq or ddq from one sample to the next larger than the next derivative allows."""
    nominal, out = showcase
    dt = nominal.t[1] - nominal.t[0]
    for name in PANDAS:
        arm, args, _, lim = out[name]
        # the phase boundary excluded (the nominal's own derivatives jump there)
        keep = np.abs(nominal.t - 1.0) > 3.5 * dt
        keep[:2], keep[-2:] = False, False
        dq_fd = np.gradient(lim.q, dt, axis=0)
        ddq_fd = np.gradient(lim.dq, dt, axis=0)
        np.testing.assert_allclose(dq_fd[keep], lim.dq[keep], atol=1e-4 * np.abs(lim.dq).max())
        np.testing.assert_allclose(ddq_fd[keep], lim.ddq[keep], atol=1e-3 * np.abs(lim.ddq).max())
        step = keep[1:] & keep[:-1]
        assert np.abs(np.diff(lim.dq, axis=0))[step].max() < 1.5 * dt * np.abs(lim.ddq).max(), name
        jerk = np.abs(np.gradient(lim.ddq, dt, axis=0))[keep].max()
        assert np.abs(np.diff(lim.ddq, axis=0))[step].max() < 1.5 * dt * jerk, name
        assert jerk < 20.0, name  # rad/s^3: no step of the joint accelerations anywhere
        # exactness on the task rows: J dq = dY
        J = np.array([np.asarray(arm.jacobian(qk)) for qk in lim.q])
        np.testing.assert_allclose(np.einsum("nij,nj->ni", J, lim.dq), args[4], atol=1e-9)


def test_margin_barrier_derivatives_and_smooth_entry():
    """The barrier's three derivatives against central differences of its value's integral
    relation (d beta = beta' dq, ...), zero with them at the margin's edge, infinite at the limit."""
    arm = load_arm("p", load(SHOWCASE).contacts[1].arm, MODELS)
    m = _Margin.of(arm, MARGIN)
    j, lo = 6, arm.position_lower[6]
    width = m.delta[j]
    assert width == pytest.approx(0.05 * (arm.position_upper[j] - lo))
    h = 1e-6
    for frac in (0.05, 0.3, 0.7, 0.95):
        q = arm.q_reference.copy()
        q[j] = lo + frac * width
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        d = m.derivatives(q)
        dp, dm = m.derivatives(qp), m.derivatives(qm)
        for k in (1, 2):
            fd = (dp[k - 1][j] - dm[k - 1][j]) / (2 * h)
            assert d[k][j] == pytest.approx(fd, rel=1e-6, abs=1e-9), (frac, k)
        assert np.all(d[0][np.arange(7) != j] == 0.0)  # the other joints sit outside their margins
    edge = arm.q_reference.copy()
    edge[j] = lo + width * (1 - 1e-7)
    d = [abs(x[j]) for x in m.derivatives(edge)]
    assert d[0] < 1e-18 and d[1] < 1e-12 and d[2] < 1e-5  # C2 entry ((1 - u)^4): ddq continuous
    edge[j] = lo + 1e-9 * width
    assert m.derivatives(edge)[0][j] < -1e6  # falls steeply as q leaves the limit: pushes it away
    assert within_margins(arm, arm.q_reference[None, :]) and not within_margins(arm, edge[None, :])


def test_showcase_torques_with_the_qp_joints_are_inside_the_effort_limits(showcase):
    """(259) on the QP joints: the Pandas' 12 N*m wrists and 87 N*m shoulders are not exceeded."""
    nominal, out = showcase
    for name, (arm, _, _, lim) in out.items():
        W = wrench_from_coords("spatial", nominal.block("F", name))
        tau = joint_torques(arm, lim.q, lim.dq, lim.ddq, W)
        np.testing.assert_allclose(tau, joint_torques_transpose(arm, lim.q, lim.dq, lim.ddq, W),
                                   atol=1e-9)
        assert np.all(np.abs(tau) < arm.effort_limit), name


@pytest.fixture(scope="module")
def full_book():
    return solve(load(SHOWCASE), method="book")


def test_the_pipeline_keeps_every_showcase_joint_inside_its_limits(showcase, full_book):
    """ocp.pipeline.solve's q columns: the QP IK where the unconstrained IK leaves the Panda wrist
    range (shown by the fixture's unconstrained solution), the plain IK's joints for the UR5."""
    nominal, out = showcase
    full = full_book
    np.testing.assert_array_equal(full.t, nominal.t)
    for name, (arm, args, free, lim) in out.items():
        q = np.column_stack([full.columns[f"q.{name}.{j}"] for j in arm.joint_names])
        dq = np.column_stack([full.columns[f"dq.{name}.{j}"] for j in arm.joint_names])
        assert np.all(q >= arm.position_lower - 1e-12) and np.all(q <= arm.position_upper + 1e-12)
        assert np.all(np.abs(dq) <= arm.velocity_limit + 1e-12), name
        assert pose_error(arm, q, args[3]) < 1e-9, name  # independent FK (Pinocchio's exp3/log3)
        assert full.meta.residuals[f"joint_limit.{name}"] <= 1e-12
        if name in PANDAS:
            assert (arm.position_lower - free.q).max() > 0.1  # what the plain IK would give
            np.testing.assert_allclose(q, lim.q, atol=1e-10, rtol=0)
        else:
            np.testing.assert_allclose(q, free.q, atol=1e-10, rtol=0)


def test_limited_ik_reproduces_the_plain_ik_where_no_limit_is_active():
    arm = load_arm("ur", UR5, MODELS)
    t, _, _, _, Y, dY, ddY = _ur5_trajectory(arm, N=100)
    got, route = limited_inverse_kinematics(arm, "spatial", t, Y, dY, ddY)
    assert route == "newton"
    assert_same(got, inverse_kinematics_qp(arm, "spatial", t, Y, dY, ddY))


def test_limit_violation_measures_position_and_velocity_excess():
    arm = load_arm("ur", UR5, MODELS)
    q = np.zeros((2, arm.nq))
    dq = np.zeros((2, arm.nq))
    assert limit_violation(arm, q, dq) == 0.0
    q[1, 2] = arm.position_upper[2] + 0.25
    dq[0, 4] = -(arm.velocity_limit[4] + 0.5)
    assert limit_violation(arm, q, dq) == pytest.approx(0.5)
    dq[0, 4] = 0.0
    assert limit_violation(arm, q, dq) == pytest.approx(0.25)


# --------------------------------------------------------------------------------- errors

# The failures (a limit-blocked, a velocity-blocked and an out-of-reach sample) are tested on
# both paths in test_ik_kernel.py.


def test_shape_errors_are_value_errors():
    arm = load_arm("ur", UR5, MODELS)
    with pytest.raises(ValueError, match=r"Y: expected shape \(2, 6\)"):
        inverse_kinematics_qp(arm, "spatial", [0.0, 1.0], np.zeros((2, 3)), np.zeros((2, 6)),
                              np.zeros((2, 6)))
    with pytest.raises(ValueError, match="space"):
        inverse_kinematics_qp(arm, "cylindrical", [0.0], np.zeros((1, 6)), np.zeros((1, 6)),
                              np.zeros((1, 6)))


# ------------------------------------------------------------ the showcase end to end (0.02 s grid)

@pytest.fixture(scope="module")
def coarse():
    from conftest import spec_data
    from ocp.spec import parse

    return parse({**spec_data("two_panda_ur5"), "dt": 0.02}, MODELS)


def _q(nominal, arm):
    return np.column_stack([nominal.columns[f"q.{arm.name}.{j}"] for j in arm.joint_names])


def test_showcase_solves_with_book_and_collocation_inside_the_limits(coarse):
    book = solve(coarse, method="book")
    col = solve(coarse, method="collocation")
    assert col.meta.status.value == "solved"
    for c in coarse.contacts:
        arm = load_arm(c.name, c.arm, MODELS, gravity=coarse.gravity)
        for nom in (book, col):
            q = _q(nom, arm)
            assert np.all(q >= arm.position_lower - 1e-12) and np.all(q <= arm.position_upper + 1e-12)
            assert pose_error(arm, q, nom.block("Y", c.name)) < 1e-9
        # the two methods' node motions agree closely, and so do the joints the QP IK puts on them
        np.testing.assert_allclose(_q(col, arm), _q(book, arm), atol=1e-4, rtol=0, err_msg=c.name)


def test_showcase_simulations_of_book_and_collocation_follow_their_nominals(coarse):
    """The fast twin of the CLI test below, on the 0.02 s grid: joint PD kp = 2000 N·m/rad,
    kd = 90 N·m·s/rad keep the arms and the box of both methods' nominals within 1e-4 m or rad
    (ocp simulate's default tolerance is 1e-3), Panda wrist limit included."""
    from ocp.outputs.simulate import simulate
    from ocp.pipeline import system_of

    system = system_of(coarse)
    for method in ("book", "collocation"):
        nom = solve(coarse, method=method)
        sim = simulate(system, nom, kp=2000.0, kd=90.0)
        assert sim.stabilized
        worst = max(sim.deviation.values())
        assert worst < 1e-4, (method, sim.deviation)


@pytest.mark.slow
def test_showcase_simulation_passes_the_default_tolerance_through_the_cli(tmp_path):
    """`ocp solve` then `ocp simulate --kp 2000 --kd 90` on models/two_panda_ur5.yaml as shipped
    (0.004 s grid), default tolerance: the verdict is that the simulation follows the nominal,
    every joint within 1e-5 rad (the joint rates no longer jump where a Panda wrist nears its
    limit, so no finite-torque defect remains for the simulation to show)."""
    import json
    import subprocess
    import sys

    out = tmp_path / "showcase"
    run = lambda *a: subprocess.run([sys.executable, "-m", "ocp", *map(str, a)],  # noqa: E731
                                    capture_output=True, text=True)
    r = run("solve", SHOWCASE, "--out", out)
    assert r.returncode == 0, r.stderr
    r = run("simulate", SHOWCASE, out, "--kp", "2000", "--kd", "90")
    assert r.returncode == 0, r.stderr
    rec = json.loads((out / "simulation.json").read_text())
    assert rec["tolerance"] == 1e-3 and rec["follows_nominal"] is True, rec

    def table(name):
        with open(out / name) as f:
            head = f.readline().strip().split(",")
        return dict(zip(head, np.loadtxt(out / name, delimiter=",", skiprows=1).T))

    sim, nom = table("simulation.csv"), table("nominal.csv")
    q = [n for n in sim if n.startswith("q.")]
    assert len(q) == 20 and max(np.abs(sim[n] - nom[n]).max() for n in q) < 1e-5
