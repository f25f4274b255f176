"""Load distribution hands the Task a force schedule, never a rewritten spec (ocp.distribution.schedule).

What is checked: the pipeline alone resolves a method's options from its spec section; the
schedule's follower signals are the per-sample QP's wrenches, in the world frame, at its samples
and a not-a-knot cubic spline between them (scipy's, numerically and as CasADi expressions);
a distributed spec's nominal records that spec's name and hash, so ``ocp simulate SPEC DIR``
takes it; and the collocation solves a distributed spec with an ``intervals`` override (it used
to fail on the rewritten spec's in-memory table files), with the book's follower forces.

References: the QP's own samples, scipy's CubicSpline, the book's nominal of the same schedule.
The showcase on a 0.1 s grid keeps each solve to a few seconds.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest
import yaml
from scipy.interpolate import CubicSpline

from conftest import MODELS
from ocp import methods
from ocp.distribution import distribute, follower_forces
from ocp.errors import SpecError
from ocp.methods.book import solve_book
from ocp.model.task import Task
from ocp.pipeline import add_joints, method_options, solve, system_of
from ocp.spec import load, with_collocation
from test_distribution import CONTACTS, distributed_data, load_data

# several seconds a test (or a module fixture that is): `make test-fast` leaves them out
pytestmark = pytest.mark.heavy

FOLLOWERS = ("panda_left", "panda_right")


@pytest.fixture(scope="module")
def showcase():
    """The distributed showcase on a 0.1 s grid: (spec, system, the starting book nominal with
    joints, the per-sample QP's distribution of the transport phase on it)."""
    spec = load_data(distributed_data(dt=0.1))
    system = system_of(spec)
    nominal = add_joints(system, solve_book(Task(system)))
    return spec, system, nominal, distribute(system, nominal, 1)


def test_the_pipeline_resolves_the_options_from_the_methods_section():
    spec = load(MODELS / "book_linear.yaml")
    book, colloc = methods.get("book"), methods.get("collocation")
    assert book.options_section is None and colloc.options_section == "collocation"
    assert method_options(spec, book, {}) is None
    assert method_options(spec, colloc, {}) is spec.collocation
    assert method_options(spec, colloc, {"intervals": 10}).intervals == 10 and spec.collocation.intervals is None
    with pytest.raises(SpecError) as err:  # validated with the spec, before any work
        method_options(spec, colloc, {"intervals": -1})
    assert err.value.path == "collocation.intervals"
    with pytest.raises(SpecError, match="'collocation' takes it"):
        method_options(spec, book, {"intervals": 10})
    assert book.distributes(None)
    assert colloc.distributes(spec.collocation)
    optimal = method_options(spec, colloc, {"mode": "optimal", "objective": {"internal_force": 1.0}})
    assert not colloc.distributes(optimal)  # the NLP's own unknowns


def test_the_schedule_holds_the_qps_world_wrenches_through_a_cubic_spline(showcase):
    spec, system, nominal, d = showcase
    forces = follower_forces(system, 1, d)
    assert set(forces) == set(FOLLOWERS)
    t = ca.SX.sym("t")
    mid = 0.5 * (d.t[1:] + d.t[:-1])
    for f, ff in forces.items():
        assert ff.frame == "world"
        scale = np.abs(d.forces[f]).max()
        np.testing.assert_allclose(ff.signal.evaluate(d.t), d.forces[f], rtol=0, atol=1e-12 * scale)
        ref = CubicSpline(d.t, d.forces[f], bc_type="not-a-knot")
        expr = ca.Function("F", [t], [ff.signal.symbolic(t, 0), ff.signal.symbolic(t, 1)])
        for k, tk in enumerate(mid):
            value, rate = (np.asarray(v).ravel() for v in expr(tk))
            np.testing.assert_allclose(value, ref(tk), rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(rate, ref(tk, 1), rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(ff.signal.evaluate(mid), ref(mid), rtol=0, atol=1e-12 * scale)


def test_the_task_takes_the_schedule_for_its_distributed_phase(showcase):
    spec, system, nominal, d = showcase
    schedule = {1: follower_forces(system, 1, d)}
    plain = Task(system)
    assert [ph.source for ph in plain.phases] == ["prescribed", "coordinated"] and plain.phases[1].forces is None
    for task in (Task(system, forces=schedule), plain.with_forces(schedule)):
        assert [ph.source for ph in task.phases] == ["prescribed", "prescribed"]
        assert task.phases[1].forces is schedule[1]
        assert task.phases[0].forces is system.phases[0].signals  # the spec's own gripping forces


def test_the_book_writes_the_distributed_forces_and_records_the_asking_spec(showcase):
    """The book's followers exert the QP's wrenches at its samples; the nominal's spec name and
    hash are the spec's (no rewritten spec in between); the spec's collocation options still
    validate (they failed on the rewritten spec's table files)."""
    spec, system, nominal, d = showcase
    nom = solve(spec, method="book")
    assert (nom.meta.spec_name, nom.meta.spec_hash) == (spec.name, spec.hash)
    assert any("forces distributed by" in m for m in nom.meta.messages)
    idx = np.flatnonzero(nom.t >= spec.phase_times()[1][0] - 1e-12)
    np.testing.assert_array_equal(nom.t[idx], d.t)
    for f in FOLLOWERS:
        F = d.forces[f]
        np.testing.assert_allclose(nom.block("F", f)[idx], F, rtol=0, atol=1e-12 * np.abs(F).max(), err_msg=f)
    assert with_collocation(spec, intervals=10).collocation.intervals == 10


def test_ocp_simulate_takes_the_spec_of_a_distributed_run(tmp_path):
    """`ocp simulate SPEC DIR` compares the spec's hash with the run's: a distributed run records
    its own spec's (it used to record the rewritten spec's and be refused as "computed from
    another spec")."""
    shutil.copytree(MODELS / "urdf", tmp_path / "urdf")
    data = distributed_data(dt=0.1)
    spec_file = tmp_path / "distributed.yaml"
    spec_file.write_text(yaml.safe_dump(data))
    run = lambda *a: subprocess.run([sys.executable, "-m", "ocp", *map(str, a)], capture_output=True, text=True)  # noqa: E731
    out = tmp_path / "run"
    r = run("solve", spec_file, "--out", out, "--no-plots")
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["spec_hash"] == load(spec_file).hash
    r = run("simulate", spec_file, out)
    assert "another spec" not in r.stderr, r.stderr
    assert r.returncode in (0, 1), r.stderr  # 1: open loop, the motion strays (a verdict, not a refusal)
    assert (out / "simulation.json").is_file()


def test_the_collocation_solves_a_distributed_spec_with_an_intervals_override(showcase):
    """The distributed showcase by the collocation, 10 intervals: the follower forces are the
    distribution's (prescribed to the NLP), so the followers' columns are the QP's wrenches at
    the samples, and the leader's, from the object's equation, the book's on the same schedule."""
    spec, system, nominal, d = showcase
    col = solve(spec, method="collocation", intervals=10)
    assert col.meta.method == "collocation" and col.meta.status.ok
    assert (col.meta.spec_name, col.meta.spec_hash) == (spec.name, spec.hash)
    assert any("forces distributed by" in m for m in col.meta.messages)
    idx = np.flatnonzero(col.t >= spec.phase_times()[1][0] - 1e-12)
    np.testing.assert_allclose(col.t[idx], d.t, rtol=0, atol=1e-12)
    book = solve(spec, method="book")
    for c in CONTACTS:
        F = book.block("F", c)[idx]
        np.testing.assert_allclose(col.block("F", c)[idx], F, rtol=0, atol=1e-8 * np.abs(F).max(), err_msg=c)
    for f in FOLLOWERS:
        np.testing.assert_allclose(col.block("F", f)[idx], d.forces[f], rtol=0, atol=1e-9 * np.abs(d.forces[f]).max())
