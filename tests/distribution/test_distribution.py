"""Load distribution (forces: distributed): the per-sample QP of ocp.distribution on the showcase.

References: the object's Newton–Euler equation written out here by hand (mass, inertia about z,
cross products; the showcase turns about z only), the book's Stage-1 ``coordinated`` forces
(where no bound is active the QP's optimum keeps the end-of-gripping squeeze, as Stage 1 does),
and the torques by Pinocchio's RNEA with the tool wrench (ocp.arms.joint_torques).
"""
from __future__ import annotations

import copy

import numpy as np
import pytest

from conftest import MODELS, spec_data
from ocp.arms import joint_torques, load_arm, wrench_from_coords
from ocp.distribution import distribute, distributed_forces, follower_forces
from ocp.errors import SpecError
from ocp.methods.book import solve_book
from ocp.model.task import Task
from ocp.pipeline import add_joints, solve, system_of
from ocp.spec import Spec, parse

# several seconds a test (or a module fixture that is): `make test-fast` leaves them out
pytestmark = pytest.mark.heavy

SHOWCASE = "two_panda_ur5"
CONTACTS = ("ur5", "panda_left", "panda_right")


def distributed_data(dt=None, **distribution) -> dict:
    data = copy.deepcopy(spec_data(SHOWCASE))
    data["phases"][1]["forces"] = "distributed"
    if dt is not None:
        data["dt"] = dt
    if distribution:
        data["distribution"] = distribution
    return data


def load_data(data) -> Spec:
    return parse(data, MODELS)


@pytest.fixture(scope="module")
def start():
    """The starting nominal (the distributed phase read as coordinated) with its joints, the
    distribution on it, and the indices of its samples."""
    spec = load_data(distributed_data(min_squeeze=10.0))
    system = system_of(spec)
    nominal = _book(Task(system))
    idx = np.flatnonzero(nominal.t >= spec.phase_times()[1][0] - 1e-12)
    return spec, system, nominal, idx, distribute(system, nominal, 1)


def hand_object_equation(spec, nominal, idx, forces):
    """Σ_c (f_c; m_c + r_c × f_c) − (m (a + g e_z); I_z α e_z) per sample, and its scale."""
    box = spec.object
    Yo, ddYo = nominal.block("Y", box.name)[idx], nominal.block("ddY", box.name)[idx]
    total = np.zeros((len(idx), 6))
    for c in CONTACTS:
        F = forces[c]
        r = nominal.block("Y", c)[idx, :3] - Yo[:, :3]
        total[:, :3] += F[:, :3]
        total[:, 3:] += F[:, 3:] + np.cross(r, F[:, :3])
    need = np.zeros_like(total)
    need[:, :3] = box.mass * ddYo[:, :3]
    need[:, 2] += box.mass * spec.gravity
    need[:, 5] = box.inertia[2] * ddYo[:, 5]  # rotation about z only: ω × I ω = 0
    return total - need, max(np.abs(need).max(), max(np.abs(forces[c]).max() for c in CONTACTS))


def test_the_object_equation_holds_at_every_sample_and_every_bound_holds(start):
    spec, system, nominal, idx, d = start
    np.testing.assert_array_equal(d.t, nominal.t[idx])
    residual, scale = hand_object_equation(spec, nominal, idx, d.forces)
    assert np.abs(residual).max() / scale < 1e-9
    assert d.residual["object_equation_relative"] < 1e-9
    box = nominal.block("Y", spec.object.name)[idx, :3]
    for c in CONTACTS:  # squeeze: the force towards the box's origin is at least 10 N
        inward = box - nominal.block("Y", c)[idx, :3]
        inward /= np.linalg.norm(inward, axis=1)[:, None]
        assert np.all(np.einsum("ki,ki->k", d.forces[c][:, :3], inward) >= 10.0 - 1e-7), c
    for i, c in enumerate(spec.contacts):
        arm = load_arm(c.name, c.arm, MODELS, gravity=spec.gravity)
        q, dq, ddq = (np.column_stack([nominal.columns[f"{k}.{c.name}.{j}"][idx] for j in arm.joint_names])
                      for k in ("q", "dq", "ddq"))
        tau = joint_torques(arm, q, dq, ddq, wrench_from_coords("spatial", d.forces[c.name]))
        np.testing.assert_allclose(d.torques[c.name], tau, atol=1e-9)
        assert np.all(np.abs(tau) <= arm.effort_limit + 1e-7), c.name


