"""The MuJoCo simulation (an independent rigid-body engine) against the Pinocchio simulation and the nominal.

Both engines integrate the same equations (the arms from the same URDFs, the same force law
:func:`ocp.outputs.simulate.network_forces`, the same torques), so they agree to integration accuracy:
MuJoCo's RK4 at ``h = dt / substeps`` is fourth order (steps end on the samples, where the
linearly interpolated torques have kinks), and the Pinocchio reference (CVODES at 1e-11) lies
below 1e-9.  The difference therefore shrinks about 16× per halving of h until it meets that
floor.  A torque convention error would not cancel here as it does against Pinocchio's own ABA.
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest
from closed_forms import MODELS

from ocp.outputs.simulate import simulate
from ocp.pipeline import solve, system_of
from ocp.spec import parse
from ocp.core.yamlio import load_file

import ocp.outputs.simulate_mujoco as mujoco_sim  # noqa: E402

if sys.version_info < (3, 11):  # mujoco 4.2 needs Python 3.11; the test extra leaves it out below
    pytest.skip("mujoco 4.2 needs Python >= 3.11", allow_module_level=True)
import mujoco  # noqa: E402,F401  (the test extra installs it: a missing one is an error, not a skip)


def _coarse(name: str, dt: float, phases: int):
    """The model ``name`` on a coarse grid ``dt`` (s), its first ``phases`` phases, and its book nominal."""
    path = MODELS / name
    data = load_file(path)
    data["dt"], data["phases"] = dt, data["phases"][:phases]
    spec = parse(data, Path(path).parent, str(path))
    return system_of(spec), solve(spec, method="book")


@pytest.fixture(scope="module")
def book():
    """Book example, dt = 10 ms, gripping and lifting (t ≤ 2 s): the first kink of the force at 1 s included."""
    system, nom = _coarse("book_linear.yaml", 0.01, 2)
    return system, nom, simulate(system, nom)


@pytest.fixture(scope="module")
def planar():
    """Planar two-arm example, dt = 5 ms, gripping (t ≤ 1 s)."""
    system, nom = _coarse("planar_two_arm.yaml", 0.005, 1)
    return system, nom, simulate(system, nom)


def _worst(diff: dict) -> float:
    return max(diff.values())


def test_book_open_loop_agrees_with_pinocchio_to_fourth_order(book):
    """Measured: 8.8e-7, 5.6e-8, 3.8e-9 m for 1, 2, 4 RK4 steps a sample (ratios 15.6, 14.6)."""
    system, nom, pin = book
    diff = {k: _worst(mujoco_sim.difference(mujoco_sim.simulate(system, nom, substeps=k), pin)) for k in (1, 2, 4)}
    assert diff[1] < 2e-6  # m: h = 10 ms already agrees to a micrometre over 2 s
    assert 10.0 < diff[1] / diff[2] < 25.0  # O(h⁴): 16 per halving
    assert 10.0 < diff[2] / diff[4] < 25.0
    assert diff[4] < 1e-8
    # and the motion itself is the Pinocchio engine's: the same drift after the kink at 1 s
    mj = mujoco_sim.simulate(system, nom, substeps=4)
    assert mj.deviation == pytest.approx(pin.deviation, rel=1e-4)
    assert mj.deviation["Y.arm1"] > 1e-4


def test_planar_open_loop_agrees_with_pinocchio(planar):
    """Measured 2.4e-10 (rad or m) at h = dt/2 on t ≤ 0.5 s: the CVODES reference's own error, amplified
    by the open-loop instability of the arms under gravity; 1e-8 leaves room for that, not for a model error."""
    system, nom, pin = planar
    mj = mujoco_sim.simulate(system, nom, substeps=2, t_end=0.5)
    assert mj.t.size == 101 and mj.t[-1] == pytest.approx(0.5)
    assert _worst(mujoco_sim.difference(mj, pin)) < 1e-8
    assert _worst(mj.deviation) < 1e-6  # and both follow the nominal


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_wrong_torque_sign_strays(planar, sign):
    """τ applied with the wrong sign: the arms fall away (metres), the check fails; the right sign tracks."""
    from ocp.outputs.report import verdict

    system, nom, _ = planar
    mj = mujoco_sim.simulate(system, nom, substeps=2, t_end=0.5, torque_sign=sign)
    tracks, _ = verdict(mj.deviation, 1e-3)
    assert tracks is (sign > 0)
    assert (_worst(mj.deviation) > 0.1) is (sign < 0)


def _ocp(*args):
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, check=False)


@pytest.fixture(scope="module")
def book_run(tmp_path_factory):
    """A result folder of the coarse book example (dt = 10 ms, t ≤ 2 s), solved by the CLI."""
    import yaml

    data = load_file(MODELS / "book_linear.yaml")
    data["dt"], data["phases"] = 0.01, data["phases"][:2]
    for c in data["contacts"]:
        c["arm"]["urdf"] = str(MODELS / c["arm"]["urdf"])
    folder = tmp_path_factory.mktemp("mujoco")
    (folder / "book.yaml").write_text(yaml.safe_dump(data))
    r = _ocp("-m", "ocp", "solve", folder / "book.yaml", "--method", "book", "--out", folder / "run", "--no-plots")
    assert r.returncode == 0, r.stderr
    return folder / "run"


@pytest.mark.heavy
def test_cli_engine_mujoco_writes_its_own_files(book_run):
    """Open loop the coarse book run drifts 1.7 mm after the kink at 1 s (within 1 cm): both engines alike."""
    r = _ocp("-m", "ocp", "simulate", book_run, "--engine", "mujoco", "--tolerance", "0.01")
    assert r.returncode == 0, r.stderr
    info = json.loads((book_run / "simulation_mujoco.json").read_text())
    assert info["engine"] == "mujoco" and info["substeps"] == 2 and info["timestep"] == pytest.approx(0.005)
    assert info["follows_nominal"] and 1e-3 < max(info["max_deviation"].values()) < 2e-3
    assert max(info["max_difference_from_pinocchio"].values()) < 1e-7  # measured 5.6e-8 at h = 5 ms
    assert "mujoco - pinocchio" in r.stdout
    assert (book_run / "simulation_mujoco.csv").is_file() and (book_run / "simulation_mujoco.png").is_file()
    assert not (book_run / "simulation.json").exists()  # the Pinocchio engine's files are its own
    r = _ocp("-m", "ocp", "simulate", book_run, "--engine", "mujoco", "--tolerance", "1e-6")
    assert r.returncode == 1 and "MuJoCo simulation strays" in r.stderr


def test_cli_without_mujoco_exits_2_saying_how_to_install(book_run):
    code = "import sys; sys.modules['mujoco'] = None; from ocp.cli import main; sys.exit(main(sys.argv[1:]))"
    r = _ocp("-c", code, "simulate", book_run, "--engine", "mujoco")
    assert r.returncode == 2, r.stderr
    assert "pip install" in r.stderr and "mujoco" in r.stderr
