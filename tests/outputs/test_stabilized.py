"""The book's locally stabilized nominals (:mod:`ocp.outputs.stabilized`, Steps 4a–7a, 10a–12a)
on the book example, against hand computations of its statics, rigid transfer and torques (262),
and against an independent integration of the locally stabilized line system."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml
from conftest import MODELS, book_leader_data, spec_data
from scipy.integrate import solve_ivp

from ocp.model.task import Task
from ocp.outputs.stabilized import fitted, stabilized, torque_points
from ocp.pipeline import solve, system_of
from ocp.spec import parse

G, M, M1, M2, CP, CK = 9.81, 25.0, 12.5, 12.5, 20e3, 10e3  # the book's numbers (5.4.5)


def _book(dt=0.002, gripping_only=False):
    data = spec_data("book_linear")
    data["dt"] = dt
    if gripping_only:
        data["phases"] = data["phases"][:1]
    return parse(data, base_dir=MODELS)


def _gripping_statics(Fc2):
    """Hand statics of the book example at rest, object held at 0.2 m: F_c1 balances the weight and
    F_c2; each spring's deformation is its force over its stiffness (offsets ∓0.05 m)."""
    Fc1 = M * G - Fc2
    return Fc1, 0.2 - 0.05 + Fc1 / CP, 0.2 + 0.05 + Fc2 / CK  # F_c1, Y1, Y3


@pytest.fixture(scope="module")
def book_points():
    return torque_points(Task(system_of(_book())), 5)


def test_gripping_end_torques_are_the_statics_with_zero_rates(book_points):
    grip = book_points[0]
    for k, Fc2 in ((0, -40.0), (-1, -100.0)):  # (268): F_c2 = 2 F0 at t = 0, Fs at T_ks
        Fc1, Y1, Y3 = _gripping_statics(Fc2)
        assert grip.tau["arm2"][k, 0] == pytest.approx(M2 * G + Fc2, abs=1e-9)  # (262) at rest
        assert grip.tau["arm1"][k, 0] == pytest.approx(M1 * G + Fc1, abs=1e-9)
        assert grip.q["arm1"][k, 0] == pytest.approx(Y1, abs=1e-12) and grip.q["arm2"][k, 0] == pytest.approx(Y3, abs=1e-12)
        assert np.all(grip.dq["arm1"][k] == 0) and np.all(grip.ddq["arm2"][k] == 0)
    assert grip.tau["arm2"][-1, 0] == pytest.approx(22.625, abs=1e-9)


def test_motion_points_carry_the_nodes_rigidly_with_step9_forces(book_points):
    """Phase 'motion': Y2 = 0.3 + 0.02 sin(2π(t − 2)), F_c2 = −100 + 10 sin(4π(t − 2)); the contacts at
    their end-of-gripping poses shifted by Y2 − 0.2, with Y2's rates; F_c1 from the object's law."""
    mot = book_points[2]
    t = mot.t
    w = 2 * np.pi
    Y2, ddY2 = 0.3 + 0.02 * np.sin(w * (t - 2)), -0.02 * w**2 * np.sin(w * (t - 2))
    dY2 = 0.02 * w * np.cos(w * (t - 2))
    Fc2 = -100.0 + 10.0 * np.sin(2 * w * (t - 2))
    _, Y1s, Y3s = _gripping_statics(-100.0)
    Fc1 = M * (ddY2 + G) - Fc2
    assert np.allclose(mot.q["arm1"][:, 0], Y1s + Y2 - 0.2, atol=1e-12, rtol=0)
    assert np.allclose(mot.q["arm2"][:, 0], Y3s + Y2 - 0.2, atol=1e-12, rtol=0)
    assert np.allclose(mot.dq["arm2"][:, 0], dY2, atol=1e-10, rtol=0)
    assert np.allclose(mot.ddq["arm1"][:, 0], ddY2, atol=1e-9, rtol=0)
    assert np.allclose(mot.tau["arm2"][:, 0], M2 * (ddY2 + G) + Fc2, atol=1e-8, rtol=0)
    assert np.allclose(mot.tau["arm1"][:, 0], M1 * (ddY2 + G) + Fc1, atol=1e-8, rtol=0)


