"""The compiled bridge (ocp._pinbridge via ocp.arms.bridge) against numeric Pinocchio.

Every CasADi function the bridge returns is compared with the double-precision algorithm of the
``pin`` wheel (an independent build of the same library) at random states, on the three shipped
arms and on random serial chains; derivatives against Pinocchio's analytic derivatives and
finite differences.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from ocp.arms import bridge

MODELS = Path(__file__).parents[2] / "models"
SHIPPED = {"prismatic_1dof": "contact", "planar_3r": "contact", "ur5": "contact"}
N_STATES = 200


def _v(x) -> str:
    return " ".join(f"{float(c):.17g}" for c in x)


def random_chain_urdf(seed: int, n: int = 5) -> str:
    """A serial chain of n revolute/prismatic joints with random axes, placements, inertias."""
    rng = np.random.default_rng(seed)
    parts = ['<robot name="random_chain">', '<link name="l0"/>']
    for i in range(1, n + 1):
        kind = rng.choice(["revolute", "prismatic"])
        aligned = rng.random() < 0.5
        axis = np.eye(3)[rng.integers(3)] if aligned else rng.normal(size=3)
        axis = axis / np.linalg.norm(axis)
        xyz, rpy = rng.uniform(-0.3, 0.3, 3), rng.uniform(-np.pi, np.pi, 3)
        com, irpy = rng.uniform(-0.1, 0.1, 3), rng.uniform(-np.pi, np.pi, 3)
        a, b = rng.uniform(0.01, 0.1, 2)
        moments = (a, b, rng.uniform(abs(a - b) + 1e-3, a + b))  # triangle inequality
        Rin = pin.rpy.rpyToMatrix(*irpy)
        inertia = Rin @ np.diag(moments) @ Rin.T
        parts.append(
            f'<joint name="j{i}" type="{kind}"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>'
            f'<axis xyz="{_v(axis)}"/>'
            f'<limit lower="-3" upper="3" velocity="5" effort="100"/></joint>')
        parts.append(
            f'<link name="l{i}"><inertial><origin xyz="{_v(com)}" rpy="0 0 0"/>'
            f'<mass value="{rng.uniform(0.5, 5.0):.17g}"/>'
            f'<inertia ixx="{inertia[0, 0]:.17g}" ixy="{inertia[0, 1]:.17g}" '
            f'ixz="{inertia[0, 2]:.17g}" '
            f'iyy="{inertia[1, 1]:.17g}" iyz="{inertia[1, 2]:.17g}" izz="{inertia[2, 2]:.17g}"/>'
            f'</inertial></link>')
    tool_xyz = rng.uniform(-0.2, 0.2, 3)
    parts.append(f'<joint name="tool_joint" type="fixed">'
                 f'<parent link="l{n}"/><child link="tool"/>'
                 f'<origin xyz="{_v(tool_xyz)}" rpy="0.3 -0.2 0.5"/></joint>')
    parts.append('<link name="tool"/></robot>')
    return "\n".join(parts)


CASES = {name: ((MODELS / "urdf" / f"{name}.urdf").read_text(), frame)
         for name, frame in SHIPPED.items()}
CASES.update({f"random_chain_{s}": (random_chain_urdf(s, n), "tool")
              for s, n in ((1, 4), (2, 6), (3, 7))})


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    xml, frame = CASES[request.param]
    model = pin.buildModelFromXML(xml)
    return bridge.build_functions(xml, frame), model, model.getFrameId(frame)


def states(model, count, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        yield q, rng.normal(size=model.nv), rng.normal(size=model.nv), rng.normal(size=6)


def np_(x):
    return np.asarray(x, dtype=float)


def test_placement_and_jacobian_match_pinocchio(case):
    f, model, fid = case
    data = model.createData()
    for q, *_ in states(model, N_STATES):
        pin.framesForwardKinematics(model, data, q)
        p, R = f.frame_placement(q)
        np.testing.assert_allclose(np_(p).ravel(), data.oMf[fid].translation, atol=1e-9, rtol=0)
        np.testing.assert_allclose(np_(R), data.oMf[fid].rotation, atol=1e-9, rtol=0)
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(np_(f.frame_jacobian(q)), J.reshape(6, -1), atol=1e-9, rtol=0)


def test_dynamics_match_pinocchio(case):
    f, model, fid = case
    data = model.createData()
    for q, v, a, w in states(model, N_STATES, seed=1):
        tau = pin.rnea(model, data, q, v, a)
        np.testing.assert_allclose(np_(f.rnea(q, v, a)).ravel(), tau, atol=1e-9, rtol=1e-12)
        np.testing.assert_allclose(np_(f.aba(q, v, tau)).ravel(), a, atol=1e-8, rtol=0)
        np.testing.assert_allclose(np_(f.aba(q, v, a)).ravel(), pin.aba(model, data, q, v, a),
                                   atol=1e-9, rtol=1e-9)
        M = np.atleast_2d(pin.crba(model, data, q))
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(np_(f.crba(q)), M, atol=1e-9, rtol=0)


def test_rnea_with_tool_wrench_matches_pinocchio_fext(case):
    """w = (force; moment) at the frame origin, world axes -> the parent joint's local fext."""
    f, model, fid = case
    data = model.createData()
    joint = model.frames[fid].parentJoint
    for q, v, a, w in states(model, N_STATES, seed=2):
        pin.framesForwardKinematics(model, data, q)
        at_frame = pin.SE3(np.eye(3), data.oMf[fid].translation)  # LOCAL_WORLD_ALIGNED
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        fext[joint] = data.oMi[joint].actInv(at_frame.act(pin.Force(w[:3], w[3:])))
        expected = pin.rnea(model, data, q, v, a, fext)
        got = np_(f.rnea_wrench(q, v, a, w)).ravel()
        np.testing.assert_allclose(got, expected, atol=1e-9, rtol=1e-12)
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        J = J.reshape(6, -1)
        np.testing.assert_allclose(got, pin.rnea(model, data, q, v, a) - J.T @ w, atol=1e-9)


