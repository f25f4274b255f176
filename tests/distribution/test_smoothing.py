"""The whole-horizon QP's time basis (ocp.distribution.smoothing): quintic B-splines of the deviation
from the squeeze, and the end conditions at rest, checked by finite differences on a fine grid and
against the closed form of the clamped quintic B-spline's end behaviour (the j-th last B-spline
vanishes to order j at the end)."""
from __future__ import annotations

import numpy as np
import pytest

from ocp.distribution.schedule import Samples
from ocp.distribution.smoothing import MIN_STEPS, at_rest, smoothing_time, time_basis


def _deviation(basis, c, N, nx):
    return (basis.K @ c).reshape(N, nx)


def _derivatives(e, h, at):
    """(value, first, second derivative) at sample ``at`` (0 or -1) by one-sided differences."""
    s = 1 if at == 0 else -1
    k = [at, at + s, at + 2 * s, at + 3 * s]
    v = e[k[0]]
    d1 = s * (-11 * e[k[0]] + 18 * e[k[1]] - 9 * e[k[2]] + 2 * e[k[3]]) / (6 * h)
    d2 = (2 * e[k[0]] - 5 * e[k[1]] + 4 * e[k[2]] - e[k[3]]) / h**2
    return v, d1, d2


def test_the_knot_spacing_is_a_thirtieth_of_the_phase_or_four_steps():
    assert smoothing_time(3.0, 0.004) == pytest.approx(0.1)
    assert smoothing_time(3.0, 0.05) == pytest.approx(MIN_STEPS * 0.05)


@pytest.mark.parametrize("rest", [(False, False), (True, True)])
def test_without_unknowns_the_forces_are_the_free_optimum_and_the_basis_is_smooth(rest):
    t = np.linspace(1.0, 4.0, 3001)  # h = 1 ms
    N, nx = t.size, 2
    free = np.column_stack([np.sin(t), np.cos(2 * t)])
    basis = time_basis(t, free, rest)
    np.testing.assert_array_equal(basis.forces(np.zeros(basis.K.shape[1])), free.ravel())
    M = 30 + 5 - (3 if rest[0] else 0) - (2 if rest[1] else 0)   # 30 pieces of a quintic, less the held ones
    assert basis.K.shape == (N * nx, M * nx)
    e = _deviation(basis, np.random.default_rng(1).normal(size=basis.K.shape[1]), N, nx)
    # C⁴: the fourth derivative (by differences) changes by at most a few % of its largest from one
    # sample to the next (a jump of the third derivative, as a cubic spline's, would be a spike of
    # order 1 there)
    d4 = np.diff(e, 4, axis=0) / (t[1] - t[0]) ** 4
    assert np.abs(np.diff(d4, axis=0)).max() < 0.05 * np.abs(d4).max() and np.abs(e).max() > 0.1


def test_at_rest_the_deviation_leaves_the_start_to_second_order_and_stops_at_the_end():
    """Start: value, rate and curvature of the deviation zero (the coordinated forces continue);
    end: rate and curvature zero while the value is free (the forces stationary).  One-sided
    differences exact to cubics on a 0.1 ms step: errors h³ e⁗ and h² e⁗ of the quartic term."""
    t = np.linspace(1.0, 4.0, 30001)
    h, N, nx = t[1] - t[0], t.size, 3
    basis = time_basis(t, np.zeros((N, nx)), (True, True))
    e = _deviation(basis, np.random.default_rng(2).normal(size=basis.K.shape[1]), N, nx)
    scale = np.abs(e).max()
    v, d1, d2 = _derivatives(e, h, 0)
    assert np.abs(v).max() < 1e-14 * scale and np.abs(d1).max() < 1e-5 * scale and np.abs(d2).max() < 1e-2 * scale
    v, d1, d2 = _derivatives(e, h, -1)
    assert np.abs(v).max() > 1e-2 * scale
    assert np.abs(d1).max() < 1e-5 * scale and np.abs(d2).max() < 1e-2 * scale
    # without the end conditions the same coefficients move at both ends
    free = time_basis(t, np.zeros((N, nx)), (False, False))
    e = _deviation(free, np.random.default_rng(2).normal(size=free.K.shape[1]), N, nx)
    assert np.abs(_derivatives(e, h, 0)[1]).max() > 1.0 and np.abs(_derivatives(e, h, -1)[1]).max() > 1.0


def test_the_schedule_spline_is_clamped_where_the_forces_are_held():
    t = np.linspace(0.0, 1.0, 21)
    v = t**2
    clamped = Samples.through("F.a.x", t, v, (False, True)).spline
    assert clamped(1.0, 1) == pytest.approx(0.0, abs=1e-12)
    assert Samples.through("F.a.x", t, v).spline(1.0, 1) == pytest.approx(2.0, rel=1e-9)  # not-a-knot: exact


def test_rest_is_read_off_the_object_motion():
    s = np.linspace(0.0, 1.0, 101)
    dY = np.column_stack([30 * s**2 * (1 - s) ** 2, np.zeros_like(s)])  # the quintic smoothstep's rate
    ddY = np.column_stack([60 * s * (1 - s) * (1 - 2 * s), np.zeros_like(s)])
    assert at_rest(dY, ddY) == (True, True)
    assert at_rest(dY[:60], ddY[:60]) == (True, False)
    assert at_rest(dY[1:], ddY[1:]) == (False, True)