def test_without_an_active_bound_the_qp_keeps_the_coordinated_squeeze(start):
    """No bound active: the optimum is the end-of-gripping object-frame wrench of each follower,
    which the book's Stage-1 forces (massless contacts) also keep."""
    spec, system, nominal, idx, d = start
    assert not np.any(np.abs(d.multipliers) > 1e-9)
    for c in CONTACTS:
        F = nominal.block("F", c)[idx]
        np.testing.assert_allclose(d.forces[c], F, atol=1e-8 * np.abs(F).max(), err_msg=c)
    assert np.all(d.objective < 1e-12)


def test_an_active_torque_limit_moves_load_off_the_leader(start):
    """The UR5's shoulder-lift effort limit set 15 % below what the coordinated forces need: the
    QP holds it at the limit (multiplier nonzero there) and the Pandas take the rest."""
    spec, system, nominal, idx, free = start
    j = int(np.argmax(np.abs(free.torques["ur5"]).max(axis=0)))
    need = float(np.abs(free.torques["ur5"][:, j]).max())
    ur5 = load_arm("ur5", spec.contacts[0].arm, MODELS)
    effort = ur5.effort_limit.copy()
    effort[j] = 0.85 * need
    data = distributed_data(min_squeeze=10.0)
    data["contacts"][0]["arm"]["limits"] = {"effort": effort.tolist()}
    tight = load_data(data)
    d = distribute(system_of(tight), nominal, 1)
    label = f"torque.ur5.{ur5.joint_names[j]}"
    active = d.active(label)
    assert active.sum() > 10
    tau = d.torques["ur5"][:, j]
    assert np.all(np.abs(tau) <= effort[j] * (1 + 1e-8))
    np.testing.assert_allclose(np.abs(tau[active]), effort[j], rtol=1e-8)
    assert d.objective.max() > 1.0 and free.objective.max() < 1e-9  # the squeeze gave way
    shift = max(np.abs(d.forces[c] - free.forces[c]).max() for c in ("panda_left", "panda_right"))
    assert shift > 1.0  # N: the Pandas take load off the UR5
    residual, scale = hand_object_equation(spec, nominal, idx, d.forces)  # the leader still closes it
    assert np.abs(residual).max() / scale < 1e-9


def test_distributed_needs_a_motion_phase_and_three_contacts():
    data = distributed_data()
    data["phases"][0]["forces"] = "distributed"
    with pytest.raises(SpecError, match=r"phases\[0\]\.forces"):
        load_data(data)
    data = distributed_data(weights=[1.0, 1.0])
    with pytest.raises(SpecError, match="distribution.weights"):
        load_data(data)


def test_solve_feeds_the_distributed_forces_to_the_book():
    """Through ocp.pipeline.solve (no bound active, on a 0.02 s grid): the book's forces from the
    distributed phase, the leader's from the whole elastic network, are its Stage-1 forces."""
    spec = load_data(distributed_data(dt=0.02, min_squeeze=10.0))
    nominal = solve(spec, method="book")
    assert any("forces distributed by" in m for m in nominal.meta.messages)
    ref = solve(load_data({**spec_data(SHOWCASE), "dt": 0.02}), method="book")
    for c in CONTACTS:
        F = ref.block("F", c)
        np.testing.assert_allclose(nominal.block("F", c), F, atol=1e-8 * np.abs(F).max(), err_msg=c)


def _book(task):
    """The book nominal of a task, with its joints."""
    return add_joints(task.system, solve_book(task))


@pytest.fixture(scope="module")
def pan_limited():
    """The pan-limited showcase on a 0.05 s grid: (spec, limit, starting nominal, the one-pass
    distribution, the task without forces, the distribution of distributed_forces, the written
    nominal: the book's on the task with distributed_forces' schedule)."""
    spec, limit = pan_limited_spec(0.05)
    task = Task(system_of(spec))
    nominal = _book(task)
    one = distribute(task.system, nominal, 1)
    schedule, dists = distributed_forces(task, _book)
    return spec, limit, nominal, one, task, dists[1], _book(task.with_forces(schedule))


