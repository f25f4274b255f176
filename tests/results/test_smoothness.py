"""A nominal a controller can track: accelerations that are the derivatives of the rates, forces
that do not chatter (ocp.results.smoothness), measured on every nominal."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import shipped_spec
from ocp.pipeline import solve
from ocp.results.acceptance import smooth
from ocp.results.nominal import Status
from ocp.results.smoothness import CHATTER_TOL, RATE_TOL, measure


def _with(nom, columns: dict):
    """The nominal with some of its columns replaced."""
    return dataclasses.replace(nom, columns={**nom.columns, **columns})


@pytest.fixture(scope="module")
def book():
    return solve(shipped_spec("book_linear"), method="book")


def test_every_nominal_carries_its_smoothness_and_the_book_example_is_smooth(book):
    assert book.meta.status is Status.SOLVED
    assert 0 <= book.meta.residuals["smoothness_rate"] < 1e-3 * RATE_TOL
    assert 0 <= book.meta.residuals["smoothness_chatter"] < 1e-2 * CHATTER_TOL


def test_the_rate_measure_is_the_central_differences_truncation_error(book):
    """dY = sin ωt, ddY = ω cos ωt: the fourth-order central difference of sin ωt is
    ω cos ωt (8 sin ωh − sin 2ωh) / (6ωh), so relative to the largest |ddY| (ω, on this grid) the
    measure is 1 − (8 sin ωh − sin 2ωh) / (6ωh)."""
    t, w = book.t, 1000.0  # ωh = 0.5: far above the nominal's own truncation error
    h = float(t[1] - t[0])
    nom = _with(book, {"dY.object.z": np.sin(w * t), "ddY.object.z": w * np.cos(w * t)})
    m = measure(nom)
    assert m["rate_column"] == "ddY.object.z"
    assert m["rate"] == pytest.approx(1 - (8 * np.sin(w * h) - np.sin(2 * w * h)) / (6 * w * h), rel=2e-3)


def test_an_acceleration_that_is_not_the_rates_derivative_is_named_and_not_solved(book):
    k = int(np.searchsorted(book.t, 2.5))
    dd = book["ddq.arm2.slide"].copy()
    peak = float(np.abs(dd).max())
    dd[k] += 0.5 * peak
    out = smooth(_with(book, {"ddq.arm2.slide": dd}))
    assert out.meta.status is Status.INACCURATE
    # the spike against the block's largest |q̈| (the spike itself, where it is the largest)
    assert out.meta.residuals["smoothness_rate"] == pytest.approx(0.5 * peak / max(peak, abs(dd[k])), rel=0.02)
    assert any("ddq.arm2.slide is not the derivative of its rate at t = 2.5" in s for s in out.meta.messages)


def test_a_torque_that_switches_from_sample_to_sample_chatters(book):
    tau = book["tau.arm1.slide"].copy()
    span = float(tau.max() - tau.min())
    window = (book.t > 3.0) & (book.t < 3.01)
    tau[window] += 0.1 * span * (-1.0) ** np.arange(window.sum())  # second differences 0.4 of the range
    m = measure(_with(book, {"tau.arm1.slide": tau}))
    assert m["chatter_column"] == "tau.arm1.slide" and 3.0 < m["chatter_time"] < 3.01
    assert m["chatter"] == pytest.approx(0.4 * span / float(tau.max() - tau.min()), rel=0.05)
    out = smooth(_with(book, {"tau.arm1.slide": tau}))
    assert out.meta.status is Status.INACCURATE and any("chatters" in s for s in out.meta.messages)
