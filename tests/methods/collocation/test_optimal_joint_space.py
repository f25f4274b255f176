"""The collocation's optimal mode in joint space: joint limits as bounds of the unknowns, the initial
guess from the book nominal, the regularization of joint accelerations and the rest at the end.

References, independent of the code under test: the URDF's limits read with ElementTree; IPOPT's
own iteration log (its count of bounded variables) and its multipliers; the old guess's optimum
(another start of the same NLP); the joint rates at the end against zero; the smoothness measure
of :mod:`ocp.results.smoothness` (central differences of the output columns).
"""
from __future__ import annotations

import re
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


def planar(dt: float = 0.05, arm: int = 1, **limits):
    data = spec_data("planar_two_arm")
    data["dt"] = dt
    if limits:
        data["contacts"][arm]["arm"]["limits"] = limits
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
def test_the_followers_end_at_rest(runs):
    """The prescribed motion ends at rest (septic smoothstep): the follower's joint rates are zero at
    t_end by the terminal rows (its forces stationary), the leader's small; the choices recorded."""
    _, r = runs
    nom = nominal_of(r["book"])
    assert r["book"].mesh["nlp"]["end"] == "rest"
    assert r["book"].mesh["nlp"]["regularization"] == pytest.approx(1e-4)
    assert {lab[0] for lab in r["book"].tr.problem.final_labels} == {"final_joint_velocity"}
    assert np.abs([nom[c][-1] for c in nom.names("dq.arm2.")]).max() < 1e-6
    leader = np.abs([nom[c][-1] for c in nom.names("dq.arm1.")]).max()
    assert leader < 0.02 * max(np.abs(nom[c]).max() for c in nom.names("dq.arm1."))


@pytest.mark.heavy
def test_a_binding_position_limit_is_met_at_the_bound(capfd):
    """arm1's third joint limited just below the largest value it reaches without the limit (0.93
    rad near the end of the transport, far from its gripping values): the optimum holds it at the
    bound (IPOPT's iterates stay inside: at the bound to its tolerance, its multiplier nonzero) and
    IPOPT's own log counts the bounded variables."""
    spec = planar()
    free = run(task_of(spec), options_of(spec, **optimal(intervals=12, guess="equilibrium")))
    L = free.dae.L
    k = L.sQ.start + L.joints.labels.index("q.arm1.joint3")

    def values(r):
        V = r.tr.variables
        idx = np.concatenate([V.blocks[b].index[[i for i in range(V.blocks[b].rows) if i % L.n_p == k]].ravel()
                              for b in ("mesh", "colloc")])
        return idx, r.w[idx]

    cap = float(values(free)[1].max()) - 1e-3
    assert cap > 0.5
    lim = urdf_limits()["joint3"]
    bound = planar(arm=0, position_upper=[lim[1], lim[1], cap], position_lower=[lim[0]] * 3)
    r = run(task_of(bound), options_of(bound, **optimal(intervals=12, guess="equilibrium", verbose=True)))
    assert r.result.status is Status.SOLVED
    idx, x = values(r)
    assert x.max() <= cap + 1e-8
    assert x.max() == pytest.approx(cap, abs=1e-6)
    assert np.abs(r.result.lam_x[idx]).max() > 1e-6
    # IPOPT's count: q and q̇ of both 3R arms (12 unknowns) at the 13 mesh and 36 collocation points
    log = capfd.readouterr().out
    assert int(re.search(r"variables with lower and upper bounds:\s*(\d+)", log).group(1)) == 12 * (13 + 12 * 3)


def redundant_line():
    """The line example held by planar 3R arms: three joints on one closure row, two of them free."""
    data = spec_data("book_linear")
    data["dt"] = 0.04
    for c in data["contacts"]:
        c["arm"] = {"urdf": "urdf/planar_3r.urdf", "frame": "contact", "q_guess": [0.3, 0.6, -0.4]}
    return parse(data, MODELS)


@pytest.mark.heavy
def test_the_regularization_makes_the_redundant_optimum_smooth_and_one():
    """Under a small posture weight the redundant joints' motion is nearly free and, unregularized,
    q̈ spikes (211 rad/s² measured) where its accelerations are not the rates of its velocities
    (1.05 of the largest |q̈| by central differences, ocp.results.smoothness).  With the default
    regularization (1e-4) q̈ stays below a fifth of that (10 rad/s²), the mismatch below a fifth
    (0.10), the objective within 1e-5 relative, and both starts (the book nominal, the start
    equilibrium) give the same joint motion."""
    spec = redundant_line()
    opts = {"mode": "optimal", "joint_space": True, "intervals": 50, "solver": "ipopt",
            "objective": {"internal_force": 1.0, "posture": 1e-3}}
    noms = {(reg, g): pipeline.solve(spec, method="collocation", regularization=reg, guess=g, **opts)
            for reg, g in ((0.0, "book"), (None, "book"), (None, "equilibrium"))}
    q = {k: np.column_stack([n[c] for c in n.names("q.")]) for k, n in noms.items()}
    ddq = {k: max(np.abs(n[c]).max() for c in n.names("ddq.")) for k, n in noms.items()}
    rate = {k: n.meta.residuals["smoothness_rate"] for k, n in noms.items()}
    objective = {k: float(next(m for m in n.meta.messages if m.startswith("objective = ")).split("=")[1])
                 for k, n in noms.items()}
    assert noms[None, "book"].meta.mesh["nlp"]["regularization"] == pytest.approx(1e-4)
    assert np.abs(q[None, "book"] - q[None, "equilibrium"]).max() < 1e-6
    assert ddq[None, "book"] < 0.2 * ddq[0.0, "book"]
    assert rate[None, "book"] < 0.2 * rate[0.0, "book"]
    assert objective[None, "book"] == pytest.approx(objective[0.0, "book"], rel=1e-5)
