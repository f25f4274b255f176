"""Time profiles: values and derivatives (orders 0–4) against closed forms, numeric vs symbolic.

The closed forms here are written out by hand (numpy polynomials, chain rule), independently
of the CasADi differentiation that :mod:`ocp.core.profiles` uses.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import Polynomial
from scipy.interpolate import CubicSpline

from ocp.core.profiles import MAX_ORDER, Exponential, Hold, Linear, Signal, Sine, Smoothstep, Table, septic

T0, T1 = 1.0, 2.5
ORDERS = range(MAX_ORDER + 1)
SIGMA = Polynomial([0, 0, 0, 0, 35, -84, 70, -20])  # septic smoothstep in τ


def numeric(profile, t, order, t0=T0, t1=T1):
    return Signal([profile], t0, t1).evaluate(t, order)[:, 0]


def symbolic(profile, t, order, t0=T0, t1=T1):
    """The same derivative through Signal.symbolic on an MX symbol, evaluated pointwise."""
    sig = Signal([profile], t0, t1)
    s = ca.MX.sym("s")
    f = ca.Function("f", [s], [sig.symbolic(s, order)])
    return np.array([float(f(ti)) for ti in t])


def tgrid(n=13):
    return np.linspace(T0, T1, n)


# -------------------------------------------------------------------------- septic smoothstep

def test_septic_boundary_conditions():
    assert septic(0.0) == 0.0 and septic(1.0) == 1.0
    for k in (1, 2, 3):
        d = SIGMA.deriv(k)
        assert d(0.0) == pytest.approx(0.0, abs=1e-12)
        assert d(1.0) == pytest.approx(0.0, abs=1e-12)
    assert SIGMA.deriv(4)(0.0) == pytest.approx(840.0)  # the first non-zero one: a C³ start
    tau = np.linspace(0, 1, 11)
    np.testing.assert_allclose(septic(tau), SIGMA(tau), atol=1e-14)
    assert np.all(np.diff(septic(np.linspace(0, 1, 101))) > 0)  # monotone


# --------------------------------------------------------------------------------- closed forms

@pytest.mark.parametrize("order", ORDERS)
def test_hold(order):
    t = tgrid()
    expect = np.full_like(t, 0.2) if order == 0 else np.zeros_like(t)
    np.testing.assert_allclose(numeric(Hold(value=0.2), t, order), expect, atol=1e-14)


@pytest.mark.parametrize("order", ORDERS)
def test_linear(order):
    t, p = tgrid(), Linear(kind="linear", start=0.2, end=0.5)
    T = T1 - T0
    expect = {0: 0.2 + 0.3 * (t - T0) / T, 1: np.full_like(t, 0.3 / T)}.get(order, np.zeros_like(t))
    np.testing.assert_allclose(numeric(p, t, order), expect, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_smoothstep(order):
    t, p = tgrid(), Smoothstep(kind="smoothstep", start=0.2, end=0.3)
    T = T1 - T0
    tau = (t - T0) / T
    expect = (0.2 if order == 0 else 0.0) + 0.1 * SIGMA.deriv(order)(tau) / T**order
    np.testing.assert_allclose(numeric(p, t, order), expect, rtol=1e-11, atol=1e-11)
    if order in (1, 2, 3):  # zero rates at both ends: the book's "smooth start and stop"
        np.testing.assert_allclose(numeric(p, [T0, T1], order), 0.0, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_exponential_eq_268(order):
    """F0 (1 + e^{c τ}), c = ln(Fs/F0 − 1)/T: the book's gripping force F0 = −20, Fs = −100."""
    t, p = tgrid(), Exponential(kind="exponential", base=-20.0, end=-100.0)
    T = T1 - T0
    c = math.log(100.0 / 20.0 - 1.0) / T
    tau = t - T0
    expect = -20.0 * c**order * np.exp(c * tau) + (-20.0 if order == 0 else 0.0)
    np.testing.assert_allclose(numeric(p, t, order), expect, rtol=1e-12)


def test_exponential_start_and_end():
    p = Exponential(kind="exponential", base=-20.0, end=-100.0)
    assert numeric(p, [T0], 0)[0] == pytest.approx(-40.0)  # 2·base: the book's F_c2(0) = −40 N
    assert numeric(p, [T1], 0)[0] == pytest.approx(-100.0)
    assert p.start_value(T0, T1) == pytest.approx(-40.0)
    assert p.end_value(T0, T1) == pytest.approx(-100.0)


@pytest.mark.parametrize("end", [-40.0, -30.0, 50.0])
def test_exponential_refuses_ratio_not_above_two(end):
    with pytest.raises(ValueError, match="expected end/base > 2"):
        Exponential(kind="exponential", base=-20.0, end=end)


