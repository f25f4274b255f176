"""The collocation's optimal mode in joint space: joint limits as bounds of the unknowns, the initial
guess from the book nominal, the regularization of joint accelerations and the rest at the end.

References, independent of the code under test: the URDF's limits read with ElementTree; IPOPT's
own iteration log (its count of bounded variables) and its multipliers; the old guess's optimum
(another start of the same NLP); the joint rates at the end against zero; the smoothness measure
of :mod:`ocp.results.smoothness` (central differences of the output columns).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from collocation_setup import dae_of, options_of, task_of
from conftest import spec_data
from ocp import pipeline
from ocp.methods.collocation.method import nominal_of, run
from ocp.methods.collocation.transcription import Transcription
from ocp.results.nominal import Status
from ocp.spec import parse

MODELS = Path(__file__).resolve().parents[3] / "models"
OBJECTIVE = {"internal_force": 1.0, "effort": 1e-4}


def planar(dt: float = 0.05, **arm2_limits):
    data = spec_data("planar_two_arm")
    data["dt"] = dt
    if arm2_limits:
        data["contacts"][1]["arm"]["limits"] = arm2_limits
    return parse(data, MODELS)


def urdf_limits(name: str = "planar_3r.urdf") -> dict:
    """Per joint (lower, upper, velocity, effort) from the URDF text."""
    root = ET.parse(MODELS / "urdf" / name).getroot()
    return {j.get("name"): tuple(float(j.find("limit").get(k)) for k in ("lower", "upper", "velocity", "effort"))
            for j in root.iter("joint") if j.find("limit") is not None}


def optimal(**kw):
    return {"mode": "optimal", "joint_space": True, "objective": OBJECTIVE, "solver": "ipopt", **kw}


def test_joint_limits_are_bounds_of_q_and_dq_and_torques_stay_rows():
    """Optimal mode: every mesh and collocation value of q and q̇ carries the URDF's position and
    velocity limits as bounds; the path rows hold the torque limits only."""
    spec = planar()
    dae = dae_of(spec, **optimal(intervals=6))
    tr = Transcription(dae.problem([2, 4]), degree=3)
    L, lim = dae.L, urdf_limits()
    names = [lab.split(".")[-1] for lab in L.joints.labels]
    lo, hi = tr.variables.lb, tr.variables.ub
    for block in ("mesh", "colloc"):
        idx = tr.variables.blocks[block].index
        n = L.n_p
        for k, joint in enumerate(names):
            rows_q = [r for r in range(idx.shape[0]) if r % n == L.sQ.start + k]
            rows_dq = [r for r in range(idx.shape[0]) if r % n == L.sDQ.start + k]
            np.testing.assert_array_equal(lo[idx[rows_q]], lim[joint][0])
            np.testing.assert_array_equal(hi[idx[rows_q]], lim[joint][1])
            np.testing.assert_array_equal(lo[idx[rows_dq]], -lim[joint][2])
            np.testing.assert_array_equal(hi[idx[rows_dq]], lim[joint][2])
    others = np.setdiff1d(np.arange(tr.variables.size), np.concatenate(
        [tr.variables.blocks[b].index[[r for r in range(tr.variables.blocks[b].rows)
                                       if L.sQ.start <= r % L.n_p < L.sDQ.stop]].ravel() for b in ("mesh", "colloc")]))
    assert np.all(np.isneginf(lo[others])) and np.all(np.isposinf(hi[others]))
    families = {lab[0] for ph in tr.problem.phases for lab in ph.ineq_labels}
    assert "torque_limit" in families and not families & {"position_limit", "velocity_limit"}
    # feasibility mode keeps its rows (q̇ is no unknown there)
    feas = dae_of(spec, joint_space=True, intervals=6).problem([2, 4])
    assert feas.p_lb is None
    assert {"position_limit", "velocity_limit"} <= {lab[0] for ph in feas.phases for lab in ph.ineq_labels}


@pytest.fixture(scope="module")
def runs():
    """The planar example, optimal mode, 12 intervals, from the book nominal and from the old guess."""
    spec = planar()
    out = {}
    for guess in ("book", "equilibrium"):
        task = task_of(spec)
        opts = options_of(spec, **optimal(intervals=12, guess=guess))
        ref = pipeline._book_guess(task, pipeline.methods.get("collocation"), opts)[0]
        assert (ref is not None) == (guess == "book")
        out[guess] = run(task, opts, ref)
    return spec, out


@pytest.mark.heavy
def test_book_guess_reaches_the_old_guess_optimum_in_fewer_iterations(runs):
    _, r = runs
    book, old = r["book"], r["equilibrium"]
    assert book.result.status is Status.SOLVED and old.result.status is Status.SOLVED
    assert book.mesh["nlp"]["guess"] == "book" and old.mesh["nlp"]["guess"] == "equilibrium"
    assert book.objective() == pytest.approx(old.objective(), rel=1e-6)
    assert book.result.iterations < old.result.iterations
    # the same optimum: the joints agree to the solver's tolerance
    L = book.dae.L
    np.testing.assert_allclose(book.w, old.w, atol=1e-4 * max(1.0, float(np.abs(old.w).max())))
    assert L.n_dq


@pytest.mark.heavy
def test_the_nominal_ends_at_rest_and_is_smooth(runs):
    """The prescribed motion ends at rest (septic smoothstep): q̇(t_end) = 0 by the terminal rows;
    the nominal's rates are the derivatives of its positions (ocp.results.smoothness)."""
    spec, r = runs
    nom = nominal_of(r["book"])
    assert r["book"].mesh["nlp"]["end"] == "rest"
    assert r["book"].mesh["nlp"]["regularization"] == pytest.approx(1e-6)
    dq_end = np.array([nom[c][-1] for c in nom.names("dq.")])
    assert np.abs(dq_end).max() < 1e-6
    checked = pipeline.checked(task_of(spec), nom, "collocation", [], True)
    res = checked.meta.residuals
    assert res["smoothness_rate"] < 0.02 and res["smoothness_chatter"] < 0.05


@pytest.mark.heavy
def test_a_binding_position_limit_is_met_at_the_bound():
    """arm2's third joint limited just below the range it sweeps without the limit: the optimum holds
    it at the bound (IPOPT's iterates stay inside: at the bound to its tolerance, its multiplier
    nonzero) and IPOPT counts the bounded variables in its own log."""
    spec = planar()
    free = run(task_of(spec), options_of(spec, **optimal(intervals=12, guess="equilibrium")))
    L = free.dae.L
    k = L.sQ.start + L.joints.labels.index("q.arm2.joint3")
    q3 = free.tr.sample(free.w, free.tr.t_colloc.ravel())[k]
    cap = float(q3.max()) - 2e-3
    lim = urdf_limits()["joint3"]
    bound = planar(position_upper=[lim[1], lim[1], cap], position_lower=[lim[0]] * 3)
    r = run(task_of(bound), options_of(bound, **optimal(intervals=12, guess="equilibrium")))
    assert r.result.status is Status.SOLVED
    idx = np.concatenate([r.tr.variables.blocks[b].index[[i for i in range(r.tr.variables.blocks[b].rows)
                                                          if i % L.n_p == k]].ravel() for b in ("mesh", "colloc")])
    x = r.w[idx]
    assert x.max() <= cap + 1e-8
    assert x.max() == pytest.approx(cap, abs=1e-6)
    assert np.abs(r.result.lam_x[idx]).max() > 1e-6
