"""The collocation's initial guess.

:func:`guess` (``guess: equilibrium``): the start equilibrium carried rigidly with the prescribed
node.  V = 0; prescribed forces as given (free ones held from the previous phase); q by the arms'
inverse kinematics of the guessed nodes, dq (optimal mode) its differences in time; C the
followers' guessed state at the end of the latest gripping phase (the current one while gripping).

:func:`from_nominal` (``guess: book``, the default of the optimal mode in joint space): another
nominal of the same system, the book's (with the load distribution's forces where the spec
distributes them), interpolated onto the collocation's times: the unknown nodes' poses Y, their
velocities V (the rates of the interpolated Y: V is the coordinates' rate, the nominal's dY a
twist), the free follower forces F, the joints q and q̇.  Those are feasible motions of the same
equations (Newton's law, the closure (258)), and the optimum of the optimal mode is near them (the
book's forces are prescribed or distributed by the QP, the optimizer moves them), so IPOPT starts
near the optimum instead of from a motionless system.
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


def from_nominal(dae, nominal, t: np.ndarray) -> np.ndarray:
    """Guessed polynomial values ``(n_p, len(t))`` at times ``t`` (s) from ``nominal`` (a
    :class:`~ocp.results.nominal.Nominal` of the same system with joint columns), each column by
    piecewise-linear interpolation in time; what the nominal lacks (the C block) as :func:`guess`."""
    t = np.asarray(t, dtype=float)
    L = dae.L
    labels = L.p_labels
    src = {}
    for k, lab in enumerate(labels):
        kind, rest = lab.split(".", 1)
        name = {"Y": "Y.", "F": "F.", "q": "q.", "dq": "dq."}.get(kind)
        if name is not None and name + rest in nominal.columns:
            src[k] = name + rest
    need = set(range(L.sY.stop)) | set(range(L.sF.start, L.sF.stop)) | set(range(L.sQ.start, L.sDQ.stop))
    need -= set(range(L.sV.start, L.sV.stop))
    missing = sorted(labels[k] for k in need if k not in src)
    if missing:
        raise ValueError(f"guess: the nominal has no column for {', '.join(missing[:4])}")
    tn = np.asarray(nominal.t, float)
    out = guess(dae, t) if L.n_c else np.zeros((L.n_p, t.size))
    for k, col in src.items():
        out[k] = np.interp(t, tn, np.asarray(nominal.columns[col], float))
    if L.n2:
        o2 = np.flatnonzero(L.order == 2)
        out[L.sV] = _rate(t, out[L.sY][o2])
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