def test_squeeze_deviation_of_the_written_nominal_is_the_qp_objective(pan_limited):
    """An active torque limit: the book nominal with the distributed forces measures (from its own
    columns) twice the QP's per-sample objective integrated by the trapezoidal rule; the
    coordinated nominal measures 0; ocp.outputs.compare reports both.  (On the 0.05 s grid with the pan
    limit, where the second stage runs; it was the 0.004 s grid with the largest torque limited.)"""
    from ocp.outputs.compare import compare
    from ocp.distribution.measures import squeeze_deviation

    spec, limit, nominal, one, task, d, written = pan_limited
    got = squeeze_deviation(task.system, written)["transport"]
    assert got > 1e-3
    # the phase's first sample is the end of gripping (it belongs to the gripping phase): deviation 0
    # there in the written nominal, while the QP already moves load at that instant
    qp = d.objective.copy()
    qp[0] = 0.0
    assert got == pytest.approx(2 * np.trapezoid(qp, d.t), rel=1e-9)
    assert abs(squeeze_deviation(task.system, nominal)["transport"]) < 1e-12
    notes = compare(nominal, written, labels=("coordinated", "distributed"), system=system_of(spec)).info["notes"]
    assert any(n.startswith("distributed: squeeze deviation") and f"{got:.6g}" in n for n in notes), notes


def _rates_and_bends(nominal, t_from: float):
    """By numpy, after ``t_from`` (the transport, its first two samples left out): the largest
    |q̈ − d q̇/dt| (central differences), and the largest second difference of a τ and of an F over
    dt² (N·m/s², N/s²)."""
    t = nominal.t
    keep = t > t_from + 2.5 * (t[1] - t[0])
    keep[-1] = False
    cols = lambda kind: np.column_stack([nominal.columns[n] for n in nominal.names(f"{kind}.")])  # noqa: E731
    rate = np.abs(cols("ddq") - np.gradient(cols("dq"), t, axis=0))[keep].max()
    moving = t > t_from
    bend = lambda x: np.abs(np.diff(x[moving], 2, axis=0)).max() / (t[1] - t[0]) ** 2  # noqa: E731
    return rate, bend(cols("tau")), bend(cols("F"))


def test_the_written_nominal_where_a_limit_binds_is_smooth_and_ends_at_rest(pan_limited):
    """Where the pan limit binds, the whole-horizon stage's forces bend over its knots (issue 25):
    by numpy on the 0.05 s grid, the written nominal's rate consistency and its torques' and forces'
    second differences are within 2x the coordinated nominal's (the acceptance allows 10x; measured
    1.05x, 1.0x and 1.4x), the smoothness check calls it solved, and it ends at rest with the box:
    joint rates below 1e-6 rad/s and node rates below 1e-9 at t = 4 s."""
    from ocp.results.acceptance import smooth
    from ocp.results.nominal import Status
    from ocp.results.smoothness import CHATTER_TOL, RATE_TOL

    spec, _, coordinated, one, task, d, written = pan_limited
    t0 = spec.phase_times()[1][0]
    got, ref = _rates_and_bends(written, t0), _rates_and_bends(coordinated, t0)
    assert got[0] <= 2 * ref[0] and got[1] <= 2 * ref[1] and got[2] <= 2 * ref[2], (got, ref)
    checked = smooth(written)
    assert checked.meta.status is Status.SOLVED, checked.meta.messages
    assert checked.meta.residuals["smoothness_rate"] < RATE_TOL / 2
    assert checked.meta.residuals["smoothness_chatter"] < CHATTER_TOL
    dq = np.array([written.columns[n][-1] for n in written.names("dq.")])
    assert written.t[-1] == pytest.approx(4.0) and np.abs(dq).max() < 1e-6
    for node in written.nodes:  # a contact node's rate at rest: its compliance times its force's rate
        assert np.abs(written.block("dY", node)[-1]).max() < 1e-9, node
    assert d.rest == (True, True) and d.stage["end"].startswith("rest")
    # the per-sample QP's forces, on the same grid, were not trackable
    chattering = smooth(_book(task.with_forces({1: follower_forces(task.system, 1, one)})))
    assert chattering.meta.status is Status.INACCURATE


