"""Drake-style check of the transcription: its constraint rows at an arbitrary (random) point
against the collocation defects and Newton's law written out here in numpy.

Nothing here shares code with the transcription: the collocation points are the closed-form
Radau IIA / Gauss–Legendre nodes, the interpolating polynomial is a Vandermonde solve, the
stage-wise order of the variables and rows is the one the transcription documents, and the
Newton law of the book's line example is written by hand.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from closed_forms import CK, CP, DK, DP, G, M, MODELS, S1, S3, book_follower_force, book_object, septic
from collocation_setup import options_of, task_of
from conftest import book_leader_data, shipped_spec

from ocp.methods.collocation.method import mesh_intervals
from ocp.methods.collocation.problem import ElasticDAE
from ocp.methods.collocation.transcription import Transcription
from ocp.spec import parse

NODES = {  # collocation points on (0, 1], degree 3
    "radau": np.array([(4 - np.sqrt(6)) / 10, (4 + np.sqrt(6)) / 10, 1.0]),
    "legendre": np.array([0.5 - np.sqrt(15) / 10, 0.5, 0.5 + np.sqrt(15) / 10]),
}


def _transcribe(spec, scheme, intervals):
    opts = options_of(spec, scheme=scheme, degree=3, intervals=intervals)
    dae = ElasticDAE(task_of(spec), opts)
    tr = Transcription(dae.problem(mesh_intervals(dae.system, opts)), scheme, 3)
    return dae, tr


def _mesh(spec, intervals):
    """Mesh times: every phase split evenly, in proportion to its duration."""
    T = spec.t_end - spec.t_start
    t, t0 = [spec.t_start], spec.t_start
    for ph in spec.phases:
        k = max(1, int(round(intervals * (ph.t_end - t0) / T)))
        t += list(np.linspace(t0, ph.t_end, k + 1)[1:])
        t0 = ph.t_end
    return np.asarray(t)


def _polynomial_rates(Xk, Uk, h, tau):
    """p, dp, ddp at the collocation points of one interval from its nodal values (numpy)."""
    s = np.r_[0.0, tau]
    V = np.vander(s, increasing=True)  # p(τ) = Σ c_i τ^i through (0, X), (τ_j, U_j)
    c = np.linalg.solve(V, np.vstack([Xk, Uk]))  # (d+1, n_p)
    out = []
    for r in range(3):
        cr = c.copy()
        for _ in range(r):
            cr = np.array([i * cr[i] for i in range(1, cr.shape[0])])
        out.append(np.vander(tau, cr.shape[0], increasing=True) @ cr / h**r)
    end = np.vander([1.0], c.shape[0], increasing=True) @ c
    return out, end[0]


def _defects(spec, scheme, intervals, w, n_p, newton, initial):
    """The constraint vector, recomputed: per interval the continuity gap, (at k = 0 the start
    equilibrium), the d collocation points' rows; stage-wise as the transcription documents."""
    tau, d = NODES[scheme], 3
    t = _mesh(spec, intervals)
    N = t.size - 1
    stage = n_p * (1 + d)
    rows = []
    for k in range(N):
        Xk = w[k * stage:k * stage + n_p]
        Uk = w[k * stage + n_p:(k + 1) * stage].reshape(d, n_p)
        Xn = w[(k + 1) * stage:(k + 1) * stage + n_p]
        h = t[k + 1] - t[k]
        (p, dp, _), end = _polynomial_rates(Xk, Uk, h, tau)
        rows.append(Xn - end)
        if k == 0:
            rows.append(initial(t[0], Xk))
        for j in range(d):
            rows.append(newton(t[k] + h * tau[j], p[j], dp[j]))
    return np.concatenate(rows)


def _damped_object_rows(t, p, dp):
    """book_linear_damped: p = (Y1, Y3) (leader, follower; both first order), object prescribed."""
    Y0, dY0, ddY0 = (a[0] for a in book_object(np.array([t])))
    F2 = book_follower_force(np.array([t]))[0]
    Y1, Y3 = p
    dY1, dY3 = dp
    d1, d3 = Y1 - Y0 + S1, Y3 - Y0 - S3
    follower = CK * d3 + DK * (dY3 - dY0) - F2
    obj = M * ddY0 - CP * d1 - CK * d3 - DP * (dY1 - dY0) - DK * (dY3 - dY0) + M * G
    return np.array([follower, obj])


def _damped_object_initial(t, p):
    return _damped_object_rows(t, p, np.zeros(2))


def _leader_rows(t, p, dp):
    """Leader held at 0.15 m: p = (Y3, Y0, V0): follower algebraic, the object second order."""
    F2 = -20.0 - 80.0 * septic(t)
    Y3, Y0, V0 = p
    d1, d3 = 0.15 - Y0 + S1, Y3 - Y0 - S3
    follower = CK * d3 - F2
    obj = M * dp[2] - CP * d1 - CK * d3 + M * G
    return np.array([follower, obj, dp[1] - V0])


def _leader_initial(t, p):
    F2 = -20.0 - 80.0 * septic(t)
    Y3, Y0, V0 = p
    d1, d3 = 0.15 - Y0 + S1, Y3 - Y0 - S3
    return np.array([CK * d3 - F2, -CP * d1 - CK * d3 + M * G, V0])


CASES = {
    "damped-object-conditions": (lambda: shipped_spec("book_linear_damped"), 2, 8, _damped_object_rows,
                                 _damped_object_initial),
    "leader-conditions": (lambda: parse(book_leader_data(), MODELS), 3, 5, _leader_rows, _leader_initial),
}


@pytest.mark.parametrize("scheme", ["radau", "legendre"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_constraint_rows_at_a_random_point_are_the_defects(case, scheme):
    make, n_p, intervals, newton, initial = CASES[case]
    spec = make()
    dae, tr = _transcribe(spec, scheme, intervals)
    assert dae.L.n_p == n_p and tr.variables.size == n_p * (1 + 3) * intervals + n_p
    rng = np.random.default_rng(7)
    w = rng.normal(0.2, 0.05, tr.variables.size)  # an arbitrary point, far from any solution
    g = np.asarray(tr.fn("g", tr.g)(w)).ravel()
    ref = _defects(spec, scheme, intervals, w, n_p, newton, initial)
    assert g.shape == ref.shape
    scale = np.maximum(np.abs(ref), 1.0)
    assert np.max(np.abs(g - ref) / scale) < 1e-9, np.argmax(np.abs(g - ref) / scale)
    assert np.max(np.abs(ref)) > 1.0  # the point is no solution: the rows really carry defects
