"""``ocp reach`` and the start check of ``ocp validate`` (:mod:`ocp.outputs.reach`), against the solved
nominal's joint columns and numeric Pinocchio."""
from __future__ import annotations

import re
import subprocess
import sys
import time

import numpy as np
import pinocchio as pin
import pytest
import yaml

from closed_forms import MODELS
from ocp.arms import limited_inverse_kinematics, load_arm
from ocp.cli import main
from ocp.errors import ModelError, SpecError
from ocp.outputs import reach as reach_mod
from ocp.pipeline import solve, system_of
from ocp.spec import parse

# the shipped specs on a coarser grid, checked on every 2nd sample
COARSE = {"planar_two_arm": 0.01, "spatial_three_arm": 0.02}


def _data(name: str, **changes) -> dict:
    data = yaml.safe_load((MODELS / f"{name}.yaml").read_text())
    data["dt"] = COARSE[name]
    for c in data["contacts"]:  # so that a copy written elsewhere finds its URDF
        c["arm"]["urdf"] = str(MODELS / c["arm"]["urdf"])
    data.update(changes)
    return data


def reach(spec, **kw):
    """``ocp reach``'s report of a spec: the IK along its book nominal without joints."""
    return reach_mod.reach(system_of(spec), solve(spec, method="book", joints=False), **kw)


def check_start(spec) -> None:
    """``ocp validate``'s start check of a spec."""
    reach_mod.check_start(system_of(spec))


@pytest.fixture(scope="module", params=sorted(COARSE))
def solved(request):
    """(name, data, spec, its reach report, its book nominal with joints)."""
    data = _data(request.param)
    spec = parse(data, MODELS)
    return request.param, data, spec, reach(spec, stride=2), solve(spec, method="book")


def _pinocchio(spec, name: str):
    arm = next(c.arm for c in spec.contacts if c.name == name)
    model = pin.buildModelFromXML((MODELS / arm.urdf).read_text())
    return arm, model, model.getFrameId(arm.frame)


def test_every_arm_reachable_and_its_nearest_limit_is_the_nominals(solved):
    name, _, spec, rep, nom = solved
    assert len(rep.arms) == len(spec.contacts) and rep.stride == 2
    assert rep.samples == (rep.total - 1) // 2 + 1 + ((rep.total - 1) % 2 > 0)
    for a in rep.arms:
        assert a.reachable, a.failure
        _, model, _ = _pinocchio(spec, a.name)
        joints = list(model.names)[1:]
        assert a.joint_names == tuple(joints)
        q = np.column_stack([nom[f"q.{a.name}.{j}"] for j in joints])
        dq = np.column_stack([nom[f"dq.{a.name}.{j}"] for j in joints])
        dist = np.minimum(q - model.lowerPositionLimit, model.upperPositionLimit - q)
        reference = dist.min()
        # the checked samples are the nominal's every 2nd one and the last: the same joints there
        on = np.searchsorted(nom.t, a.t)
        assert np.abs(nom.t[on] - a.t).max() < 1e-12 and len(a.t) == rep.samples
        assert np.abs(q[on] - a.q).max() < 1e-8
        # within the stride's resolution: a joint moves at most max|dq| * gap between two samples
        found = a.limit_distance[a.nearest_joint]
        assert reference - 1e-9 <= found <= reference + np.abs(dq).max() * rep.gap
        assert found == pytest.approx(dist[on].min(), abs=1e-8)


def test_manipulability_at_the_start_is_pinocchios(solved):
    name, data, spec, rep, _ = solved
    rows = {"planar": [0, 2, 4], "spatial": [0, 1, 2, 3, 4, 5]}[spec.space]
    for a in rep.arms:
        arm, model, fid = _pinocchio(spec, a.name)
        offset = next(c["arm"].get("tool_offset") or {} for c in data["contacts"] if c["name"] == a.name)
        assert not np.any(offset.get("xyz", [0, 0, 0]))  # the node origin is the tool frame's
        J = pin.computeFrameJacobian(model, model.createData(), a.q[0], fid, pin.LOCAL_WORLD_ALIGNED)[rows]
        w = np.sqrt(np.linalg.det(J @ J.T))
        assert w > 1e-3
        assert a.manipulability[0] == pytest.approx(w, abs=1e-9)
        assert a.manipulability.min() <= a.manipulability[0]