def test_the_whole_horizon_stage_is_recorded_for_summary_json(pan_limited):
    """Its passes, the seconds of each and the end conditions, round-tripped through the nominal's
    metadata as summary.json holds it."""
    import json

    from ocp.results.nominal import Meta

    d = pan_limited[5]
    st = d.stage
    assert st["passes"] == d.passes >= 1 and st["passes_made"] == len(st["pass_seconds"]) >= st["passes"]
    assert all(s > 0 for s in st["pass_seconds"])
    assert st["smoothing_time"] == pytest.approx(0.2) and st["start"].startswith("coordinated")
    meta = Meta(method="book", status="solved", distribution={"transport": st})
    back = Meta.from_dict(json.loads(json.dumps(meta.to_dict())))
    assert dict(back.distribution["transport"]) == json.loads(json.dumps(st))
    assert "distribution" not in Meta(method="book", status="solved").to_dict()  # other runs: unchanged


def test_written_torques_meet_an_active_limit_to_1e_9(pan_limited):
    """The one-pass forces, fed to the book, leave the UR5's pan torque 3e-4 (relative) over its
    limit (the nodes and arms move with the forces, whose curvature brings inertial torque); after
    the whole-horizon passes the written nominal's own torques (RNEA with the tool wrench on its
    own joints) keep every limit to 1e-9 relative, with the pan limit active at 10+ samples, the
    object's equation still closed by the leader and the squeeze bound kept.  The smooth forces of
    the whole-horizon stage reach the limit at a few samples between their knots (6 here)."""
    spec, limit, nominal, one, task, d, written = pan_limited
    idx = np.flatnonzero(written.t >= spec.phase_times()[1][0] - 1e-12)
    first = _book(task.with_forces({1: follower_forces(task.system, 1, one)}))
    pan1 = np.abs(first.columns["tau.ur5.shoulder_pan_joint"][idx[1:]])
    assert pan1.max() > limit * (1 + 1e-4)
    assert d.passes >= 2 and d.residual["torque_excess_relative"] <= 1e-9
    for c in spec.contacts:
        arm = load_arm(c.name, c.arm, MODELS, gravity=spec.gravity)
        q, dq, ddq = (np.column_stack([written.columns[f"{k}.{c.name}.{j}"] for j in arm.joint_names])
                      for k in ("q", "dq", "ddq"))
        tau = joint_torques(arm, q, dq, ddq, wrench_from_coords("spatial", written.block("F", c.name)))
        np.testing.assert_allclose(np.column_stack([written.columns[f"tau.{c.name}.{j}"] for j in arm.joint_names]),
                                   tau, atol=1e-9)
        assert np.all(np.abs(tau) <= arm.effort_limit * (1 + 1e-9)), c.name
    pan = np.abs(written.columns["tau.ur5.shoulder_pan_joint"][idx])
    assert (pan >= limit * (1 - 1e-9)).sum() >= 3
    np.testing.assert_allclose(d.torques["ur5"][:, 0], written.columns["tau.ur5.shoulder_pan_joint"][idx], atol=1e-12)
    residual, scale = hand_object_equation(spec, written, idx, {c: written.block("F", c)[idx] for c in CONTACTS})
    assert np.abs(residual).max() / scale < 1e-9
    box = written.block("Y", spec.object.name)[idx, :3]
    for c in CONTACTS:
        inward = box - written.block("Y", c)[idx, :3]
        inward /= np.linalg.norm(inward, axis=1)[:, None]
        assert np.all(np.einsum("ki,ki->k", written.block("F", c)[idx, :3], inward) >= 10.0 - 1e-7), c


def test_a_limit_left_exceeded_makes_the_nominal_inaccurate(pan_limited, monkeypatch):
    """With the second stage cut to no pass, the per-sample QP's forces leave the written pan torque
    over its limit: the nominal is not 'solved' (INACCURATE, which the CLI exits 1 on) and its
    message names the joint, the limit and the excess its own torque columns show."""
    import functools
    import re

    import ocp.distribution as dist_mod
    from ocp.results.nominal import Status

    spec, limit = pan_limited[0], pan_limited[1]
    monkeypatch.setattr(dist_mod, "meet_torque_limits", functools.partial(dist_mod.meet_torque_limits, passes=0))
    nom = solve(spec, method="book")
    assert nom.meta.status is Status.INACCURATE and not nom.meta.status.ok
    idx = np.flatnonzero(nom.t >= spec.phase_times()[1][0] - 1e-12)[1:]
    pan = np.abs(nom.columns["tau.ur5.shoulder_pan_joint"][idx])
    excess = (pan.max() - limit) / limit
    assert excess > 1e-4
    msg = next(m for m in nom.meta.messages if "above its effort limit" in m)
    assert "ur5.shoulder_pan_joint" in msg and f"{limit:.4g}" in msg, msg
    assert float(re.search(r"shoulder_pan_joint (\S+) relative", msg).group(1)) == pytest.approx(excess, rel=0.05)
    assert f"t = {nom.t[idx][np.argmax(pan)]:.4g} s" in msg, msg


