"""Console summaries and notes carry units; scales are kept apart from the residuals.

References: the unit of each column kind (docs/spec.md, 'Units'), the book example's prescribed
motion (docs/examples.md, 'Book example': the sine of the motion phase starts at full speed, so
the object's velocity jumps at T_d = 2 s), recomputed here from the nominal's own velocity
column on either side of the boundary.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ocp.results.nominal import Meta, Status, read, with_unit, write
from ocp.outputs.report import solve_lines
from ocp.pipeline import solve
from ocp.spec import load

BOOK = Path(__file__).resolve().parents[2] / "models" / "book_linear.yaml"


def test_with_unit_formats_the_number_and_joins_mixed_units():
    assert with_unit(0.125664, "m/s", ".6g") == "0.125664 m/s"
    assert with_unit(2.5e-13, ("N", "N*m", "N")) == "2.5e-13 N or N·m"
    assert with_unit(3.0, "m/s^2") == "3 m/s²"
    assert with_unit(1.5, "1") == "1.5" and with_unit(1.5) == "1.5"


def test_meta_scales_round_trip_and_refuse_negative_values():
    meta = Meta(method="book", status=Status.SOLVED, residuals={"equilibrium_max": 1e-12},
                scales={"force_scale": 371.0})
    back = Meta.from_dict(json.loads(json.dumps(meta.to_dict())))
    assert back.scales == {"force_scale": 371.0} and back.residuals == {"equilibrium_max": 1e-12}
    assert Meta.from_dict({k: v for k, v in meta.to_dict().items() if k != "scales"}).scales == {}
    with pytest.raises(ValueError, match="scales"):
        Meta(method="book", status=Status.SOLVED, scales={"force_scale": -1.0})


@pytest.fixture(scope="module")
def book():
    return solve(BOOK, method="book")


def test_force_scale_is_a_scale_not_a_residual(book, tmp_path):
    res, scales = book.meta.residuals, book.meta.scales
    assert "force_scale" not in res
    # the largest contact force of the nominal, or the largest weight, recomputed from the columns and the spec
    spec = load(BOOK)
    forces = np.hstack([book.block("F", c) for c in book.contacts])
    weights = [m * spec.gravity for m in (spec.object.mass, *(c.mass for c in spec.contacts))]
    assert scales["force_scale"] == pytest.approx(max(np.abs(forces).max(), *weights), rel=1e-15)
    assert res["equilibrium_relative"] == pytest.approx(res["equilibrium_max"] / scales["force_scale"], rel=1e-12)
    paths = write(book, tmp_path / "out")
    summary = json.loads(paths["summary"].read_text())
    assert "force_scale" not in summary["residuals"] and summary["scales"] == dict(scales)
    assert read(tmp_path / "out").meta.scales == scales


def test_solve_lines_give_every_residual_its_unit_and_the_note_its_unit(book, tmp_path):
    lines = solve_lines(book, "book", "book_linear", tmp_path)
    res_lines = [ln for ln in lines if ln.lstrip().startswith("residual")]
    assert len(res_lines) == len(book.meta.residuals) and not any("force_scale" in ln for ln in lines)
    expected = {"equilibrium_max": " N", "ik.arm1": " m", "torque_check.arm1": " N"}  # line space: forces only
    for ln in res_lines:
        key = ln.split()[1]
        if key in expected:
            assert ln.endswith(expected[key]), ln
    rel = next(ln for ln in res_lines if ln.split()[1] == "equilibrium_relative")
    assert rel.endswith(f"of the largest force, {book.meta.scales['force_scale']:.4g} N")
    # the velocity jump at T_d, from the nominal's velocity on either side of t = 2 s
    note = next(ln for ln in lines if "jumps by" in ln)
    t, v = book.t, book["dY.object.z"]
    k = int(np.searchsorted(t, 2.0))
    jump = v[k + 1] - v[k - 1]
    shown = float(note.split("jumps by ")[1].split()[0])
    assert note.split("jumps by ")[1].split()[1] == "m/s"
    assert shown == pytest.approx(jump, rel=1e-3)
