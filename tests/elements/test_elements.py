"""The elastic elements as plug-ins (:mod:`ocp.elements`): the registry finds one element per
module and builds the spec's ``elastic:`` union from them; the elements import nothing above
the core; no module outside the package compares an elastic kind; and an element that declares
itself nonlinear gets the book's statics by Newton on the model (:mod:`ocp.methods.book.newton_statics`).
"""
from __future__ import annotations

import ast
import dataclasses
import pkgutil
import typing
from pathlib import Path

import numpy as np
import pytest
from conftest import model_of, shipped_spec
from source_scan import string_comparisons

import ocp.elements as elements
from ocp.elements import KINDS
from ocp.elements.base import Element
from ocp.errors import ModelError
from ocp.methods.book import solver
from ocp.methods.book.newton_statics import newton_statics
from ocp.methods.book.statics import solve_statics
from ocp.model.task import Task
from ocp.pipeline import system_of
from ocp.spec.model import Spec

ROOT = Path(__file__).resolve().parents[2] / "ocp"
PACKAGE = ROOT / "elements"
# comparisons with a kind's name that are not an elastic kind, with the reason
NOT_A_KIND = {ROOT / "outputs" / "animate" / "collada.py": "a COLLADA transform tag (<matrix>)"}
SPECS = ["book_linear", "planar_two_arm", "spatial_three_arm"]


def _modules() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules([str(PACKAGE)]) if not m.name.startswith("_") and m.name != "base")


def test_the_registry_holds_one_element_per_module_and_is_the_specs_union():
    assert {"connections", "matrix"} <= set(KINDS)
    assert sorted(cls.__module__.rsplit(".", 1)[1] for cls in KINDS.values()) == _modules()
    for kind, cls in KINDS.items():
        assert issubclass(cls, Element) and typing.get_args(cls.model_fields["kind"].annotation) == (kind,)
    union = typing.get_args(Spec.model_fields["elastic"].annotation)
    assert list(union) == list(KINDS.values())
    assert elements.element("matrix") is KINDS["matrix"]
    with pytest.raises(KeyError, match="expected one of"):
        elements.element("nope")


def test_every_element_implements_the_interface():
    needed = ("unloaded", "linearization", "energy", "path")
    for kind, cls in KINDS.items():
        missing = [m for m in needed if getattr(cls, m) is getattr(Element, m)]
        assert not missing, f"{kind}: {missing}"
        assert isinstance(cls.linear, bool) and isinstance(cls.simulable, bool) and cls.leaves


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.add(node.module)
    return out


def test_the_elements_import_only_the_core():
    allowed = ("ocp.core", "ocp.errors", "ocp.elements", "numpy", "casadi", "pydantic",
               "__future__", "typing", "dataclasses", "importlib", "pkgutil")
    for f in sorted(PACKAGE.glob("*.py")):
        bad = [m for m in _imports(f) if not any(m == a or m.startswith(a + ".") for a in allowed)]
        assert not bad, f"{f.name} imports {bad}"


def test_the_scan_sees_a_comparison_of_an_elastic_kind():
    source = ('def f(spec):\n    return spec.elastic.kind == "matrix"\n'
              'def g(e):\n    kind = e.kind\n    return kind in ("connections", "other")\n')
    assert string_comparisons(source, set(KINDS)) == [2, 5]


def test_no_module_outside_the_elements_compares_an_elastic_kind():
    hits = [f"{f.relative_to(ROOT)}:{line}" for f in sorted(ROOT.rglob("*.py"))
            if PACKAGE not in f.parents and f not in NOT_A_KIND
            for line in string_comparisons(f.read_text(), set(KINDS))]
    assert hits == [], f"ask the element (ocp.elements.base.Element), do not compare its kind: {hits}"
    assert all(f.exists() and string_comparisons(f.read_text(), set(KINDS)) for f in NOT_A_KIND)


@pytest.mark.parametrize("name", SPECS)
def test_the_model_carries_the_elements_linear_flag(name):
    spec = shipped_spec(name)
    assert model_of(spec).linear is spec.elastic.linear is True


def _pose_of(model, statics) -> np.ndarray:
    return np.concatenate([np.asarray(model.space.moved(model.Yu[model.slice(nm)], statics.node(nm)[0]), float).ravel()
                           for nm in model.names])


@pytest.mark.parametrize("name", SPECS)
def test_newton_statics_solves_the_models_equations_with_the_linear_knowns(name):
    """Any choice of knowns: the poses Newton finds make the model's elastic forces the known
    ones; on the line the model is linear and Newton is the linear statics."""
    spec = shipped_spec(name)
    model = model_of(spec)
    n, obj, lead = model.n, spec.object.name, spec.leader
    rng = np.random.default_rng(4)
    known_F = {nm: rng.standard_normal(n) * 2.0 for nm in spec.followers}
    known_F[obj] = model.G[model.slice(obj)]
    known_y = {lead: rng.standard_normal(n) * 1e-3}
    lin = solve_statics(model.K, model.names, n, known_y, known_F)
    new = newton_statics(model, known_y, known_F)
    Fe = np.asarray(model.elastic(_pose_of(model, new), np.zeros(n), np.zeros(n))).ravel()
    assert np.abs(Fe - new.Fe).max() < 1e-10 * np.abs(new.Fe).max()
    assert np.array_equal(new.node(lead)[0], known_y[lead])
    assert all(np.array_equal(new.node(nm)[1], f) for nm, f in known_F.items())
    if spec.space == "line":
        assert np.abs(new.y - lin.y).max() < 1e-15 and np.abs(new.Fe - lin.Fe).max() < 1e-11
    else:  # second order in the displacements: close to the linear statics, not equal
        assert 0 < np.abs(new.y - lin.y).max() < 5e-2 * np.abs(lin.y).max()


def test_newton_statics_refuses_the_knowns_the_linear_statics_refuses():
    model = model_of(shipped_spec("book_linear"))
    with pytest.raises(ModelError, match="under-determined"):
        newton_statics(model, {}, {"arm2": np.zeros(1)})
    with pytest.raises(ModelError, match="singular"):
        newton_statics(model, {}, {nm: np.zeros(1) for nm in model.names})


@pytest.mark.parametrize("name", SPECS)
def test_the_books_statics_take_newton_for_a_nonlinear_element(name, monkeypatch):
    system = system_of(shipped_spec(name))
    calls = []

    def recorded(*args):
        calls.append(args)
        return newton_statics(*args)

    monkeypatch.setattr(solver, "newton_statics", recorded)
    t0 = float(Task(system).phases[0].t0)
    linear = solver.statics_at_start(Task(system), t0)
    assert calls == []
    nonlinear = dataclasses.replace(system, model=dataclasses.replace(system.model, linear=False))
    newton = solver.statics_at_start(Task(nonlinear), t0)
    assert len(calls) == 1
    # the start state here is nearly linear: both agree to the nonlinear terms
    assert np.abs(newton.y - linear.y).max() < 1e-6 * max(np.abs(linear.y).max(), 1e-3)