@pytest.mark.parametrize("order", ORDERS)
def test_sine(order):
    t = tgrid()
    p = Sine(kind="sine", offset=-100.0, amplitude=10.0, period=0.5, phase=0.3)
    w = 2 * math.pi / 0.5
    expect = 10.0 * w**order * np.sin(w * (t - T0) + 0.3 + order * math.pi / 2) + (-100.0 if order == 0 else 0.0)
    np.testing.assert_allclose(numeric(p, t, order), expect, rtol=1e-10, atol=1e-9 * w**order)


@pytest.mark.parametrize("period", [0.0, -1.0])
def test_sine_refuses_non_positive_period(period):
    with pytest.raises(ValueError, match="greater than 0"):
        Sine(kind="sine", amplitude=1.0, period=period)


# ----------------------------------------------------------------------- numeric vs symbolic

def test_signal_evaluate_agrees_with_symbolic():
    profiles = [
        Hold(value=0.2),
        Linear(kind="linear", start=0.0, end=1.0),
        Smoothstep(kind="smoothstep", start=0.3, end=-0.1),
        Exponential(kind="exponential", base=5.0, end=40.0),
        Sine(kind="sine", offset=1.0, amplitude=0.5, period=0.7, phase=-0.2),
    ]
    sig = Signal(profiles, T0, T1)
    t = tgrid(7)
    s = ca.SX.sym("s")
    f = ca.Function("f", [s], [sig.symbolic(s, k) for k in ORDERS])
    for k in ORDERS:
        sym = np.hstack([np.asarray(f(ti)[k]) for ti in t]).T
        np.testing.assert_allclose(sig.evaluate(t, k), sym, rtol=1e-13, atol=1e-10)
    outs = sig.function(t[3])
    assert len(outs) == MAX_ORDER + 1
    np.testing.assert_allclose(np.asarray(outs[2]).ravel(), sig.evaluate([t[3]], 2)[0], rtol=1e-13)


def test_signal_shapes():
    sig = Signal([Hold(value=1.0), Hold(value=2.0)], 0.0, 1.0)
    assert sig.evaluate([0.0, 0.5, 1.0]).shape == (3, 2)
    assert sig.evaluate(0.5).shape == (1, 2)


# ------------------------------------------------------------------------------------ tables

def _write_table(tmp_path, t, v, name="tab.csv"):
    (tmp_path / name).write_text("t,v,w\n" + "".join(f"{float(a)!r},{float(b)!r},0\n" for a, b in zip(t, v)))
    return Table(kind="table", file=name, column="v").bind(tmp_path)


@pytest.fixture
def smooth_table(tmp_path):
    knots = np.linspace(0.0, 3.0, 61)  # h = 0.05
    return knots, _write_table(tmp_path, knots, np.sin(2 * knots))