def test_the_suggested_q_guess_gives_the_same_start(solved):
    name, data, spec, rep, nom = solved
    for i, a in enumerate(rep.arms):
        assert a.q_guess != list(data["contacts"][i]["arm"]["q_guess"])  # not the spec's own
        assert np.abs(np.asarray(a.q_guess) - a.q[0]).max() <= 5e-7
        data["contacts"][i]["arm"]["q_guess"] = a.q_guess
    again = parse(data, MODELS)
    check_start(again)  # reachable from the suggestions
    z = np.zeros((1, nom.block("Y", rep.arms[0].name).shape[1]))
    for i, a in enumerate(rep.arms):
        c = again.contacts[i]
        arm = load_arm(c.name, c.arm, again.base_dir, gravity=again.gravity)
        ik, _ = limited_inverse_kinematics(arm, again.space, nom.t[:1], nom.block("Y", c.name)[:1], z, z)
        assert np.abs(ik.q[0] - a.q[0]).max() < 1e-9


def test_validate_refuses_a_base_5_m_away(tmp_path):
    data = _data("planar_two_arm")
    data["contacts"][1]["arm"]["base"]["xyz"] = [6.0, 0.0, 0.0]
    path = tmp_path / "far.yaml"
    path.write_text(yaml.safe_dump(data))
    r = subprocess.run([sys.executable, "-m", "ocp", "validate", str(path)], capture_output=True, text=True)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "contacts[1].arm.base" in r.stderr and "'arm2'" in r.stderr and "residual" in r.stderr
    assert "Traceback" not in r.stderr and "valid (" not in r.stdout


def test_the_start_check_names_a_bad_q_guess_and_is_fast():
    data = _data("spatial_three_arm")
    spec = parse(data, MODELS)
    check_start(spec)  # warm: the arms' functions built
    tic = time.perf_counter()
    check_start(spec)
    assert time.perf_counter() - tic < 1.0  # three arms, one IK sample each
    # the mirrored guess: the IK converges beyond the shoulder's limit; other starts reach it inside
    data["contacts"][2]["arm"]["q_guess"] = [-2.84, 1.09, -2.26, -1.98, 1.27, 1.57]
    with pytest.raises(SpecError) as err:
        check_start(parse(data, MODELS))
    assert err.value.path == "contacts[2].arm.q_guess" and "'arm3'" in str(err.value)


def test_reach_finds_where_a_low_base_first_fails():
    """arm1's base 0.15 m lower: its start is in reach, the end of the lift is not.  The planar 3R
    reaches the wrist point (joint 3) within l1 + l2 of the shoulder (lengths from Pinocchio)."""
    data = _data("planar_two_arm")
    data["contacts"][0]["arm"]["base"] = {"xyz": [0.0, 0.0, -0.15]}
    spec = parse(data, MODELS)
    check_start(spec)  # the start is reachable: validate passes
    rep = reach(spec)
    a = rep.arms[0]
    assert not a.reachable and rep.arms[1].reachable
    t_fail, phase, residual, message = a.failure
    assert phase == "transport" and "arm1" in message and residual >= 0
    _, model, fid = _pinocchio(spec, "arm1")
    l1, l2 = (np.linalg.norm(model.jointPlacements[k].translation) for k in (2, 3))
    tool = model.frames[fid].placement.translation  # the contact frame in joint 3's frame
    nom = solve(spec, method="book", joints=False)
    Y = nom.block("Y", "arm1")
    x, z, th = Y.T
    wrist = np.column_stack([x - tool[0] * np.cos(th), z + 0.15 + tool[0] * np.sin(th)])
    out = nom.t[np.linalg.norm(wrist, axis=1) > l1 + l2]
    assert out.size and a.t[-1] < t_fail <= out[0] + 1e-12  # never beyond the geometric reach
    # a solve fails at the same place, to the stride (it stops earlier than the reach: joint 2
    # runs into its 3 rad/s velocity limit as the arm stretches out)
    with pytest.raises(ModelError) as err:
        solve(spec, method="book")
    t_solve = float(re.search(r"arm 'arm1'.* at t = ([0-9.e+-]+) s", str(err.value)).group(1))
    assert t_solve <= t_fail <= t_solve + rep.gap + 1e-12
    assert a.manipulability.min() < 0.5 * a.manipulability[0]  # it was stretching out


def test_cli_reach_prints_the_table(tmp_path, capsys):
    path = tmp_path / "planar.yaml"
    path.write_text(yaml.safe_dump(_data("planar_two_arm")))
    assert main(["reach", str(path), "--stride", "10", "--verbose"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert "every 10th of the 301 samples" in out[0]
    assert out[-1].startswith("ocp reach: checked 2 arm(s)") and "every arm reachable" in out[-1]
    rows = [line for line in out if line.startswith(("arm1 ", "arm2 "))]
    assert len(rows) == 2 + 2 * 3  # an arm table, then a row per joint
    spec = parse(_data("planar_two_arm"), MODELS)
    rep = reach(spec, stride=10)
    assert rep.samples == 31 and rep.gap == pytest.approx(0.1)
    assert reach(spec).stride == 2  # by default at most 200 of the 301 samples
    assert "[" + ", ".join(repr(v) for v in rep.arms[0].q_guess) + "]" in rows[0]
