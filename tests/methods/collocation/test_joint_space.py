"""Collocation in joint space (``joint_space: true``) and coordinated forces in feasibility mode.

References, all independent of the NLP: the book example's closed form (262)-(263) and the book
method's IK/torques; numeric Pinocchio (``pin.forwardKinematics``, ``pin.rnea``, the frame
Jacobian) evaluated on the nominal's joint columns; another solver (fatrop); the book method's
Stage-1 coordinated forces; the CLI's exit code.
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from scipy.interpolate import CubicSpline

from collocation_setup import collocate
from conftest import spec_data
from ocp import pipeline
from ocp.arms import joint_torques, load_arm, wrench_from_coords
from ocp.distribution.measures import rate_consistency
from ocp.errors import ModelError, SolveError, SpecError
from ocp.results.nominal import Status
from ocp.spec import parse

MODELS = Path(__file__).resolve().parents[3] / "models"
G, M_ARM = 9.81, 12.5


def book_data(dt: float, effort=None) -> dict:
    data = spec_data("book_linear")
    data["dt"] = dt
    if effort is not None:
        data["contacts"][0]["arm"]["limits"] = {"effort": [effort]}
    return data


# The planar example (docs/examples.md, 'Planar example') held by its two planar 3R arms (models/planar_two_arm.yaml):
# arm1's base at the origin, arm2's at x = 1 m turned half a turn about z (its tool offset too,
# so its node frame is again a rotation about +y).
PLANAR = spec_data("planar_two_arm")
PLANAR_ARMS = {c["name"]: c["arm"] for c in PLANAR["contacts"]}


def planar_data(dt: float, effort2=None) -> dict:
    data = spec_data("planar_two_arm")
    data["dt"] = dt
    if effort2 is not None:
        data["contacts"][1]["arm"]["limits"] = {"effort": effort2}
    return data


def away(nom, k=3):
    return ~nom.boundary_mask(k * (nom.t[1] - nom.t[0]))


@pytest.fixture(scope="module")
def planar():
    """Feasibility, mesh points on the output grid (3 s / 150 = dt), so closure holds at every sample."""
    spec = parse(planar_data(0.02), MODELS)
    return spec, collocate(spec, joint_space=True, intervals=150)


# ------------------------------------------------------------------------ book example (line)

def test_book_joint_space_is_closed_form_and_book_method():
    """1-DOF prismatic arms: q = Y and tau = m (ddq + g) + F (262)-(263); equal to the book method."""
    spec = parse(book_data(0.005), MODELS)
    errs = []
    for N in (800, 1600):
        nom = pipeline.solve(spec, method="collocation", joint_space=True, intervals=N)  # add_joints keeps them
        assert nom.meta.status is Status.SOLVED
        for a in ("arm1", "arm2"):
            q, ddq, tau = (nom[f"{k}.{a}.slide"] for k in ("q", "ddq", "tau"))
            F = nom[f"F.{a}.z"]
            np.testing.assert_allclose(q, nom[f"Y.{a}.z"], atol=1e-12, rtol=0)
            # dY from the rows (exact for these algebraic nodes), dq the joint polynomial's derivative:
            # they converge as h³ (measured 6.5e-7 of max |dY| at N = 800, 8e-8 at 1600)
            dY = nom[f"dY.{a}.z"]
            assert np.abs(nom[f"dq.{a}.slide"] - dY).max() <= (1e-6 if N == 800 else 1.5e-7) * np.abs(dY).max()
            np.testing.assert_allclose(tau, M_ARM * (ddq + G) + F, atol=1e-6, rtol=0)
        if N == 800:
            book = pipeline.solve(spec, method="book")
            # docs/examples.md, 'Book example' sanity values at t = 0
            assert nom["tau.arm1.slide"][0] == pytest.approx(407.9, abs=0.05)
            assert nom["tau.arm2.slide"][0] == pytest.approx(82.6, abs=0.05)
        m = away(nom)
        for a in ("arm1", "arm2"):
            np.testing.assert_allclose(nom[f"q.{a}.slide"][m], book[f"q.{a}.slide"][m], atol=1e-9, rtol=0)
        errs.append(max(np.abs(nom[f"tau.{a}.slide"] - book[f"tau.{a}.slide"])[m].max() for a in ("arm1", "arm2")))
    # ddq is the collocation polynomial's second derivative: O(h^2) (3.4e-3 N at h = 5 ms)
    assert errs[0] < 5e-3 and errs[1] < errs[0] / 3


def test_effort_needs_joint_space():
    spec = parse(book_data(0.04), MODELS)
    # the spec layer's check (checks_collocation), applied to the caller's overrides too
    with pytest.raises(SpecError, match=r"^collocation\.objective\.effort: .*joint_space: true"):
        collocate(spec, mode="optimal", objective={"effort": 1.0}, intervals=10)
    with pytest.raises(SpecError, match=r"^collocation\.objective\.posture: .*joint_space: true"):
        collocate(spec, mode="optimal", objective={"posture": 1.0}, intervals=10)


def test_redundant_arms_in_feasibility_mode_follow_the_posture_rule():
    """Planar 3R arms on the line example's vertical contacts (3 joints, 1 closure row): the
    feasibility NLP minimizes the posture term alone; its joints are, to the collocation's accuracy,
    the book pipeline's IK redundancy rule (the pointwise nearest configuration to q_ref).  The
    joint limits are left out of the NLP: the IK knows none of the torque limits that the NLP
    would otherwise enforce (and these arms' torques exceed)."""
    data = book_data(0.04)
    for c in data["contacts"]:
        c["arm"] = {"urdf": "urdf/planar_3r.urdf", "frame": "contact", "q_guess": [0.3, 0.6, -0.4]}
    spec = parse(data, MODELS)
    col = pipeline.solve(spec, method="collocation", joint_space=True, intervals=100,
                         limits={"position": False, "velocity": False, "torque": False})
    assert col.meta.status is Status.SOLVED
    book = pipeline.solve(spec, method="book")
    m = away(col)
    for a in ("arm1", "arm2"):
        for j in ("joint1", "joint2", "joint3"):
            np.testing.assert_allclose(col[f"q.{a}.{j}"][m], book[f"q.{a}.{j}"][m], atol=1e-6, rtol=0,
                                       err_msg=f"{a}.{j}")
        assert col.meta.residuals[f"closure.{a}"] < 1e-8


# ------------------------------------------------------------------------ planar, numeric Pinocchio

def pin_node(arm: dict):
    model = pin.buildModelFromXML((MODELS / arm["urdf"]).read_text())
    base = pin.SE3(pin.rpy.rpyToMatrix(*arm.get("base", {}).get("rpy", [0, 0, 0])),
                   np.array(arm.get("base", {}).get("xyz", [0.0, 0.0, 0.0])))
    tool = pin.SE3(pin.rpy.rpyToMatrix(*arm.get("tool_offset", {}).get("rpy", [0, 0, 0])),
                   np.array(arm.get("tool_offset", {}).get("xyz", [0.0, 0.0, 0.0])))
    model.gravity.linear = base.rotation.T @ np.array([0.0, 0.0, -G])
    return model, model.createData(), base, tool, model.getFrameId(arm["frame"])


def test_planar_joint_space_matches_numeric_pinocchio(planar):
    spec, nom = planar
    assert nom.meta.status is Status.SOLVED
    for name, arm in PLANAR_ARMS.items():
        model, data, base, tool, fid = pin_node(arm)
        joints = [f"joint{j}" for j in (1, 2, 3)]
        q, dq, ddq, tau = (np.column_stack([nom[f"{k}.{name}.{j}"] for j in joints]) for k in ("q", "dq", "ddq", "tau"))
        Y, F = nom.block("Y", name), nom.block("F", name)
        for k in range(nom.t.size):
            pin.forwardKinematics(model, data, q[k])
            pin.updateFramePlacements(model, data)
            oMn = base * data.oMf[fid] * tool
            c, s = np.cos(Y[k, 2]), np.sin(Y[k, 2])
            np.testing.assert_allclose(oMn.translation[[0, 2]], Y[k, :2], atol=1e-8, rtol=0)
            np.testing.assert_allclose(oMn.rotation, [[c, 0, s], [0, 1, 0], [-s, 0, c]], atol=1e-8, rtol=0)
            Jf = pin.computeFrameJacobian(model, data, q[k], fid, pin.LOCAL_WORLD_ALIGNED)
            r = data.oMf[fid].rotation @ tool.translation  # node origin seen from the tool frame origin
            J = np.vstack([base.rotation @ (Jf[:3] - pin.skew(r) @ Jf[3:]), base.rotation @ Jf[3:]])
            W = np.array([F[k, 0], 0.0, F[k, 1], 0.0, F[k, 2], 0.0])
            expected = pin.rnea(model, data, q[k], dq[k], ddq[k]) + J.T @ W
            np.testing.assert_allclose(tau[k], expected, atol=1e-6, rtol=0)
        # dq, ddq are the time derivatives of q (finite differences, interior samples)
        dt = nom.t[1] - nom.t[0]
        m = away(nom)[1:-1]
        np.testing.assert_allclose(np.gradient(q, dt, axis=0)[1:-1][m], dq[1:-1][m], atol=5e-3)
        assert np.all(np.abs(tau) <= np.array([150.0, 100.0, 40.0]))  # URDF limits, inside the NLP


@pytest.mark.heavy
def test_joint_space_ipopt_and_fatrop_agree():
    spec = parse(planar_data(0.05), MODELS)
    a = collocate(spec, joint_space=True, intervals=60, solver="ipopt")
    b = collocate(spec, joint_space=True, intervals=60, solver="fatrop")
    assert a.meta.status is Status.SOLVED and b.meta.status is Status.SOLVED
    for name in a.names():
        if name.split(".")[0] in ("q", "dq", "ddq", "tau", "Y", "F"):
            np.testing.assert_allclose(b[name], a[name], atol=1e-6, rtol=0, err_msg=name)


@pytest.mark.heavy
def test_optimal_mode_with_active_torque_limit_keeps_every_bound(planar):
    """arm2's elbow needs 39.7 N*m with the prescribed forces; limited to 38 N*m, the free follower
    forces of the transport are redistributed so that every limit holds at every output sample."""
    _, feasible = planar
    assert np.abs(feasible["tau.arm2.joint2"]).max() > 39.0
    effort2 = [150.0, 38.0, 40.0]
    spec = parse(planar_data(0.01, effort2=effort2), MODELS)
    nom = collocate(spec, joint_space=True, intervals=60, mode="optimal", objective={"internal_force": 1.0, "effort": 1e-3})
    assert nom.meta.status is Status.SOLVED
    limits = {"arm1": [150.0, 100.0, 40.0], "arm2": effort2}
    for name, eff in limits.items():
        for j, e in zip((1, 2, 3), eff):
            assert np.abs(nom[f"tau.{name}.joint{j}"]).max() <= e + 1e-6
            assert np.abs(nom[f"dq.{name}.joint{j}"]).max() <= 3.0 + 1e-6
            assert np.abs(nom[f"q.{name}.joint{j}"]).max() <= np.pi + 1e-6
    assert np.abs(nom["tau.arm2.joint2"]).max() == pytest.approx(38.0, abs=1e-5)  # active
    # The torques are those of the motion: RNEA (Pinocchio) on the nominal's q with q̇, q̈ by
    # differentiating q (a cubic spline per phase, its ends left out) agrees with the written
    # torques to 8 % of their size (4.5 % measured) and keeps the limited elbow within 3 % of its limit (1.8 %).  (With q
    # algebraic, the optimal mode put velocity changes into jumps of q̇ at mesh points: 74 % and
    # 55 N·m; rate_consistency measured 98 rad/s², now 9 rad/s²: q̈ jumps at mesh points.)
    assert max(v for k, v in rate_consistency(pipeline.system_of(spec), nom).items() if k.startswith("q.")) < 15.0
    for name in limits:
        arm = load_arm(name, PLANAR_ARMS[name], MODELS, gravity=G)
        for t0, t1 in spec.phase_times():
            idx = np.flatnonzero((nom.t >= t0 - 1e-12) & (nom.t <= t1 + 1e-12))
            q = np.column_stack([nom[f"q.{name}.joint{j}"] for j in (1, 2, 3)])[idx]
            spline, inner = CubicSpline(nom.t[idx], q), slice(3, -3)
            tt = nom.t[idx][inner]
            tau = joint_torques(arm, q[inner], spline(tt, 1), spline(tt, 2),
                                wrench_from_coords(spec.space, nom.block("F", name)[idx][inner]))
            written = np.column_stack([nom[f"tau.{name}.joint{j}"] for j in (1, 2, 3)])[idx][inner]
            assert np.abs(tau - written).max() < 0.08 * np.abs(written).max(), name
            if name == "arm2":
                assert np.abs(tau[:, 1]).max() <= 38.0 * 1.03


# ------------------------------------------------------------------------ infeasible limits

def test_torque_limit_below_gravity_load_is_infeasible_and_named(tmp_path):
    """arm1 needs about 408 N (docs/examples.md, 'Book example'); an effort limit of 100 N cannot hold."""
    spec = parse(book_data(0.04, effort=100.0), MODELS)
    with pytest.raises(SolveError) as err:
        collocate(spec, joint_space=True, intervals=100)
    assert err.value.status is Status.INFEASIBLE
    assert re.search(r"torque_limit\[[^\]]*arm=arm1, joint=slide\]", str(err.value))

    data = book_data(0.04, effort=100.0)
    for c in data["contacts"]:
        c["arm"]["urdf"] = str(MODELS / c["arm"]["urdf"])
    data["collocation"] = {"joint_space": True, "intervals": 100}
    path = tmp_path / "infeasible.yaml"
    path.write_text(yaml.safe_dump(data))
    out = subprocess.run([sys.executable, "-m", "ocp", "solve", str(path), "--method", "collocation", "--out",
                          str(tmp_path / "out"), "--no-plots"], capture_output=True, text=True)
    assert out.returncode != 0
    assert "infeasible" in out.stderr and "torque_limit[" in out.stderr


# ------------------------------------------------------------------------ coordinated forces

@pytest.mark.heavy
def test_coordinated_forces_in_feasibility_mode_agree_with_book():
    """Stage-1 follower forces as functions of the NLP's end-of-gripping state (spatial example)."""
    spec = parse(spec_data("spatial_three_arm"), MODELS)
    book = pipeline.solve(spec, method="book", joints=False)
    nom = collocate(spec, intervals=150)
    assert nom.meta.status is Status.SOLVED
    m = away(nom)
    for name in nom.names("Y."):
        np.testing.assert_allclose(nom[name][m], book[name][m], atol=1e-7, rtol=0, err_msg=name)
    for name in nom.names("F."):
        np.testing.assert_allclose(nom[name][m], book[name][m], atol=1e-4, rtol=0, err_msg=name)
