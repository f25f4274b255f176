"""The collocation's implicit-function-theorem sensitivities against central differences of re-solves.

The directions here move prescribed signals (a force amplitude, a pose amplitude): the signals
are linear in those leaves, so the direction in the NLP's parameter space is exactly the
difference of the two specs' parameter vectors over the step; the reference for the solution's
and the columns' derivatives is then a central difference of two full solves.
"""
from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from collocation_setup import collocation_run
from conftest import MODELS
from ocp.methods.collocation.rates import output_trajectories, signal_jet
from ocp.methods.collocation.sensitivity import node_sensitivities, solution_sensitivity
from ocp.spec import parse


def _variant(name: str, set_leaf, value):
    data = yaml.safe_load((MODELS / f"{name}.yaml").read_text())
    set_leaf(data, value)
    return parse(copy.deepcopy(data), base_dir=MODELS)


def _force_amplitude(data, a):
    data["phases"][2]["forces"]["arm2"]["z"]["amplitude"] = a


def _pose_amplitude(data, a):
    data["phases"][2]["trajectory"]["z"]["amplitude"] = a


def _rel(a, b):
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def test_feasibility_sensitivity_equals_central_differences_of_newton_solves():
    a0, da = 10.0, 1e-3
    runs = {a: collocation_run(_variant("book_linear", _force_amplitude, a), intervals=400) for a in (a0 - da, a0, a0 + da)}
    r, rp, rm = runs[a0], runs[a0 + da], runs[a0 - da]
    assert r.opts.chosen_solver == "newton" and r.result.status.ok
    dpar = (rp.tr.parameter_values() - rm.tr.parameter_values()) / (2 * da)
    assert np.count_nonzero(dpar) > 0  # the amplitude moves the force signal samples
    dw = solution_sensitivity(r, dpar[:, None])
    fd = (rp.w - rm.w) / (2 * da)
    assert _rel(dw[:, 0], fd) < 1e-7
    # the node columns: forward mode through the sample Function, the signals' own derivative included
    t = r.system.t

    def ds_of(i, tm):  # the signals' jets move with the amplitude: their difference quotient (exact, linear)
        return ((signal_jet(rp.dae, i, tm) - signal_jet(rm.dae, i, tm)) / (2 * da))[..., None]

    ns = node_sensitivities(r, t, dw, ds_of)
    Tp, Tm = (output_trajectories(x.dae, x.tr, x.w, t) for x in (rp, rm))  # the nominal's map, rates from the rows
    for key, tol in (("Y", 1e-7), ("nu", 1e-7), ("dnu", 1e-7), ("Fc", 1e-7)):
        ref = (getattr(Tp, key) - getattr(Tm, key)) / (2 * da)
        assert np.abs(ref).max() > 0
        assert _rel(ns[key][0], ref) < tol, key
    # F_c2 follows its signal: ∂F_c2/∂A = sin(2π(t − 2)/0.5) in the motion phase (closed form)
    motion = t > 2.0 + 1e-9
    assert np.allclose(ns["Fc"][0][motion, 1], np.sin(2 * np.pi * (t[motion] - 2.0) / 0.5), atol=1e-12)


@pytest.mark.parametrize("objective", [{"internal_force": 1.0, "force_rate": 1e-3}])
def test_optimal_mode_kkt_sensitivity_equals_central_differences_of_ipopt_solves(objective):
    a0, da = 0.02, 1e-5
    ov = dict(intervals=120, mode="optimal", tol=1e-10, optimality_tol=1e-10, objective=objective)
    runs = {a: collocation_run(_variant("book_linear_damped", _pose_amplitude, a), **ov) for a in (a0 - da, a0, a0 + da)}
    r, rp, rm = runs[a0], runs[a0 + da], runs[a0 - da]
    assert r.opts.chosen_solver == "ipopt" and r.result.status.ok
    dpar = (rp.tr.parameter_values() - rm.tr.parameter_values()) / (2 * da)
    dw = solution_sensitivity(r, dpar[:, None])
    fd = (rp.w - rm.w) / (2 * da)
    assert np.abs(fd).max() > 1e-3
    assert _rel(dw[:, 0], fd) < 1e-6


def _position_end(data, e):
    data["phases"][0]["positions"]["arm2"]["z"]["end"] = e


@pytest.mark.heavy
def test_sensitivity_in_a_position_leaf_equals_central_differences():
    """models/book_positions.yaml: the follower's prescribed end position moves its force by its
    spring, ∂F_c2/∂Y_end = c_k σ(t) through gripping (σ the septic smoothstep), against re-solves."""
    e0, de = 0.240, 1e-5
    runs = {e: collocation_run(_variant("book_positions", _position_end, e), intervals=64) for e in (e0 - de, e0, e0 + de)}
    r, rp, rm = runs[e0], runs[e0 + de], runs[e0 - de]
    dpar = (rp.tr.parameter_values() - rm.tr.parameter_values()) / (2 * de)
    assert np.count_nonzero(dpar) > 0
    dw = solution_sensitivity(r, dpar[:, None])
    assert _rel(dw[:, 0], (rp.w - rm.w) / (2 * de)) < 1e-6
    t = r.system.t

    def ds_of(i, tm):
        return ((signal_jet(rp.dae, i, tm) - signal_jet(rm.dae, i, tm)) / (2 * de))[..., None]

    ns = node_sensitivities(r, t, dw, ds_of)
    grip = t <= 1.0 + 1e-12
    s = t[grip]
    sigma = s**4 * (35 - 84 * s + 70 * s**2 - 20 * s**3)
    assert np.allclose(ns["Fc"][0][grip, 1], 10.0e3 * sigma, atol=1e-6)
