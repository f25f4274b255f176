"""The optimal mode's objective terms, each at a known point against a hand computation."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from closed_forms import planar_follower_force, rot
from collocation_setup import options_of, task_of
from conftest import shipped_spec

from ocp.methods.collocation.objectives import (
    Coordination,
    Effort,
    ForceRate,
    InternalForce,
    Jerk,
    Objective,
    PathPoint,
    objective_for,
)
from ocp.methods.collocation.problem import ElasticDAE

WEIGHTS = {"coordination": 1e4, "jerk": 1e-6, "force_rate": 1e-4, "internal_force": 1e-2}


@pytest.fixture(scope="module")
def planar():
    """The planar example in optimal mode: p = (Y of arm1, arm2: x, z, ry; F of arm2)."""
    spec = shipped_spec("planar_two_arm")
    return ElasticDAE(task_of(spec), options_of(spec, mode="optimal", objective=WEIGHTS))


def _point(dae, rng, **given):
    L = dae.L
    vals = {k: ca.DM(rng.normal(size=L.n_p)) for k in ("p", "dp", "ddp", "dddp")}
    vals.update(Y=ca.DM(rng.normal(size=dae.model.size)), Fs=ca.DM(rng.normal(size=3)), R0=ca.DM(np.eye(2)))
    vals.update(given)
    return PathPoint(t=0.0, **vals)


def _num(x) -> float:
    return float(ca.DM(x))


def test_layout_of_the_planar_optimal_problem(planar):
    assert planar.L.p_labels == ("Y.arm1.x", "Y.arm1.z", "Y.arm1.ry", "Y.arm2.x", "Y.arm2.z", "Y.arm2.ry",
                                 "F.arm2.x", "F.arm2.z", "F.arm2.ry")
    assert list(planar.objective.terms) == ["coordination", "jerk", "force_rate", "internal_force"]


def test_force_rate_is_the_squared_rate_of_the_free_forces(planar):
    dp = np.arange(9.0)
    x = _point(planar, np.random.default_rng(0), dp=ca.DM(dp))
    assert _num(ForceRate(planar.L).value(x)) == pytest.approx(6**2 + 7**2 + 8**2, rel=1e-15)


def test_jerk_of_algebraic_contacts_is_their_third_derivative(planar):
    dddp = np.linspace(-1, 1, 9)
    x = _point(planar, np.random.default_rng(1), dddp=ca.DM(dddp))
    assert _num(Jerk(planar.L).value(x)) == pytest.approx(np.sum(dddp[:6] ** 2), rel=1e-14)


def test_coordination_is_the_deviation_from_the_rigidly_carried_grip(planar):
    Yp_grip, Y_grip = planar.grip_state
    a, shift = 0.3, np.array([0.1, -0.05])
    Yp = np.r_[Yp_grip[:2] + shift, Yp_grip[2] + a]  # the object moved and turned by 0.3 rad
    target = []
    for j in range(2):  # each contact pose carried with the object, by hand
        y = Y_grip[3 * j:3 * j + 3]
        target.append(np.r_[Yp[:2] + rot(a) @ (y[:2] - Yp_grip[:2]), y[2] + a])
    delta = np.array([1e-3, -2e-3, 3e-3, 0.0, 4e-3, -1e-3])
    p = np.r_[np.concatenate(target) + delta, np.zeros(3)]
    Y = np.r_[p[:6], Yp]
    x = _point(planar, np.random.default_rng(2), p=ca.DM(p), Y=ca.DM(Y))
    assert _num(Coordination(planar.L, planar.grip_state).value(x)) == pytest.approx(np.sum(delta**2), rel=1e-9)


def test_internal_force_is_the_object_frame_change_of_the_squeeze(planar):
    w_grip = planar_follower_force([1.0])[0]  # arm2's object-frame wrench at the end of gripping
    assert np.allclose(planar.grip_forces_object_frame, w_grip, atol=1e-12)
    th, delta = 0.25, np.array([2.0, -1.0, 0.5])
    R0 = rot(th)  # the object's world rotation at θ (as in the closed form's f2 = R0 w2)
    w = w_grip + delta
    Fs = np.r_[R0 @ w[:2], w[2]]
    term = InternalForce(planar.model.space, 1, planar.grip_forces_object_frame)
    x = _point(planar, np.random.default_rng(3), Fs=ca.DM(Fs), R0=ca.DM(R0))
    assert _num(term.value(x)) == pytest.approx(np.sum(delta**2), rel=1e-12)


def test_effort_is_the_squared_torques(planar):
    x = _point(planar, np.random.default_rng(4), tau=ca.DM([1.0, -2.0, 3.0]))
    assert _num(Effort().value(x)) == pytest.approx(14.0, rel=1e-15)


def test_the_objective_sums_weighted_terms_and_names_each_once(planar):
    obj = Objective()
    obj.add("force_rate", ForceRate(planar.L), 2.0)
    obj.add("effort", Effort(), 0.5)
    with pytest.raises(ValueError, match="added twice"):
        obj.add("effort", Effort(), 1.0)
    x = _point(planar, np.random.default_rng(5), dp=ca.DM(np.arange(9.0)), tau=ca.DM([2.0]))
    assert _num(obj.density(x)) == pytest.approx(2.0 * (36 + 49 + 64) + 0.5 * 4.0, rel=1e-15)


def test_only_weighted_terms_are_registered():
    spec = shipped_spec("planar_two_arm")
    dae = ElasticDAE(task_of(spec), options_of(spec, mode="optimal", objective={"jerk": 1.0}))
    assert list(objective_for(dae).terms) == ["jerk"]
    assert objective_for(dae).terms["jerk"].weight == 1.0


def test_posture_is_the_squared_distance_of_the_redundant_joints_from_q_ref():
    """Planar 3R arms on the line example (redundant: 3 joints, 1 closure row): in feasibility mode
    the posture term is the only one (the redundancy rule), weight 1."""
    from conftest import MODELS, spec_data
    from ocp.methods.collocation.objectives import Posture
    from ocp.spec import parse

    data = spec_data("book_linear")
    refs = {"arm1": [0.3, 0.6, -0.4], "arm2": [-0.2, 0.5, 0.1]}
    for c in data["contacts"]:
        c["arm"] = {"urdf": "urdf/planar_3r.urdf", "frame": "contact", "q_guess": refs[c["name"]]}
    spec = parse(data, MODELS)
    dae = ElasticDAE(task_of(spec), options_of(spec, joint_space=True, intervals=40))
    assert list(dae.objective.terms) == ["posture"] and dae.objective.terms["posture"].weight == 1.0
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    x = _point(dae, np.random.default_rng(3), q=ca.DM(q))
    expected = np.sum((q[:3] - refs["arm1"]) ** 2) + np.sum((q[3:] - refs["arm2"]) ** 2)
    assert _num(Posture(dae.L.joints).value(x)) == pytest.approx(expected, rel=1e-14)
    # in optimal mode it is switched on by its weight, next to the others
    opt = ElasticDAE(task_of(spec), options_of(spec, joint_space=True, mode="optimal", intervals=40,
                                                    objective={"posture": 2.0, "effort": 1e-3}))
    assert list(opt.objective.terms) == ["effort", "posture", "regularization"]
    assert opt.objective.terms["posture"].weight == 2.0


def test_free_phases_follow_the_systems_phases_and_the_options():
    """Feasibility: none; optimal: the motion phases by default, the named ones otherwise, and a
    ``coordinated`` phase always (book_linear: gripping, lifting, motion; spatial: its motion
    phase is ``coordinated``)."""
    from ocp.methods.collocation.layout import free_phases

    spec = shipped_spec("book_linear")
    system = task_of(spec).system
    optimal = {"mode": "optimal", "objective": {"coordination": 1.0}}
    assert free_phases(system, options_of(spec)) == [False, False, False]
    assert free_phases(system, options_of(spec, **optimal)) == [False, True, True]
    assert free_phases(system, options_of(spec, free_phases=["lifting"], **optimal)) == [False, True, False]
    spatial = shipped_spec("spatial_three_arm")  # gripping (prescribed forces), transport (coordinated)
    assert free_phases(task_of(spatial).system, options_of(spatial, free_phases=[], **optimal)) == [False, True]
