"""The methods as plug-ins (:mod:`ocp.methods`): options refused by name before any work, an
unknown method refused with a suggestion, the command line's choices read from the registry,
and no method name compared with a string anywhere else in ``ocp/``."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import shipped_spec
from source_scan import flag_choices, string_comparisons
from ocp import methods
from ocp.cli.parser import _parser
from ocp.errors import SpecError
from ocp.results.nominal import Status
from ocp.pipeline import solve

ROOT = Path(__file__).resolve().parents[2] / "ocp"


def test_a_collocation_option_given_to_the_book_is_refused_naming_both():
    spec = shipped_spec("book_linear")
    with pytest.raises(SpecError) as err:
        solve(spec, "book", intervals=10)
    assert err.value.path == "intervals"
    assert "'book'" in str(err.value) and "'intervals'" in str(err.value)
    assert "'collocation' takes it" in str(err.value)  # where the option belongs


def test_the_collocation_takes_its_options_and_refuses_a_misspelt_one():
    spec = shipped_spec("book_linear")
    nom = solve(spec, "collocation", intervals=10)
    assert nom.meta.method == "collocation" and nom.meta.status is Status.SOLVED
    assert nom.t.size > 1 and all(np.isfinite(v).all() for v in nom.columns.values())
    with pytest.raises(SpecError, match=r"'intervls'.*did you mean 'intervals'"):
        solve(spec, "collocation", intervls=10)


def test_an_unknown_method_is_a_spec_error_with_a_suggestion():
    with pytest.raises(SpecError) as err:
        solve(shipped_spec("book_linear"), "colocation")
    assert err.value.path == "method"
    assert "did you mean 'collocation'" in str(err.value) and "book, collocation" in str(err.value)
    with pytest.raises(SpecError, match="unknown method 'nope'"):
        methods.get("nope")


def test_every_registered_method_keeps_the_protocol():
    for name in methods.names():
        m = methods.get(name)
        assert isinstance(m, methods.Method) and m.name == name
    assert not methods.get("book").accepts_options
    assert {"intervals", "solver", "mode"} <= methods.get("collocation").option_names


def test_the_cli_method_choices_are_the_registry_names():
    choices = flag_choices(_parser(), "--method")
    assert {"solve", "sweep", "sensitivity"} <= set(choices)
    assert all(c == methods.names() for c in choices.values()), choices


def test_the_reader_finds_a_name_comparison():
    known = set(methods.names())
    assert string_comparisons('if method == "book":\n    pass\nx = "collocation" != y', known, in_literals=False) == [1, 3]
    assert string_comparisons('labels = ("book", "collocation")', known, in_literals=False) == []


def test_no_method_name_is_compared_outside_the_registry():
    bad = [f"{f.relative_to(ROOT)}:{line}" for f in sorted(ROOT.rglob("*.py")) if f != ROOT / "methods" / "__init__.py" for line in string_comparisons(f.read_text(), set(methods.names()), in_literals=False)]
    assert not bad, f"method names compared with strings (ask ocp.methods instead): {bad}"