def test_rnea_derivatives_match_pinocchio(case):
    f, model, _ = case
    data = model.createData()
    q_, v_, a_ = (ca.SX.sym(s, model.nv) for s in "qva")
    tau = f.rnea(q_, v_, a_)
    jac = ca.Function("d", [q_, v_, a_], [ca.jacobian(tau, q_), ca.jacobian(tau, v_),
                                          ca.jacobian(tau, a_)])
    for q, v, a, _ in states(model, 20, seed=3):
        dq, dv, da = (np.atleast_2d(d) for d in pin.computeRNEADerivatives(model, data, q, v, a))
        got = jac(q, v, a)
        np.testing.assert_allclose(np_(got[0]), dq, atol=1e-9, rtol=1e-9)
        np.testing.assert_allclose(np_(got[1]), dv, atol=1e-9, rtol=1e-9)
        M = np.triu(da) + np.triu(da, 1).T
        np.testing.assert_allclose(np_(got[2]), M, atol=1e-9, rtol=1e-9)


def test_jacobian_matches_finite_differences_of_placement(case):
    f, model, _ = case
    h = 1e-6
    for q, *_ in states(model, 20, seed=4):
        J = np_(f.frame_jacobian(q))
        fd = np.zeros_like(J)
        for i in range(model.nv):
            e = np.zeros(model.nv)
            e[i] = h
            (pp, Rp), (pm, Rm) = f.frame_placement(q + e), f.frame_placement(q - e)
            fd[:3, i] = (np_(pp) - np_(pm)).ravel() / (2 * h)
            fd[3:, i] = pin.log3(np_(Rp) @ np_(Rm).T) / (2 * h)  # world angular velocity
        np.testing.assert_allclose(J, fd, atol=1e-7)


def test_functions_are_named_with_named_io(case):
    f, model, _ = case
    assert f.nq == model.nq and len(f.joint_names) == model.nq
    assert f.rnea.name_in() == ["q", "v", "a"] and f.rnea.name_out() == ["tau"]
    assert f.rnea_wrench.name_in() == ["q", "v", "a", "w"]
    assert f.aba.name_in() == ["q", "v", "tau"] and f.aba.name_out() == ["a"]
    assert f.frame_placement.name_out() == ["p", "R"]
    assert f.frame_jacobian.size_out(0) == (6, model.nv)
    assert f.crba.name_out() == ["M"]
    np.testing.assert_allclose(f.position_lower, model.lowerPositionLimit)
    np.testing.assert_allclose(f.effort, model.effortLimit)


def test_gravity_is_an_input():
    xml, frame = CASES["prismatic_1dof"]
    f = bridge.build_functions(xml, frame, gravity=(0.0, 0.0, -1.0))
    assert float(f.rnea([0.3], [0.0], [0.0])) == pytest.approx(12.5 * 1.0, abs=1e-12)


def test_build_is_cached_by_text_and_frame():
    xml, frame = CASES["ur5"]
    assert bridge.build_functions(xml, frame) is bridge.build_functions(xml, frame)
    assert bridge.build_functions(xml, "tool0") is not bridge.build_functions(xml, frame)


@pytest.mark.parametrize("xml, frame, match", [
    ("<robot", "x", "invalid URDF"),
    ("not xml at all", "x", "invalid URDF"),
    (CASES["ur5"][0], "no_such_frame", "no frame named 'no_such_frame'"),
    ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="continuous">'
     '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>', "b", "nq = 2"),
    ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="floating">'
     '<parent link="a"/><child link="b"/></joint></robot>', "b", "only revolute and prismatic"),
    ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="fixed">'
     '<parent link="a"/><child link="b"/></joint></robot>', "b", "no moving joint"),
])
def test_bad_input_raises_value_error(xml, frame, match):
    with pytest.raises(ValueError, match=match):
        bridge.build_functions(xml, frame)


def test_wrong_argument_sizes_raise_not_abort():
    f = bridge.build_functions(*CASES["ur5"])
    with pytest.raises(RuntimeError):
        f.rnea(np.zeros(5), np.zeros(6), np.zeros(6))
    with pytest.raises(ValueError):
        bridge.build_functions(CASES["ur5"][0], "contact", gravity=(0.0, -9.81))


def test_version_check_names_both_versions():
    same = {"casadi": "3.8.2", "pinocchio": "4.1.0"}
    bridge._check_versions(same, dict(same))
    with pytest.raises(ImportError, match=r"casadi 3\.8\.2 \(compiled against\) != 3\.7\.0"):
        bridge._check_versions(same, {"casadi": "3.7.0", "pinocchio": "4.1.0"})
    with pytest.raises(ImportError, match=r"pinocchio 4\.1\.0 .* != missing"):
        bridge._check_versions(same, {"casadi": "3.8.2"})


def test_installed_extension_matches_running_libraries():
    assert bridge.compiled_versions() == bridge.running_versions()
    assert bridge.compiled_versions()["casadi"] == ca.__version__
    assert bridge.compiled_versions()["pinocchio"] == pin.__version__


def test_extension_loads_without_importing_casadi_first():
    """The install RPATH finds libcasadi and libpinocchio next to the extension."""
    code = ("import sys, ocp._pinbridge as b; "
            "assert 'casadi' not in sys.modules and 'pinocchio' not in sys.modules; "
            "print(b.casadi_version)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).parent)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ca.__version__
