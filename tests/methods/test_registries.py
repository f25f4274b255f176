"""The objective terms and the collocation solvers are registered once, and everything reads the registries.

The spec layer keeps the names (:data:`ocp.spec.options.OBJECTIVE_TERMS`,
:data:`ocp.spec.solvers.SOLVERS`); :mod:`ocp.methods.collocation.objectives` and
:mod:`ocp.methods.collocation.solvers` register the implementations under them.  These tests check
that the spec's fields and literal, the command line's choices and the implementations agree,
that no module outside the registry compares a solver's name, and that a term or solver added
to the registries reaches the choices, the checks and the dispatch.
"""
from __future__ import annotations

import typing
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from ocp.spec.checks_collocation import _term_needs
from ocp.cli.parser import _parser
from ocp.methods.collocation import objectives, solvers
from ocp.methods.collocation.solvers import SolverAdapter, SolverResult, solve_nlp
from ocp.errors import ModelError, SpecError
from ocp.results.nominal import Status
from ocp.spec.solvers import SOLVERS, SolverInfo, auto_solver, check_solver_options, solver_names
from ocp.spec import load
from ocp.spec.options import OBJECTIVE_TERMS, CollocationSpec, ObjectiveSpec, ObjectiveTerm, TermNeeds
from source_scan import flag_choices, string_comparisons

ROOT = Path(__file__).resolve().parents[2]
OCP = ROOT / "ocp"
# the registry: the only modules that may compare a solver's name
REGISTRY = {OCP / "spec" / "solvers.py", *(OCP / "methods" / "collocation" / "solvers").glob("*.py")}


def test_the_cli_choices_the_spec_literal_and_the_adapters_are_the_registrys_solvers():
    names = list(SOLVERS)
    choices = flag_choices(_parser(), "--solver")
    assert set(choices) >= {"solve", "sweep"}  # the commands that pick a solver
    assert all(list(c) == names for c in choices.values()), choices
    assert list(typing.get_args(CollocationSpec.model_fields["solver"].annotation)) == ["auto", *names]
    assert set(solvers.ADAPTERS) == set(names)  # every declared solver has its adapter
    assert all(isinstance(a.available(), bool) for a in solvers.ADAPTERS.values())
    assert solvers.ADAPTERS["ipopt"].available() and solvers.ADAPTERS["newton"].available()


def test_the_objective_weights_are_the_registrys_terms_in_its_order():
    # the density sums the terms in this order: the field order, the declarations' and the classes' agree
    assert list(ObjectiveSpec.model_fields) == list(OBJECTIVE_TERMS) == list(objectives.TERMS)
    for name, cls in objectives.TERMS.items():
        assert cls.name == name and cls.units() == OBJECTIVE_TERMS[name].units and cls.units()


def test_the_term_needs_are_those_the_checks_enforced():
    needs = {n: t.needs for n, t in OBJECTIVE_TERMS.items()}
    assert {n for n, t in needs.items() if t.joint_space} == {"effort", "posture"}
    assert {n: t.min_degree for n, t in needs.items() if t.min_degree > 1} == {"jerk": 3}
    assert {n for n, t in needs.items() if t.gripping_phase} == {"internal_force"}


def test_the_scan_sees_a_comparison_of_a_solver_name():
    source = ('def f(o):\n    return o.solver == "newton" or o.kind in ("a", "fatrop")\n'
              'def g(o):\n    return o.mode == "feasibility" and {"ipopt": 1}[o.solver]\n')
    assert string_comparisons(source, set(SOLVERS)) == [2, 2]


def test_no_module_outside_the_registry_compares_a_solver_name():
    names = set(SOLVERS)
    assert all(f.exists() for f in REGISTRY) and len(REGISTRY) > 3
    hits = [f"{f.relative_to(ROOT)}:{line}" for f in sorted(OCP.rglob("*.py")) if f not in REGISTRY
            for line in string_comparisons(f.read_text(), names)]
    assert hits == [], f"compare a solver's name only in its registry entry or adapter (SolverInfo fields): {hits}"


