"""Solver-path choices that are not derivatives: the fatrop set-up warning, the thread limit, auto."""
from __future__ import annotations

import warnings

import pytest

from collocation_setup import collocate, options_of
from conftest import shipped_spec
from ocp.methods.collocation.solvers import FatropSetupWarning, fatrop_setup_estimate, solver_threads
from ocp.errors import SpecError


@pytest.mark.parametrize("N, measured", [(500, 0.25), (1000, 0.93), (2000, 3.98), (4000, 19.8)])
def test_fatrop_setup_estimate_follows_the_measured_square_law(N, measured):
    assert measured / 1.4 < fatrop_setup_estimate(N) < measured * 1.4


def test_fatrop_warns_only_before_a_long_setup():
    spec = shipped_spec("book_linear")
    with warnings.catch_warnings():
        warnings.simplefilter("error", FatropSetupWarning)
        short = collocate(spec, intervals=200, solver="fatrop")  # ~0.05 s: no warning
    assert "estimated" not in short.meta.messages[0]
    assert fatrop_setup_estimate(2100) > 5.0 > fatrop_setup_estimate(1900)


@pytest.mark.parametrize("raw", ["0", "-2", "two", "1.5"])
def test_a_bad_thread_count_names_the_environment_variable(monkeypatch, raw):
    monkeypatch.setenv("OCP_SOLVER_THREADS", raw)
    with pytest.raises(SpecError) as err:
        solver_threads()
    assert str(err.value).startswith("OCP_SOLVER_THREADS: ") and repr(raw) in str(err.value)


def test_thread_count_defaults_to_one_and_is_overridable(monkeypatch):
    monkeypatch.delenv("OCP_SOLVER_THREADS", raising=False)
    assert solver_threads() == 1
    monkeypatch.setenv("OCP_SOLVER_THREADS", "2")
    assert solver_threads() == 2


def test_auto_picks_newton_in_feasibility_ipopt_in_optimal_and_follows_solver_options():
    spec = shipped_spec("planar_two_arm")
    assert options_of(spec).chosen_solver == "newton"
    assert options_of(spec, mode="optimal", objective={"coordination": 1.0}).chosen_solver == "ipopt"
    assert options_of(spec, solver_options={"ipopt.max_iter": 3}).chosen_solver == "ipopt"
    assert options_of(spec, solver="fatrop").chosen_solver == "fatrop"