@pytest.mark.parametrize("name", ["book_linear", pytest.param("planar_two_arm", marks=pytest.mark.heavy)])
def test_step9_forces_and_loaded_poses_are_the_book_nominal_for_massless_connections(name):
    """Massless, undamped connections: Newton's law at each point under the rigid motion's rates
    is the book method's nominal there (an integration of the DAE), poses to 1e-9 m and forces to
    1e-6 N; the rigid transfer the arms are put on differs from it by the deformation the motion
    adds (planar: mm)."""
    data = spec_data(name)
    data["dt"] = 0.002
    spec = parse(data, base_dir=MODELS)
    nom, system = solve(spec), system_of(spec)
    m = system.model
    for pts in torque_points(Task(system), 5):
        k = np.searchsorted(nom.t, pts.t - 1e-9)
        Y = np.hstack([nom.block("Y", nm) for nm in m.names])[k]
        F = np.hstack([nom.block("F", nm) for nm in m.names[:-1]])[k]
        assert np.abs(pts.Y_loaded - Y).max() < 1e-9, pts.name
        assert np.abs(pts.F - F).max() < 1e-6, pts.name
        if name == "planar_two_arm" and pts.kind == "motion":
            assert np.abs(pts.Y - Y).max() > 1e-3  # Step 10a's coordinates: the rigid transfer


def test_fit_is_the_straight_line_of_step_6a_through_two_points_and_c2_through_more():
    task = Task(system_of(_book()))
    pts = torque_points(task, 2)
    t = np.linspace(0.0, 1.0, 101)
    tau = fitted(task, pts, t)["tau"]["arm2"][:, 0]
    assert np.allclose(tau, 82.625 + (22.625 - 82.625) * t, atol=1e-10, rtol=0)  # τ(t) of Step 6a
    pts = torque_points(task, 6)
    knots = pts[2].t  # phase 'motion', [2, 4] s

    def tau_at(t):
        return fitted(task, pts, np.asarray(t, float))["tau"]["arm1"][:, 0]

    assert np.allclose(tau_at(knots[1:]), pts[2].tau["arm1"][1:, 0], atol=1e-9, rtol=0)
    d = 1e-5  # one-sided second differences at each interior knot: equal (C²), unlike a linear join
    for tk in knots[1:-1]:
        f = tau_at(tk + d * np.arange(-2, 3))
        left, right = (f[2] - 2 * f[1] + f[0]) / d**2, (f[4] - 2 * f[3] + f[2]) / d**2
        assert abs(left - right) < 1e-3 * max(abs(left), 1.0), (tk, left, right)


def test_stabilized_gripping_matches_an_independent_integration():
    """Gripping only, K = 2: τ linear between the hand torques, q_ref the cubic between the
    hand statics (zero end rates); (262) and the object's law integrated by scipy."""
    spec = _book(dt=0.002, gripping_only=True)
    nom = solve(spec)
    kp, kd = 2e4, 500.0
    res = stabilized(Task(system_of(spec)), nom, 2, kp, kd)
    (F10, Y10, Y30), (F1s, Y1s, Y3s) = _gripping_statics(-40.0), _gripping_statics(-100.0)
    tau0 = np.array([M1 * G + F10, M2 * G - 40.0])
    taus = np.array([M1 * G + F1s, M2 * G - 100.0])
    q0, qs = np.array([Y10, Y30]), np.array([Y1s, Y3s])

    def rhs(t, x):
        q, dq, y2, dy2 = x[:2], x[2:4], x[4], x[5]
        qr, dqr = q0 + (qs - q0) * (3 * t**2 - 2 * t**3), (qs - q0) * (6 * t - 6 * t**2)
        tau = tau0 + (taus - tau0) * t + kp * (qr - q) + kd * (dqr - dq)
        F1, F3 = CP * (q[0] - y2 + 0.05), CK * (q[1] - y2 - 0.05)
        return [*dq, (tau[0] - M1 * G - F1) / M1, (tau[1] - M2 * G - F3) / M2, dy2, (F1 + F3 - M * G) / M]

    ref = solve_ivp(rhs, (0.0, 1.0), [Y10, Y30, 0, 0, 0.2, 0], t_eval=nom.t, rtol=1e-11, atol=1e-12, method="DOP853")
    out = res.nominal
    assert out.meta.method == "book-stabilized" and out.meta.spec_hash == spec.hash
    assert np.abs(out["Y.arm1.z"] - ref.y[0]).max() < 1e-8
    assert np.abs(out["Y.arm2.z"] - ref.y[1]).max() < 1e-8
    assert np.abs(out["Y.object.z"] - ref.y[4]).max() < 1e-8
    assert np.abs(out["dY.object.z"] - ref.y[5]).max() < 1e-6
    F1 = CP * (ref.y[0] - ref.y[4] + 0.05)
    assert np.abs(out["F.arm1.z"] - F1).max() < 1e-4
    assert out.meta.residuals["equilibrium_relative"] < 1e-9
    # it strays from the nominal (the points are static), and says by how much
    dev = out.meta.residuals["stabilized_deviation.Y.object"]
    assert dev == pytest.approx(np.abs(ref.y[4] - nom["Y.object.z"]).max(), abs=1e-8)