class _Toy(SolverAdapter):
    name = "toy"

    def solve(self, tr, request):
        return SolverResult(np.array([request.tol]), Status.SOLVED, 0, message=f"toy max_iter={request.max_iter}")


def test_a_registered_solver_reaches_the_choices_the_options_check_and_the_dispatch(monkeypatch):
    monkeypatch.setitem(SOLVERS, "toy", SolverInfo("toy", {}, "a toy"))
    assert "toy" in solver_names()
    assert all("toy" in c for c in flag_choices(_parser(), "--solver").values())
    assert check_solver_options("toy", {}) == {}
    with pytest.raises(SpecError, match="takes no solver options"):
        check_solver_options("toy", {"toy.x": 1})
    with pytest.raises(ModelError, match="unknown collocation solver 'toy'"):
        solve_nlp(None, "toy", True, 1e-8, 3)
    monkeypatch.setitem(solvers.ADAPTERS, "toy", _Toy())
    res = solve_nlp(None, "toy", True, 1e-8, 3)
    assert res.status is Status.SOLVED and res.message == "toy max_iter=3" and res.x[0] == 1e-8


def test_an_undeclared_solver_or_term_is_refused():
    with pytest.raises(ModelError, match="not declared in ocp.spec.solvers.SOLVERS"):
        solvers.register(_Toy())

    class Undeclared(objectives.Term):
        name = "undeclared"

    with pytest.raises(ModelError, match="not declared in ocp.spec.options.OBJECTIVE_TERMS"):
        objectives.register(Undeclared)


def test_auto_follows_the_registry():
    assert auto_solver("feasibility", {}) == "newton" and auto_solver("optimal", {}) == "ipopt"
    assert auto_solver("feasibility", {}, square=False) == "ipopt"  # newton solves square systems only
    assert auto_solver("feasibility", {"fatrop.tol": 1e-9}) == "fatrop"
    assert auto_solver("feasibility", {"newton.x": 1}) == "newton"  # newton takes no options: by the mode


def test_a_registered_term_is_built_weighted_and_checked_from_its_declaration(monkeypatch):
    spec = load(ROOT / "models" / "book_linear.yaml")  # before the declaration: ObjectiveSpec has no toy field
    monkeypatch.setitem(OBJECTIVE_TERMS, "toy", ObjectiveTerm("toy", "m²", TermNeeds(
        joint_space="the toy reads the joints", min_degree=2)))

    class Toy(objectives.Term):
        name = "toy"

        def value(self, x):
            return ca.sumsqr(x.p)

    monkeypatch.setattr(objectives, "TERMS", dict(objectives.TERMS))
    objectives.register(Toy)
    assert Toy.units() == "m²" and Toy.needs().min_degree == 2
    weights = SimpleNamespace(**{**{n: 0.0 for n in OBJECTIVE_TERMS}, "toy": 2.5})
    dae = SimpleNamespace(L=SimpleNamespace(n_q=0, joints=SimpleNamespace(slots=[])),
                          opts=SimpleNamespace(objective=weights, mode="optimal"))
    obj = objectives.objective_for(dae)
    assert list(obj.terms) == ["toy"] and obj.terms["toy"].weight == 2.5
    p = ca.DM([1.0, 2.0])
    point = objectives.PathPoint(0.0, p, None, None, None, None, None, None)
    assert float(ca.evalf(obj.density(point))) == pytest.approx(2.5 * 5.0)

    assert not spec.collocation.joint_space
    with pytest.raises(SpecError, match="the toy reads the joints; expected joint_space: true or no toy weight") as e:
        _term_needs(spec, OBJECTIVE_TERMS["toy"])
    assert "collocation.objective.toy" in str(e.value)
    one = spec.model_copy(update={"collocation": spec.collocation.model_copy(update={"joint_space": True, "degree": 1})})
    with pytest.raises(SpecError, match="the second derivative of a degree-1 polynomial is zero"):
        _term_needs(one, OBJECTIVE_TERMS["toy"])