def _coordinated(dt: float):
    """The coordinated showcase on a ``dt`` grid, by the book with its joints."""
    return solve(load_data({**spec_data(SHOWCASE), "dt": dt}), method="book")


def _acceptance(dt: float):
    """Issue 25's acceptance on the pan-limited showcase at ``dt``: the distributed nominal
    (through ocp.pipeline.solve) solved, its rate consistency and second differences within 10x
    the coordinated nominal's (numpy), at rest at t = 4 s, every torque (RNEA with the tool
    wrench on its own joints) within its limit to 1e-9, the stage recorded for summary.json."""
    from ocp.results.nominal import Status

    spec, limit = pan_limited_spec(dt)
    nom, ref = solve(spec, method="book"), _coordinated(dt)
    assert nom.meta.status is Status.SOLVED, nom.meta.messages
    t0 = spec.phase_times()[1][0]
    got, want = _rates_and_bends(nom, t0), _rates_and_bends(ref, t0)
    assert all(g <= 10 * w for g, w in zip(got, want)), (got, want)
    dq = np.array([nom.columns[n][-1] for n in nom.names("dq.")])
    assert np.abs(dq).max() < 1e-6
    for c in spec.contacts:
        arm = load_arm(c.name, c.arm, MODELS, gravity=spec.gravity)
        q, dq_, ddq = (np.column_stack([nom.columns[f"{k}.{c.name}.{j}"] for j in arm.joint_names])
                       for k in ("q", "dq", "ddq"))
        tau = joint_torques(arm, q, dq_, ddq, wrench_from_coords("spatial", nom.block("F", c.name)))
        assert np.all(np.abs(tau) <= arm.effort_limit * (1 + 1e-9)), c.name
    rec = nom.meta.distribution["transport"]
    assert rec["end"].startswith("rest") and rec["passes_made"] == len(rec["pass_seconds"]) >= 1
    return spec, limit, nom, ref


@pytest.mark.slow
def test_acceptance_on_a_0_02_s_grid_and_the_nominal_is_tracked():
    """At dt 0.02 (measured: |q̈ − dq̇/dt| 0.0103 against 0.0020 rad/s², Δ²τ/dt² 57 against 49 N·m/s²,
    Δ²F/dt² 40 against 18 N/s², |q̇| 5.5e-15 rad/s at t = 4 s, 6 passes), and the forward simulation
    with joint PD gains 2000 and 90 (as `ocp simulate --kp 2000 --kd 90`) stays within its default
    tolerance 1e-3 (m or rad) of the nominal."""
    from ocp.outputs.simulate import simulate

    spec, _, nom, _ = _acceptance(0.02)
    sim = simulate(system_of(spec), nom, kp=2000.0, kd=90.0)
    assert max(sim.deviation.values()) <= 1e-3, sim.deviation


# ------------------------------------------- the per-sample QP against the collocation's optimal mode

def pan_limited_spec(dt: float):
    """The showcase, transport distributed, on a ``dt`` grid, the UR5's shoulder pan effort limit
    set to 90 % of what the coordinated forces need in the transport phase (the benchmark's case:
    the pan torque is the squeeze's moment about the UR5's vertical base axis)."""
    data = distributed_data(dt=dt, min_squeeze=10.0)
    free = solve(load_data(data), method="book")
    spec = load_data(data)
    ur5 = load_arm("ur5", spec.contacts[0].arm, MODELS)
    moving = free.t > spec.phase_times()[1][0]
    effort = ur5.effort_limit.copy()
    effort[0] = 0.9 * float(np.abs(free.columns["tau.ur5.shoulder_pan_joint"][moving]).max())
    data["contacts"][0]["arm"]["limits"] = {"effort": effort.tolist()}
    return load_data(data), float(effort[0])


def box_rotation(nominal, k):
    """The box's rotation matrix at sample k (its rotation vector by Rodrigues' formula)."""
    v = nominal.block("Y", "box")[k, 3:]
    a = np.linalg.norm(v)
    if a < 1e-15:
        return np.eye(3)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / a
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K
