"""The interval-wise derivatives against CasADi's own derivatives of the whole NLP.

At random points (unknowns, constraint multipliers, objective factor) the Jacobian, the upper
triangle of the Lagrangian Hessian and the cost gradient assembled interval by interval must
equal CasADi's AD of the NLP graph, entry by entry, on every shipped example and every mode;
and the solutions of the new default path (Newton on the interval Jacobian in feasibility mode,
ipopt with the interval Hessian in optimal mode) must equal the old path's (ipopt on CasADi's
derivatives).
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from collocation_setup import collocate, collocation_run, options_of, task_of
from conftest import modified_spec, shipped_spec, spec_data
from ocp.methods.collocation.derivatives import IntervalDerivatives
from ocp.methods.collocation.method import _output_taus, mesh_intervals
from ocp.methods.collocation.problem import ElasticDAE
from ocp.methods.collocation.transcription import Transcription
from ocp.errors import SolveError
from ocp.results.nominal import Status
from ocp.spec import parse

OPTIMAL = {"mode": "optimal", "objective": {"coordination": 1e6, "force_rate": 1e-2}}
EFFORT = {"mode": "optimal", "objective": {"coordination": 1e6, "effort": 1e-3}}


def _coarse(name: str, steps_per_interval: int, intervals: int):
    """A shipped spec whose output step is 1/``steps_per_interval`` of a mesh interval (few limit rows)."""
    spec = shipped_spec(name)
    T = spec.t_end - spec.t_start
    return modified_spec(name, dt=T / (steps_per_interval * intervals))


# (case id, spec, collocation overrides)
CASES = [
    ("book-feasibility", lambda: shipped_spec("book_linear"), {"intervals": 40}),
    ("book-optimal", lambda: shipped_spec("book_linear"), {"intervals": 40, **OPTIMAL}),
    ("book-damped-feasibility", lambda: shipped_spec("book_linear_damped"), {"intervals": 40}),
    ("planar-feasibility", lambda: shipped_spec("planar_two_arm"), {"intervals": 20}),
    ("planar-optimal", lambda: shipped_spec("planar_two_arm"), {"intervals": 20, **OPTIMAL}),
    ("planar-joint-feasibility", lambda: _coarse("planar_two_arm", 2, 12), {"intervals": 12, "joint_space": True}),
    ("planar-joint-optimal", lambda: _coarse("planar_two_arm", 2, 12), {"intervals": 12, "joint_space": True, **EFFORT}),
    ("spatial-feasibility", lambda: shipped_spec("spatial_three_arm"), {"intervals": 12}),
    # its fast twin: planar-joint-feasibility (the spatial arms' case takes 23 s on an idle machine)
    pytest.param("spatial-joint-feasibility", lambda: _coarse("spatial_three_arm", 2, 6),
                 {"intervals": 6, "joint_space": True}, marks=pytest.mark.slow),
    pytest.param("panda-joint-optimal", lambda: _coarse("two_panda_ur5", 2, 4),
                 {"intervals": 4, "joint_space": True, **EFFORT}, marks=pytest.mark.slow),
]


def _transcription(spec, overrides):
    opts = options_of(spec, **overrides)
    dae = ElasticDAE(task_of(spec), opts)
    iv = mesh_intervals(dae.system, opts)
    return Transcription(dae.problem(iv), opts.scheme, opts.degree, _output_taus(dae.system, iv, opts))


def _max_rel(A, B) -> float:
    """max |A − B| / max(1, max |B|) of two CasADi matrices of the same shape, sparse."""
    Asp, Bsp = ca.DM(A).sparse(), ca.DM(B).sparse()
    diff = abs(Asp - Bsp)
    scale = max(1.0, abs(Bsp).max() if Bsp.nnz else 0.0)
    return (diff.max() if diff.nnz else 0.0) / scale


@pytest.mark.heavy
@pytest.mark.parametrize("name, make, overrides", CASES, ids=[getattr(c, "values", c)[0] for c in CASES])
def test_interval_derivatives_equal_casadi_ad_at_random_points(name, make, overrides):
    tr = _transcription(make(), overrides)
    D = IntervalDerivatives(tr)
    rng = np.random.default_rng(7)
    w, lam_g, lam_f = tr.w, ca.MX.sym("lam_g", tr.constraints.size), ca.MX.sym("lam_f")
    ref_J = tr.fn("J", ca.jacobian(tr.g, w))
    hess = ca.Function("H", [w, tr.par, lam_f, lam_g], [ca.triu(ca.hessian(lam_f * tr.f + ca.dot(lam_g, tr.g), w)[0])])
    ref_grad = tr.fn("grad", ca.gradient(tr.f, w))
    par = tr.parameter_values()
    for _ in range(2):
        x = tr.variables.init + 0.05 * rng.standard_normal(tr.variables.size) * (1 + np.abs(tr.variables.init))
        lg, lf = rng.standard_normal(tr.constraints.size), rng.uniform(0.5, 2.0)
        g, J = D.jac_g(x, par)
        assert np.abs(np.asarray(g).ravel() - np.asarray(tr.fn("g", tr.g)(x)).ravel()).max() == 0.0
        assert _max_rel(J, ref_J(x)) < 1e-10
        assert _max_rel(D.hess_lag(x, par, lf, lg), hess(x, par, lf, lg)) < 1e-10
        f, grad = D.grad_f(x, par)
        assert _max_rel(grad, ref_grad(x)) < 1e-10
    # not vacuous: the Jacobian has every structural entry of CasADi's
    assert D.jac_g.sparsity_out(1).nnz() >= ref_J.sparsity_out(0).nnz() > 0


def test_equality_rows_hessian_leaves_out_exactly_the_inequality_multipliers():
    tr = _transcription(_coarse("planar_two_arm", 2, 12), {"intervals": 12, "joint_space": True, **EFFORT})
    D = IntervalDerivatives(tr, hessian_rows="equality")
    C = tr.constraints
    eq = (C.lb == C.ub).astype(float)
    assert eq.sum() < C.size  # the joint limits are inequality rows
    rng = np.random.default_rng(3)
    x = tr.variables.init + 0.05 * rng.standard_normal(tr.variables.size)
    lg = rng.standard_normal(C.size)
    full = IntervalDerivatives(tr).hess_lag
    assert _max_rel(D.hess_lag(x, tr.parameter_values(), 1.3, lg), full(x, tr.parameter_values(), 1.3, lg * eq)) < 1e-10
    assert _max_rel(D.hess_lag(x, tr.parameter_values(), 1.3, lg), full(x, tr.parameter_values(), 1.3, lg)) > 1e-6  # the limits do curve


def _same_nominal(a, b):
    """Every column equal: 1e-6 in N or N·m, 1e-9 (relative to the column's size) otherwise."""
    assert set(a.columns) == set(b.columns)
    for c in b.columns:
        unit = b.units.get(c, "") if hasattr(b, "units") else ""
        tol = 1e-6 if unit.startswith("N") else 1e-9 * max(1.0, float(np.abs(b[c]).max()))
        assert np.abs(a[c] - b[c]).max() < tol, (c, unit, float(np.abs(a[c] - b[c]).max()))


@pytest.mark.parametrize("name, dt, overrides", [
    ("book_linear", None, {"intervals": 200}),
    ("book_linear_damped", None, {"intervals": 200}),
    ("planar_two_arm", 0.01, {"intervals": 60, "joint_space": True}),  # 301 output samples, not 3001
])
@pytest.mark.heavy
def test_default_feasibility_path_reproduces_the_casadi_ipopt_nominal(name, dt, overrides):
    spec = shipped_spec(name) if dt is None else modified_spec(name, dt=dt)
    new = collocate(spec, **overrides)
    old = collocate(spec, solver="ipopt", derivatives="casadi", **overrides)
    assert any("solver path: newton" in m for m in new.meta.messages)
    assert any("solver path: ipopt" in m and "CasADi" in m for m in old.meta.messages)
    _same_nominal(new, old)


@pytest.mark.parametrize("hessian, optimality_tol, rel", [("exact", 1e-10, 1e-6), ("equality", 1e-10, 1e-4)])
def test_optimal_ipopt_with_interval_derivatives_reproduces_casadi(hessian, optimality_tol, rel):
    spec = shipped_spec("planar_two_arm")
    kw = {"intervals": 40, **OPTIMAL, "tol": 1e-10}
    old = collocation_run(spec, derivatives="casadi", optimality_tol=1e-10, **kw)
    new = collocation_run(spec, hessian=hessian, optimality_tol=optimality_tol, **kw)
    assert old.result.status == Status.SOLVED
    assert new.result.status in (Status.SOLVED, Status.ACCEPTABLE)
    f_old, f_new = old.objective(), new.objective()
    assert abs(f_new - f_old) <= 0.1 * rel * abs(f_old)
    # the approximations stop on their own tolerance, a little elsewhere
    assert np.abs(new.w - old.w).max() <= rel * max(1.0, np.abs(old.w).max())


def test_newton_names_a_violated_bound_on_its_solution():
    """The equations fix the feasibility solution; a bound it breaks makes the run infeasible, named."""
    data = spec_data("book_linear")
    data["collocation"] = {"intervals": 100, "bounds": [{"contact": "arm2", "coord": "z", "upper": -50.0}]}
    spec = parse(data, shipped_spec("book_linear").base_dir)
    ref = collocate(shipped_spec("book_linear"), intervals=100)
    assert ref["F.arm2.z"].max() > -50.0  # the bound is broken by the unbounded solution
    with pytest.raises(SolveError) as err:
        collocate(spec)
    assert err.value.status == Status.INFEASIBLE
    assert "newton" in str(err.value) and "bound" in str(err.value) and "arm2" in str(err.value)
    # and the same bound well above the force is only checked, not an obstacle
    data["collocation"]["bounds"][0]["upper"] = ref["F.arm2.z"].max() + 1.0
    nom = collocate(parse(data, shipped_spec("book_linear").base_dir))
    assert np.abs(nom["F.arm2.z"] - ref["F.arm2.z"]).max() < 1e-9


def test_newton_names_a_violated_joint_limit():
    """A torque limit at half the motion's peak torques: the default path solves the equations, then
    finds the torque rows violated, names them and ends infeasible."""
    kw = {"intervals": 30, "joint_space": True}
    ref = collocate(shipped_spec("planar_two_arm"), **kw)
    arm = ref.contacts[1] if len(ref.contacts) > 1 else ref.contacts[0]
    taus = [c for c in ref.names(f"tau.{arm}.")]
    peak = [float(np.abs(ref[c]).max()) for c in taus]
    data = spec_data("planar_two_arm")
    k = [c["name"] for c in data["contacts"]].index(arm)
    data["contacts"][k]["arm"]["limits"] = {"effort": [0.5 * p for p in peak]}
    spec = parse(data, shipped_spec("planar_two_arm").base_dir)
    with pytest.raises(SolveError) as err:
        collocate(spec, **kw)
    assert err.value.status == Status.INFEASIBLE
    assert "newton" in str(err.value) and "torque" in str(err.value).lower() and arm in str(err.value)