def test_leader_conditions_gripping_points_by_hand():
    """The leader held at 0.15 m, F_c2 to −100 N by a smoothstep: at rest the object hangs where
    spring c_p carries its weight less F_c2, the follower where spring c_k carries F_c2."""
    spec = parse(book_leader_data(dt=0.01), base_dir=MODELS)
    grip = torque_points(Task(system_of(spec)), 3)[0]
    for k, Fc2 in ((0, -20.0), (1, -60.0), (2, -100.0)):
        F1 = M * G - Fc2
        Y2 = 0.15 + 0.05 - F1 / CP
        assert grip.Y_loaded[k, 2] == pytest.approx(Y2, abs=1e-12)  # internal order: arm1, arm2, object
        assert grip.q["arm2"][k, 0] == pytest.approx(Y2 + 0.05 + Fc2 / CK, abs=1e-12)
        assert grip.tau["arm1"][k, 0] == pytest.approx(M1 * G + F1, abs=1e-9)
        assert grip.tau["arm2"][k, 0] == pytest.approx(M2 * G + Fc2, abs=1e-9)


def _spec_file(tmp_path, data):
    for c in data["contacts"]:
        c["arm"]["urdf"] = str(MODELS / c["arm"]["urdf"])
    (tmp_path / "grip.yaml").write_text(yaml.safe_dump(data))
    return tmp_path / "grip.yaml"


def _run(*a):
    return subprocess.run([sys.executable, "-m", "ocp", *map(str, a)], capture_output=True, text=True, check=False)


def test_a_stabilized_motion_that_is_not_solved_is_written_as_a_failed_run(tmp_path):
    """A motion whose checks failed (here marked inaccurate) becomes FAILED.json and
    nominal.partial.csv, never a summary.json that reads as a result."""
    import argparse
    import dataclasses

    from ocp.cli.stabilize import _write_folder
    from ocp.results.runfolder import verify

    spec = _book(dt=0.01, gripping_only=True)
    res = stabilized(Task(system_of(spec)), solve(spec), 2, 2e4, 500.0)
    bad = res.nominal.with_meta(status="inaccurate", messages=("containment: made up for the test",))
    args = argparse.Namespace(torque_points=2, kp=2e4, kd=500.0, command_line="ocp simulate")
    folder, solved = _write_folder(tmp_path / "stab", spec, dataclasses.replace(res, nominal=bad), args, tmp_path)
    assert not solved and not (folder / "summary.json").exists()
    head = json.loads((folder / "FAILED.json").read_text())
    assert head["status"] == "inaccurate" and "containment: made up" in head["message"]
    assert head["stabilized"]["torque_points"] == 2 and head["spec"]["hash"] == spec.hash
    assert {"nominal.partial.csv", "torque_points.csv"} <= set(verify(folder, "FAILED.json")["manifest"])


@pytest.mark.heavy
def test_cli_writes_the_stabilized_motion_as_a_run_of_its_own(tmp_path):
    data = spec_data("book_linear")
    data.update(dt=0.002, phases=data["phases"][:1])
    _spec_file(tmp_path, data)
    run = lambda *a: subprocess.run([sys.executable, "-m", "ocp", *map(str, a)], capture_output=True, text=True, check=False)
    src, out = tmp_path / "src", tmp_path / "stab"
    assert run("solve", tmp_path / "grip.yaml", "--out", src, "--no-plots").returncode == 0
    r = run("simulate", src, "--torque-points", "2", "--out", src)
    assert r.returncode == 2 and "--out" in r.stderr
    r = run("simulate", src, "--kp", "20000", "--kd", "500", "--torque-points", "2", "--out", out)
    assert r.returncode in (0, 1), r.stderr
    head = json.loads((out / "summary.json").read_text())
    src_head = json.loads((src / "summary.json").read_text())
    assert head["method"] == "book-stabilized" and head["status"] == "solved"
    assert head["spec_hash"] == src_head["spec_hash"] and head["stabilized"]["torque_points"] == 2
    assert head["tool"] == "ocp-nominals" and "torque_points.csv" in head["manifest"]
    from ocp.results.nominal import read

    nom = read(out)
    pts = np.genfromtxt(out / "torque_points.csv", delimiter=",", names=True)
    assert pts["tauarm2slide"][-1] == pytest.approx(22.625, abs=1e-9)
    assert nom.meta.method == "book-stabilized"
    assert run("plot", out).returncode == 0
    assert run("simulate", src, "--out", tmp_path / "x").returncode == 2  # --out needs --torque-points
