"""The collocation's initial guess: the start equilibrium carried rigidly with the prescribed node.

V = 0; prescribed forces as given (free ones held from the previous phase); q by the arms'
inverse kinematics of the guessed nodes, dq (optimal mode) its differences in time; C the followers' guessed state at the end of the
latest gripping phase (the current one while gripping).
"""
from __future__ import annotations

import casadi as ca
import numpy as np


def guess(dae, t: np.ndarray) -> np.ndarray:
    """Guessed polynomial values ``(n_p, len(t))`` at times ``t`` (s)."""
    t = np.asarray(t, dtype=float)
    L, task = dae.L, dae.task
    out = _nodes(dae, t)
    ph_of = _phase_index(dae, t)
    if L.n_q:
        Yall = _stacked(dae, t, out, ph_of)
        out[L.sQ] = L.joints.guess({nm: Yall[:, dae.model.slice(nm)] for nm in dae.system.contacts})
        if L.n_dq:
            out[L.sDQ] = _rate(t, out[L.sQ])
    if L.n_c:
        tc = t.copy()
        for ph in task.phases:
            if ph.kind == "motion":
                before = [q for q in task.phases[:ph.index] if q.kind == "gripping"]
                tc[ph_of == ph.index] = before[-1].pose.t1 if before else dae.system.t_start
        base = _nodes(dae, tc)
        ph_c = _phase_index(dae, tc)
        Yc = _stacked(dae, tc, base, ph_c)
        ny = dae.model.size  # every node's pose, then the followers' forces
        out[L.sC.start:L.sC.start + ny] = Yc.T
        for i in np.unique(ph_c):
            m = ph_c == i
            out[L.sC.start + ny:L.sC.stop, m] = dae.forces_on(int(i), tc[m], base[:, m])
    return out


def _rate(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """d x / d t (x: (n, len(t))) by differences over the distinct times, any order of ``t``."""
    tu, first, inv = np.unique(t, return_index=True, return_inverse=True)
    if tu.size < 2:
        return np.zeros_like(x)
    return np.gradient(x[:, first], tu, axis=1)[:, inv.ravel()]


def _phase_index(dae, t: np.ndarray) -> np.ndarray:
    return dae.task.phase_of(t)


def _stacked(dae, t: np.ndarray, p: np.ndarray, ph_of: np.ndarray) -> np.ndarray:
    """Stacked node poses (M, size) from p (n_p, M) and the prescribed pose."""
    L = dae.L
    Y = np.zeros((len(t), dae.model.size))
    Y[:, L.y_index] = p[L.sY].T
    pres = dae.model.slice(L.prescribed)
    for i in np.unique(ph_of):
        m = ph_of == i
        Y[m, pres] = dae.task.phases[int(i)].pose.evaluate(t[m])
    return Y


def _nodes(dae, t: np.ndarray) -> np.ndarray:
    L, task, n = dae.L, dae.task, dae.model.n
    g0 = np.zeros(L.n_p)
    g0[L.sY] = dae.model.Yu[L.y_index]
    if L.n_f and not L.free[0]:
        g0[L.sF] = dae.prescribed_numeric(0, dae.system.t_start, g0)
    Y0 = dae.solve_statics(0, dae.system.t_start, g0)
    Yp0 = task.phases[0].pose.evaluate([dae.system.t_start])[0]
    out = np.zeros((L.n_p, len(t)))
    a, b, c = ca.SX.sym("a", n), ca.SX.sym("b", n), ca.SX.sym("c", L.n_u)
    moved = ca.vertcat(*[dae.system.space.transport(c[j * n:(j + 1) * n], b, a) for j in range(len(L.unknown))])
    tr = ca.Function("transport", [a, b, c], [moved])
    ph_of = _phase_index(dae, t)
    for ph in task.phases:
        i = ph.index
        m = ph_of == i
        if not np.any(m):
            continue
        Yp = ph.pose.evaluate(t[m])
        out[L.sY, m] = np.asarray(tr.map(int(m.sum()))(Yp.T, Yp0, Y0))
        if L.n_f:
            if not L.free[i]:
                for q in np.flatnonzero(m):
                    out[L.sF, q] = dae.prescribed_numeric(i, t[q], out[:, q].copy())
            elif i > 0:
                out[L.sF, m] = out[L.sF, np.flatnonzero(ph_of == i - 1)[-1]][:, None] if np.any(ph_of == i - 1) else 0.0
    return out
