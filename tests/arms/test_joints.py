"""Joint nominals of the shipped examples, checked against closed forms and numeric Pinocchio."""
import functools

import numpy as np
import pinocchio as pin
import pytest

from closed_forms import G, M1, M2, MODELS, away_from_boundaries
from conftest import modified_spec
from ocp.pipeline import solve
from ocp.spec import load

# several seconds a test (or a module fixture that is): `make test-fast` leaves them out
pytestmark = pytest.mark.heavy


#: The three-UR5 example on a 0.01 s grid (301 samples, not 1501): every check below is per
#: sample, and the IK of the shipped grid is most of the module's time.
COARSE = {"spatial_three_arm": 0.01}


@functools.cache
def _solved(name: str):
    """The spec and its book nominal with joints, solved once for the module's tests."""
    spec = modified_spec(name, dt=COARSE[name]) if name in COARSE else load(MODELS / f"{name}.yaml")
    return spec, solve(spec, method="book")


@pytest.fixture(scope="module")
def book_nominal():
    return _solved("book_linear")[1]


def test_book_joints_are_the_contact_coordinates(book_nominal):
    nom = book_nominal
    assert np.array_equal(nom["q.arm1.slide"], nom["Y.arm1.z"])
    assert np.array_equal(nom["q.arm2.slide"], nom["Y.arm2.z"])
    assert np.allclose(nom["dq.arm2.slide"], nom["dY.arm2.z"], rtol=0, atol=1e-12)


def test_book_torques_closed_form(book_nominal):
    """(262): m_i q̈_i + m_i g = τ_i + f_ci with f_ci = −F_ci."""
    nom = book_nominal
    mask = away_from_boundaries(nom.t, [1.0, 2.0], 1e-9)
    for arm, m in (("arm1", M1), ("arm2", M2)):
        tau = m * (nom[f"ddq.{arm}.slide"] + G) + nom[f"F.{arm}.z"]
        assert np.abs(nom[f"tau.{arm}.slide"] - tau)[mask].max() < 1e-6
    assert nom["tau.arm1.slide"][0] == pytest.approx(407.9, abs=0.05)
    assert nom["tau.arm2.slide"][0] == pytest.approx(82.6, abs=0.05)


def _se3(placement):
    return pin.SE3(pin.rpy.rpyToMatrix(np.array(placement.rpy)), np.array(placement.xyz))


def _numeric_arm(spec, contact):
    arm = spec.contact(contact).arm
    model = pin.buildModelFromUrdf(str(spec.base_dir / arm.urdf))
    return model, model.createData(), model.getFrameId(arm.frame), _se3(arm.base), _se3(arm.tool_offset)


@pytest.mark.parametrize("name", ["planar_two_arm", "spatial_three_arm"])
def test_ik_reproduces_node_trajectories_through_numeric_fk(name):
    spec, nom = _solved(name)
    stride = 7  # every 7th sample: enough to cover all phases, keeps the Python loop short
    for contact in spec.contact_names:
        model, data, fid, base, tool = _numeric_arm(spec, contact)
        joints = [nom.names(f"q.{contact}.")][0]
        Q = np.column_stack([nom[c] for c in joints])
        Y = nom.block("Y", contact)
        worst_p = worst_r = 0.0
        for k in range(0, nom.t.size, stride):
            pin.framesForwardKinematics(model, data, Q[k])
            X = base * data.oMf[fid] * tool
            if spec.space == "planar":
                R = X.rotation
                theta = np.arctan2(R[0, 2], R[0, 0])
                worst_p = max(worst_p, abs(X.translation[0] - Y[k, 0]), abs(X.translation[2] - Y[k, 1]))
                worst_r = max(worst_r, abs(theta - Y[k, 2]), abs(R[1, 1] - 1.0))
            else:
                worst_p = max(worst_p, np.abs(X.translation - Y[k, :3]).max())
                dR = pin.log3(X.rotation @ pin.exp3(Y[k, 3:]).T)
                worst_r = max(worst_r, np.abs(dR).max())
        assert worst_p < 1e-9, (contact, worst_p)
        assert worst_r < 1e-9, (contact, worst_r)


@pytest.mark.parametrize("name", ["planar_two_arm", "spatial_three_arm"])
def test_torques_match_numeric_rnea_plus_jacobian_transpose(name):
    """(259): τ = H q̈ + h − Jᵀ f_c, f_c = −F_c, with Pinocchio's numeric rnea and frame Jacobian."""
    spec, nom = _solved(name)
    for contact in spec.contact_names:
        model, data, fid, base, tool = _numeric_arm(spec, contact)
        assert np.allclose(tool.translation, 0.0)  # the node is at the tool frame's origin
        joints = nom.names(f"q.{contact}.")
        get = lambda kind: np.column_stack([nom[c.replace("q.", f"{kind}.", 1)] for c in joints])  # noqa: E731
        Q, dQ, ddQ, T = get("q"), get("dq"), get("ddq"), get("tau")
        F = nom.block("F", contact)
        Rb = base.rotation
        for k in range(0, nom.t.size, 97):
            if spec.space == "planar":
                f, mom = np.array([F[k, 0], 0.0, F[k, 1]]), np.array([0.0, F[k, 2], 0.0])
            else:
                f, mom = F[k, :3], F[k, 3:]
            tau = pin.rnea(model, data, Q[k], dQ[k], ddQ[k]).copy()
            J = pin.computeFrameJacobian(model, data, Q[k], fid, pin.LOCAL_WORLD_ALIGNED)
            tau += J.T @ np.r_[Rb.T @ f, Rb.T @ mom]
            assert np.abs(tau - T[k]).max() < 1e-6, (contact, nom.t[k])


@pytest.mark.parametrize("name", ["book_linear", "planar_two_arm", "spatial_three_arm"])
def test_shipped_examples_stay_inside_the_urdf_limits(name):
    """The shipped nominals are executable: joints and torques within the URDFs' own limits."""
    spec, nom = _solved(name)
    for contact in spec.contact_names:
        model, *_ = _numeric_arm(spec, contact)
        Q = np.column_stack([nom[c] for c in nom.names(f"q.{contact}.")])
        dQ = np.column_stack([nom[c] for c in nom.names(f"dq.{contact}.")])
        T = np.column_stack([nom[c] for c in nom.names(f"tau.{contact}.")])
        assert np.all(Q >= model.lowerPositionLimit) and np.all(Q <= model.upperPositionLimit), contact
        assert np.all(np.abs(dQ) <= model.velocityLimit), contact
        assert np.all(np.abs(T) <= model.effortLimit), contact
