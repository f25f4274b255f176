"""The Spec stays at the boundary: below the spec package no function takes one.

Every function of ``ocp/`` is read from its source; a parameter named ``spec`` is allowed only
in the spec package, the command line and the pipeline module (at most a dozen functions
there), so that the methods see a Task of a System, the outputs a System or a nominal.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "ocp"
# the package front (ocp/__init__.py) hands its arguments to the pipeline unread
BOUNDARY = ("spec/", "cli/", "pipeline.py", "__init__.py")


def spec_parameters(source: str) -> list[str]:
    """Names of the functions in ``source`` with a parameter named ``spec``."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            a = node.args
            if "spec" in [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)]:
                out.append(getattr(node, "name", "<lambda>"))
    return out


def _all() -> dict[str, list[str]]:
    return {f.relative_to(ROOT).as_posix(): names for f in sorted(ROOT.rglob("*.py"))
            if (names := spec_parameters(f.read_text()))}


def test_the_reader_sees_a_spec_parameter():
    src = "def f(spec):\n    pass\nclass A:\n    def g(self, *, spec=None):\n        pass\nh = lambda spec: 0\n"
    assert spec_parameters(src) == ["f", "g", "<lambda>"]
    assert spec_parameters("def f(system, spec_name):\n    pass\n") == []


def test_only_the_boundary_takes_a_spec():
    found = _all()
    below = {f: names for f, names in found.items() if not f.startswith(BOUNDARY)}
    assert not below, f"functions below the spec package that take a spec: {below}"
    assert "spec/__init__.py" in found  # the scan is not vacuous: the loader takes one


def test_the_pipeline_takes_a_spec_in_at_most_a_dozen_functions():
    assert len(_all().get("pipeline.py", [])) <= 12
