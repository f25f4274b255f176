"""Forward simulation of arms + elastic network under the nominal torques (realizability)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from closed_forms import MODELS
from ocp.outputs.simulate import simulate
from ocp.pipeline import solve, system_of
from ocp.spec import load

# several seconds a test (or a module fixture that is): `make test-fast` leaves them out
pytestmark = pytest.mark.heavy


@pytest.fixture(scope="module")
def planar():
    spec = load(MODELS / "planar_two_arm.yaml")
    return system_of(spec), solve(spec, method="book")


def test_book_gripping_is_reproduced_open_loop():
    """Until the first kink of the force profile (T_ks = 1 s) the nominal is realizable exactly."""
    spec = load(MODELS / "book_linear.yaml")
    nom = solve(spec, method="book")
    sim = simulate(system_of(spec), nom)
    mask = nom.t <= 1.0
    for node in ("arm1", "arm2", "object"):
        assert np.abs(sim.Y[node] - nom.block("Y", node))[mask].max() < 1e-8
    # after it, the contacts' velocities jump (massless, undamped: Ẏ follows Ḟ): open loop drifts
    assert sim.deviation["Y.arm1"] > 1e-5


def test_planar_open_loop_then_stabilized(planar):
    system, nom = planar
    open_loop = simulate(system, nom)
    early = nom.t <= 0.5
    assert np.abs(open_loop.Y["object"] - nom.block("Y", "object"))[early].max() < 1e-8
    # gravity makes the free arms unstable: without feedback small errors grow
    assert open_loop.deviation["Y.object"] > 1e-4
    stab = simulate(system, nom, kp=2000.0, kd=100.0)
    assert max(stab.deviation.values()) < 1e-6


def test_stabilization_pulls_a_perturbed_start_back(planar):
    system, nom = planar
    sim = simulate(system, nom, kp=2000.0, kd=100.0, q_offset={"arm1": [0.01, 0.0, 0.0]})
    q = np.column_stack([nom[c] for c in nom.names("q.arm1.")])
    err = np.abs(sim.q["arm1"] - q).max(axis=1)
    assert err[0] == pytest.approx(0.01, abs=1e-12)
    assert err[-1] < 1e-4


def test_cli_simulate_writes_files(tmp_path):
    out = tmp_path / "p"
    run = lambda *a: subprocess.run([sys.executable, "-m", "ocp", *map(str, a)], capture_output=True, text=True)  # noqa: E731
    assert run("solve", MODELS / "planar_two_arm.yaml", "--out", out, "--no-plots").returncode == 0
    r = run("simulate", MODELS / "planar_two_arm.yaml", out, "--kp", "2000", "--kd", "100")
    assert r.returncode == 0, r.stderr
    info = json.loads((out / "simulation.json").read_text())
    assert info["stabilized"] and max(info["max_deviation"].values()) < 1e-6
    assert (out / "simulation.png").is_file() and (out / "simulation.csv").is_file()
    r = run("simulate", MODELS / "book_linear.yaml", out)
    assert r.returncode == 2 and "another spec" in r.stderr


def test_locally_stabilized_torque_profiles_converge_to_the_nominal(planar):
    """Steps 4a–7a / 10a–12a: torques joined linearly through K points per phase, PD-stabilized.

    Two points (Step 6a) already keep the system near the nominal; more points approach it.
    """
    from ocp.outputs.simulate import torque_profile

    system, nom = planar
    cols = nom.names("tau.arm1.")
    tau = np.column_stack([nom[c] for c in cols])
    lin = torque_profile(nom, tau, 2)
    k = int(np.argmin(np.abs(nom.t - 1.0)))  # end of gripping: the end points are kept exactly
    assert np.allclose(lin[[0, k, -1]], tau[[0, k, -1]])
    dev = {K: max(simulate(system, nom, kp=2000.0, kd=100.0, torque_points=K).deviation.values()) for K in (2, 5, 40)}
    assert dev[2] < 0.01  # rad / m: the linear profile is a fair approximation, stabilized
    assert dev[40] < dev[5] < dev[2]
    with pytest.raises(ValueError, match="at least 2"):
        torque_profile(nom, tau, 1)


@pytest.fixture(scope="module")
def book_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("book") / "run"
    r = subprocess.run([sys.executable, "-m", "ocp", "solve", str(MODELS / "book_linear.yaml"), "--method",
                        "book", "--no-plots", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


@pytest.mark.parametrize("tolerance, code", [(1e-9, 1), (1.0, 0)])
def test_cli_simulate_exits_1_when_the_motion_strays_and_0_when_it_tracks(book_run, tolerance, code):
    """Open loop the book example drifts by about 0.26 m after its first kink: a stray beyond a
    tolerance of 1e-9 m, tracking within 1 m.  The files are written either way (from the run's
    own copy of its spec: none is given)."""
    from ocp.results.runfolder import verify

    r = subprocess.run([sys.executable, "-m", "ocp", "simulate", str(book_run), "--tolerance", str(tolerance)],
                       capture_output=True, text=True)
    assert r.returncode == code, r.stderr
    info = json.loads((book_run / "simulation.json").read_text())
    assert info["tolerance"] == tolerance and info["follows_nominal"] is (code == 0)
    assert {"simulation.csv", "simulation.json", "simulation.png"} <= set(verify(book_run)["manifest"])
    if code:
        assert r.stderr.strip().splitlines() == [r.stderr.strip()]
        assert "strays from the nominal" in r.stderr and str(book_run) in r.stderr
    else:
        assert r.stderr == ""
