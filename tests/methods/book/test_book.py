"""The book method against the closed forms and independent integrations of docs/examples.md ('Book example', 'Planar example')."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from closed_forms import (
    CP, CK, DK, DP, G, M, MODELS, S1, S3, away_from_boundaries, book_follower_force, book_object,
    book_undamped, planar,
)
from conftest import shipped_spec, spec_data
from ocp.methods import book
from ocp.model.task import Task
from ocp.pipeline import system_of
from ocp.results.columns import equilibrium_residual
from ocp.spec import parse


def solve_book(spec):
    """The book nominal of a spec's task (no joints)."""
    return book.solve_book(Task(system_of(spec)))


@pytest.fixture(scope="module")
def undamped():
    return solve_book(shipped_spec("book_linear"))


def test_book_undamped_closed_form(undamped):
    nom = undamped
    t = nom.t
    mask = away_from_boundaries(t, [1.0, 2.0], 1e-9)
    Y1, Y2, Y3, F1, F2 = book_undamped(t)
    assert np.abs(nom["Y.arm1.z"] - Y1)[mask].max() < 1e-9
    assert np.abs(nom["Y.object.z"] - Y2)[mask].max() < 1e-9
    assert np.abs(nom["Y.arm2.z"] - Y3)[mask].max() < 1e-9
    assert np.abs(nom["F.arm1.z"] - F1)[mask].max() < 1e-6
    assert np.abs(nom["F.arm2.z"] - F2)[mask].max() < 1e-6


def test_book_sanity_values(undamped):
    nom = undamped
    k0 = 0
    k15 = int(np.argmin(np.abs(nom.t - 1.5)))
    assert nom["F.arm2.z"][k0] == pytest.approx(-40.0, abs=1e-9)
    assert nom["F.arm1.z"][k0] == pytest.approx(285.25, abs=1e-9)
    assert nom["Y.arm1.z"][k0] == pytest.approx(0.16426, abs=1e-5)
    assert nom["Y.arm2.z"][k0] == pytest.approx(0.246, abs=1e-9)
    assert nom["Y.arm1.z"][k15] == pytest.approx(0.21726, abs=1e-5)
    assert nom["Y.arm2.z"][k15] == pytest.approx(0.29, abs=1e-9)
    assert nom.t[1] - nom.t[0] == pytest.approx(0.0005)


def test_book_rates_match_finite_differences(undamped):
    """dY and ddY of the algebraic unknowns come from implicit differentiation: check them."""
    nom, h = undamped, 0.0005
    mask = away_from_boundaries(nom.t, [0.0, 1.0, 2.0, 4.0], 2.5 * h)
    for node in ("arm1", "arm2"):
        y, dy, ddy = nom[f"Y.{node}.z"], nom[f"dY.{node}.z"], nom[f"ddY.{node}.z"]
        fd1 = np.gradient(y, h)
        fd2 = np.gradient(dy, h)
        scale1, scale2 = np.abs(dy).max(), np.abs(ddy).max()
        assert np.abs(fd1 - dy)[mask].max() < 1e-4 * scale1
        assert np.abs(fd2 - ddy)[mask].max() < 1e-4 * scale2


def _damped_reference(t_eval):
    def rhs(t, y):
        y1, y3 = y
        p, v, a = (float(q) for q in book_object(t))
        F2 = float(book_follower_force(t))
        F1 = M * (a + G) - F2
        return [(F1 - CP * (y1 - p + S1)) / DP + v, (F2 - CK * (y3 - p - S3)) / DK + v]

    y = [0.2 - S1 + (M * G - float(book_follower_force(0.0))) / CP, 0.2 + S3 + float(book_follower_force(0.0)) / CK]
    out = np.zeros((2, t_eval.size))
    for a, b in ((0, 1), (1, 2), (2, 4)):
        sol = solve_ivp(rhs, (a, b), y, method="Radau", rtol=1e-12, atol=1e-14, dense_output=True)
        mask = (t_eval >= a) & (t_eval <= b)
        out[:, mask] = sol.sol(t_eval[mask])
        y = sol.y[:, -1]
    return out


def test_book_damped_matches_independent_ode_solve():
    nom = solve_book(shipped_spec("book_linear_damped"))
    ref = _damped_reference(nom.t)
    assert np.abs(nom["Y.arm1.z"] - ref[0]).max() < 1e-8
    assert np.abs(nom["Y.arm2.z"] - ref[1]).max() < 1e-8
    # the time constants d/c are 25 ms and 100 ms: damping visibly changes the nominal
    Y1u = book_undamped(nom.t)[0]
    assert np.abs(nom["Y.arm1.z"] - Y1u).max() > 1e-5


def test_object_and_leader_conditions_agree(tmp_path):
    """Undamped, massless: prescribing the leader's trajectory from the object-MC nominal gives it back.

    Compared over gripping and lifting: the book's motion profile starts at T_d = 2 s with the
    object velocity jumping from 0 to A_y·2π/T_y, which object conditions impose by an impulse
    and which a leader-driven object (a free undamped oscillator) cannot follow.  On a 0.002 s
    grid: the leader's table has a knot per sample, and the symbolic spline's cost grows with
    the knots.
    """
    data = spec_data("book_linear")
    data["dt"] = 0.002
    nom = solve_book(parse(data, base_dir=MODELS))
    np.savetxt(tmp_path / "leader.csv", np.c_[nom.t, nom["Y.arm1.z"]], delimiter=",", header="t,z", comments="")
    data = spec_data("book_linear")
    data["dt"] = 0.002
    data["conditions"] = "leader"
    for ph in data["phases"]:
        ph["trajectory"] = {"z": {"kind": "table", "file": "leader.csv", "column": "z"}}
    for c in data["contacts"]:
        c.pop("arm")
    lead = solve_book(parse(data, base_dir=tmp_path))
    mask = away_from_boundaries(nom.t, [1.0], 0.01) & (nom.t < 2.0)
    assert np.abs(lead["Y.object.z"] - nom["Y.object.z"])[mask].max() < 1e-6
    assert np.abs(lead["Y.arm2.z"] - nom["Y.arm2.z"])[mask].max() < 1e-6
    assert np.abs(lead["F.arm1.z"] - nom["F.arm1.z"])[mask].max() < 1e-2


