"""Stage 1 sampled on a nominal (ocp.results.stage1), written as ``stage1.csv``, read back and drawn.

The book example with coordinated lifting and motion: massless, undamped connections, so the
Stage-1 motion is the closed form of the coordinated motion (the follower force stays at its
end-of-gripping value, arm1 takes the object's inertia), and Stage 2 reproduces it.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from closed_forms import CK, CP, MODELS, S1, S3, G, M, book_object
from conftest import spec_data

from ocp import pipeline
from ocp.results import nominal as nominal_io
from ocp.spec import parse


def _coordinated(dt=0.05, lifting=None):
    data = spec_data("book_linear")
    data["dt"] = dt
    if lifting is not None:
        data["phases"][1]["trajectory"] = {"z": lifting}
    for ph in data["phases"][1:]:
        ph["forces"] = "coordinated"
    return parse(data, MODELS)


@pytest.fixture(scope="module")
def nominal():
    return pipeline.solve(_coordinated(), joints=False)


def test_stage1_is_the_closed_form_and_stage2_reproduces_it(nominal):
    s1 = nominal.stage1
    assert s1 is not None and [p.name for p in s1.phases] == ["lifting", "motion"]
    assert s1.t[0] == pytest.approx(1.0) and s1.t[-1] == pytest.approx(4.0)
    Y2, _, a2 = book_object(s1.t)
    F2 = -100.0  # the follower's force at the end of gripping, carried unchanged (R_r = I, massless)
    F1 = M * (a2 + G) - F2
    np.testing.assert_allclose(s1["F.arm2.z"], F2, atol=1e-9)
    np.testing.assert_allclose(s1["F.arm1.z"], F1, atol=1e-8)
    np.testing.assert_allclose(s1["Y.object.z"], Y2, atol=1e-13)
    np.testing.assert_allclose(s1["Y.arm2.z"], Y2 + S3 + F2 / CK, atol=1e-12)
    np.testing.assert_allclose(s1["Y.arm1.z"], Y2 - S1 + F1 / CP, atol=1e-12)
    # undamped, massless: Stage 2 is Stage 1 (but at t = 1 s, a sample of the gripping phase,
    # where the follower force is still rising; Stage 1 starts there with the motion's rates)
    k = np.searchsorted(nominal.t, s1.t[1:])
    for name in s1.columns:
        np.testing.assert_allclose(nominal[name][k], s1[name][1:], atol=1e-8, err_msg=name)


def test_stage1_csv_is_part_of_the_run_and_read_back(nominal, tmp_path):
    out = tmp_path / "run"
    paths = nominal_io.write(nominal, out)
    assert paths["stage1"].name == "stage1.csv"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["files"]["stage1"] == "stage1.csv" and "stage1.csv" in summary["manifest"]
    head = (out / "stage1.csv").read_text().splitlines()[0].split(",")
    assert head[0] == "t" and "Y.arm1.z" in head and "F.arm2.z" in head
    back = nominal_io.read(out)
    s1, b1 = nominal.stage1, back.stage1
    assert b1 is not None and list(b1.columns) == list(s1.columns) and b1.phases == s1.phases
    np.testing.assert_allclose(b1.t, s1.t, atol=1e-12, rtol=0)  # the CSV's times are the grid's, to 1e-12 s
    for name in s1.columns:  # the values exactly (%.17g)
        assert np.array_equal(b1[name], s1[name]), name
    # a changed byte is refused by the manifest
    (out / "stage1.csv").write_text((out / "stage1.csv").read_text().replace("t,", "t ,", 1))
    with pytest.raises(Exception, match="stage1.csv"):
        nominal_io.read(out)


def test_node_figure_draws_stage1_dashed(nominal):
    from ocp.outputs.plots import STAGE1_LABEL, plot_nodes

    fig = plot_nodes(nominal)
    lines = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_linestyle() == "--" and len(ln.get_xdata()) > 2]
    assert len(lines) == 3  # arm1, arm2, object (the phase marks are two-point lines)
    assert STAGE1_LABEL == "Stage 1 (quasi-static)"
    assert [ln.get_label() for ln in lines].count(STAGE1_LABEL) == 1
    x = np.concatenate([ln.get_xdata() for ln in lines])
    assert x.min() == pytest.approx(1.0) and x.max() == pytest.approx(4.0)  # the coordinated phases only


def test_two_points_of_a_linear_part_give_the_dense_stage1():
    """Step 3: a linear part of the trajectory needs only its two end points.  The tool evaluates
    the profiles exactly at every output sample, so the rule is subsumed: Stage 1 on a two-point
    grid of a linear lift equals the dense one at the shared samples, and the dense one is the
    straight line between them (no acceleration, no rotation: Y⁰ is affine in Y⁰_0)."""
    lift = {"kind": "linear", "start": 0.2, "end": 0.3}
    coarse = pipeline.solve(_coordinated(dt=1.0, lifting=lift), joints=False).stage1
    dense = pipeline.solve(_coordinated(dt=0.05, lifting=lift), joints=False).stage1
    m = (dense.t >= 1.0 - 1e-12) & (dense.t <= 2.0 + 1e-12)
    for name in ("Y.arm1.z", "Y.arm2.z", "Y.object.z", "F.arm1.z", "F.arm2.z"):
        c = np.interp(dense.t[m], coarse.t[:2], coarse[name][:2])
        np.testing.assert_allclose(dense[name][m], c, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(dense["F.arm1.z"][m], M * G + 100.0, atol=1e-9)  # no inertia on a line