def test_table_matches_scipy_cubic_spline(smooth_table):
    knots, tab = smooth_table
    ref = CubicSpline(knots, np.sin(2 * knots), bc_type="not-a-knot")
    t0, t1 = 0.5, 2.5  # a phase inside the table
    t = np.linspace(t0, t1, 41) + 0.013 * np.sin(np.arange(41))  # off the knots too
    t = np.clip(t, t0, t1)
    # t1 = 2.5 is a knot, where the 3rd derivative jumps: inside the phase it is the left limit
    inside = np.where(t == t1, np.nextafter(t1, -np.inf), t)
    for k in range(4):
        np.testing.assert_allclose(numeric(tab, t, k, t0, t1), ref(inside, k), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(symbolic(tab, t, k, t0, t1), ref(inside, k), rtol=1e-10, atol=1e-9)
    assert abs(ref(t1, 3) - ref(inside[-1], 3)) > 0.1  # the jump is real, so the choice matters
    np.testing.assert_allclose(numeric(tab, t, 4, t0, t1), 0.0)
    np.testing.assert_allclose(symbolic(tab, t, 4, t0, t1), 0.0, atol=1e-12)


def test_table_approximates_smooth_function(smooth_table):
    """Cubic-spline error bounds: O(h⁴) for values, O(h³) for rates (sampled function sin 2t)."""
    knots, tab = smooth_table
    h = knots[1] - knots[0]
    t = np.linspace(0.0, 3.0, 2001)
    f = [np.sin(2 * t), 2 * np.cos(2 * t), -4 * np.sin(2 * t)]
    M4 = 16.0  # max |f⁗|
    bounds = [M4 * h**4, M4 * h**3, M4 * h**2]  # generous constants (5/384, 1/24, 3/8 for clamped)
    for k in range(3):
        err = np.abs(numeric(tab, t, k, 0.0, 3.0) - f[k]).max()
        assert err < bounds[k], (k, err, bounds[k])


def test_table_continuity_at_knots(smooth_table):
    """C²: orders 0–2 continuous across every knot, symbolic path included; order 3 may jump."""
    knots, tab = smooth_table
    t0, t1 = 0.0, 3.0
    inner = knots[1:-1]
    eps = 1e-9
    for k in range(3):
        left = symbolic(tab, inner - eps, k, t0, t1)
        right = symbolic(tab, inner + eps, k, t0, t1)
        at = symbolic(tab, inner, k, t0, t1)
        scale = 4.0 ** (k + 1)
        np.testing.assert_allclose(left, right, atol=scale * 1e-7)
        np.testing.assert_allclose(at, right, atol=scale * 1e-7)


def test_table_end_values(smooth_table):
    knots, tab = smooth_table
    assert tab.start_value(0.5, 2.5) == pytest.approx(CubicSpline(knots, np.sin(2 * knots))(0.5), rel=1e-12)
    assert tab.end_value(0.0, 3.0) == pytest.approx(math.sin(6.0), abs=1e-12)


def test_table_check_coverage(smooth_table):
    _, tab = smooth_table
    tab.check(0.0, 3.0)
    with pytest.raises(ValueError, match=r"expected table 'tab.csv' to cover the phase \[0, 3.5\] s"):
        tab.check(0.0, 3.5)


def test_table_rejects_bad_files(tmp_path):
    with pytest.raises(ValueError, match="expected an existing table file"):
        Table(kind="table", file="none.csv", column="v").bind(tmp_path).spline
    tab = _write_table(tmp_path, [0, 1, 2, 3], [0, 1, 0, 1])
    with pytest.raises(ValueError, match="expected a column 'q'"):
        Table(kind="table", file="tab.csv", column="q").bind(tmp_path).spline
    tab = _write_table(tmp_path, [0, 1, 1, 3], [0, 1, 0, 1], "dup.csv")
    with pytest.raises(ValueError, match="strictly increasing"):
        tab.spline
    (tmp_path / "text.csv").write_text("t,v\n0,a\n1,b\n2,c\n3,d\n")
    with pytest.raises(ValueError, match="expected comma-separated numbers"):
        Table(kind="table", file="text.csv", column="v").bind(tmp_path).spline


def test_table_rereads_a_changed_file(tmp_path):
    tab = _write_table(tmp_path, [0, 1, 2, 3], [0, 0, 0, 0])
    assert tab.spline(1.5) == pytest.approx(0.0)
    _write_table(tmp_path, [0, 1, 2, 3, 4], [1, 1, 1, 1, 1])
    assert tab.spline(1.5) == pytest.approx(1.0)


def test_table_in_signal_with_analytic_profiles(smooth_table):
    knots, tab = smooth_table
    sig = Signal([Hold(value=3.0), tab], 0.0, 3.0)
    t = np.array([0.0, 1.234, 3.0])
    out = sig.evaluate(t, 1)
    np.testing.assert_allclose(out[:, 0], 0.0)
    np.testing.assert_allclose(out[:, 1], CubicSpline(knots, np.sin(2 * knots))(t, 1), rtol=1e-12)


# -------------------------------------------------------------------- property-based tests

_val = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)
_t0 = st.floats(min_value=-10.0, max_value=10.0)
_dur = st.floats(min_value=1e-2, max_value=10.0)


@settings(max_examples=40, deadline=None)
@given(start=_val, end=_val, t0=_t0, dur=_dur)
def test_linear_and_smoothstep_start_end(start, end, t0, dur):
    t1 = t0 + dur
    for p in (Linear(kind="linear", start=start, end=end), Smoothstep(kind="smoothstep", start=start, end=end)):
        assert p.start_value(t0, t1) == pytest.approx(start, abs=1e-9 * (1 + abs(start) + abs(end)))
        assert p.end_value(t0, t1) == pytest.approx(end, abs=1e-9 * (1 + abs(start) + abs(end)))
    # the septic step has zero rate at both ends whatever the numbers
    sig = Signal([Smoothstep(kind="smoothstep", start=start, end=end)], t0, t1)
    for k in (1, 2, 3):
        np.testing.assert_allclose(sig.evaluate([t0, t1], k), 0.0, atol=1e-7 * (1 + abs(end - start)) / dur**k)


@settings(max_examples=40, deadline=None)
@given(
    base=st.floats(min_value=0.1, max_value=500.0),
    sign=st.sampled_from([-1.0, 1.0]),
    ratio=st.floats(min_value=2.001, max_value=100.0),
    t0=_t0,
    dur=_dur,
)
def test_exponential_start_end(base, sign, ratio, t0, dur):
    b = sign * base
    p = Exponential(kind="exponential", base=b, end=b * ratio)
    assert p.start_value(t0, t0 + dur) == pytest.approx(2 * b, rel=1e-12)
    assert p.end_value(t0, t0 + dur) == pytest.approx(b * ratio, rel=1e-9)


@settings(max_examples=40, deadline=None)
@given(offset=_val, amp=_val, period=st.floats(min_value=1e-2, max_value=10.0),
       phase=st.floats(min_value=-math.pi, max_value=math.pi), t0=_t0, dur=_dur)
def test_sine_start_value(offset, amp, period, phase, t0, dur):
    p = Sine(kind="sine", offset=offset, amplitude=amp, period=period, phase=phase)
    assert p.start_value(t0, t0 + dur) == pytest.approx(offset + amp * math.sin(phase), abs=1e-9 * (1 + abs(offset) + abs(amp)))