@pytest.mark.heavy
def test_massive_connections_match_independent_ode_solve():
    """Lumped connection masses (0.5 kg each), damping on: the follower is second order."""
    data = spec_data("book_linear_damped")
    mc = 0.5
    for c in data["contacts"]:
        c["mass"] = mc
    nom = solve_book(parse(data, base_dir=MODELS))

    def rhs(t, y, a_, b_):
        y1, y3, v3 = y
        tq = min(max(t, a_ + 1e-12), b_)  # the phase's own profile at its start (the velocity jumps at 2 s)
        p, v, a = (float(q) for q in book_object(tq))
        F2 = float(book_follower_force(tq))
        # follower: mc ÿ3 = −ck(y3 − p − s3) − dk(v3 − v) − mc g + F2
        acc3 = (-CK * (y3 - p - S3) - DK * (v3 - v) - mc * G + F2) / mc
        # object: m a = cp(y1 − p + s1) + dp(ẏ1 − v) + ck(y3 − p − s3) + dk(v3 − v) − m g
        y1dot = (M * (a + G) - CP * (y1 - p + S1) - CK * (y3 - p - S3) - DK * (v3 - v)) / DP + v
        return [y1dot, v3, acc3]

    F20 = float(book_follower_force(0.0))
    y = [0.2 - S1 + (M * G - F20 - mc * G * 0 + 0) / CP, 0.2 + S3 + (F20 - mc * G) / CK, 0.0]
    # statics at t = 0: follower spring carries F2 − mc g; object: cp δ1 + ck δ3 = m g
    y[0] = 0.2 - S1 + (M * G - CK * (y[1] - 0.2 - S3)) / CP
    t = nom.t
    ref = np.zeros((3, t.size))
    for a, b in ((0, 1), (1, 2), (2, 4)):
        mask = (t >= a) & (t <= b)
        sol = solve_ivp(rhs, (a, b), y, method="Radau", rtol=1e-11, atol=1e-13, t_eval=t[mask], args=(a, b))
        assert sol.success, sol.message
        ref[:, mask] = sol.y
        y = sol.y[:, -1]
    assert np.abs(nom["Y.arm1.z"] - ref[0]).max() < 1e-8
    assert np.abs(nom["Y.arm2.z"] - ref[1]).max() < 1e-8
    assert np.abs(nom["dY.arm2.z"] - ref[2]).max() < 1e-6


def test_planar_closed_form():
    nom = solve_book(shipped_spec("planar_two_arm"))
    ref = planar(nom.t)
    mask = away_from_boundaries(nom.t, [1.0], 1e-9)
    for arm in ("arm1", "arm2"):
        pose, force = ref[arm]
        for k, c in enumerate(("x", "z", "ry")):
            assert np.abs(nom[f"Y.{arm}.{c}"] - pose[:, k])[mask].max() < 1e-9, (arm, c)
            assert np.abs(nom[f"F.{arm}.{c}"] - force[:, k])[mask].max() < 1e-6, (arm, c)


@pytest.mark.parametrize("name", ["planar_two_arm", "spatial_three_arm"])
def test_equilibrium_residual_planar_spatial(name):
    spec = shipped_spec(name)
    task = Task(system_of(spec))
    nom = book.solve_book(task)
    res = equilibrium_residual(task, nom)
    assert res["equilibrium_max"] < 1e-8 * res["force_scale"]
    # the object really moves and turns
    assert np.ptp(nom["Y.object.ry" if spec.space == "planar" else "Y.object.rz"]) > 0.3


def test_spatial_coordinated_forces_carry_gripping_forces():
    """Stage 1 rotates the end-of-gripping follower forces with the object (238)."""
    spec = shipped_spec("spatial_three_arm")
    nom = solve_book(spec)
    from ocp.core.rotations import np_rotvec_to_matrix

    k_grip = int(np.argmin(np.abs(nom.t - 1.0)))
    k_end = nom.t.size - 1  # at rest at the end: no inertial forces
    for arm in ("arm2", "arm3"):
        f_grip = np.array([nom[f"F.{arm}.{c}"][k_grip] for c in ("x", "y", "z")])
        f_end = np.array([nom[f"F.{arm}.{c}"][k_end] for c in ("x", "y", "z")])
        R = np_rotvec_to_matrix([nom[f"Y.object.{c}"][k_end] for c in ("rx", "ry", "rz")])
        assert np.allclose(f_end, R @ f_grip, atol=1e-9)


@pytest.mark.parametrize("name", ["book_linear", "planar_two_arm"])
def test_start_is_the_books_statics_222(name):
    """With the object held at its unloaded pose the connection model is exactly linear, so the
    book method's starting state equals the partitioned statics (222) of Steps 1–3."""
    from ocp.methods.book.solver import statics_at_start

    spec = shipped_spec(name)
    task = Task(system_of(spec))
    model = task.model
    lin = statics_at_start(task, 0.0)
    nom = book.solve_book(task)
    for c in spec.contact_names:
        y = lin.node(c)[0]
        for k, coord in enumerate(spec.coords):
            assert nom[f"Y.{c}.{coord}"][0] == pytest.approx(model.Yu[model.slice(c)][k] + y[k], abs=1e-12)
