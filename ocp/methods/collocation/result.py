"""From a collocation solution to physical trajectories, independent residuals and a Nominal.

Everything here is numeric: the polynomials are evaluated with the Lagrange basis
(:meth:`Transcription.sample`), the prescribed pose and forces with their signals, and Newton's
law of every node with the task's numeric residual (the model's ``residual`` Function), not
with the NLP's graph.
"""
from __future__ import annotations

import copy

import numpy as np

from ocp.core.maps import evaluate
from ocp.methods.collocation.problem import ElasticDAE
from ocp.methods.collocation.transcription import Transcription


class Trajectories:
    """Stacked Y, dY, ddY, twists and contact forces (internal order) at given times."""

    def __init__(self, dae: ElasticDAE, tr: Transcription, w: np.ndarray, t: np.ndarray,
                 interval: np.ndarray | None = None, tau: np.ndarray | None = None, close: bool = True):
        system, m, L = dae.system, dae.model, dae.L
        self.t = t = np.asarray(t, float)
        M = t.size
        if interval is None:
            P = [tr.sample(w, t, r) for r in range(3)]
        else:
            P = [tr.sample_at(w, interval, tau, r) for r in range(3)]
        task = dae.task
        self.phase = ph = task.phase_of(t) if interval is None else tr.phase_of[interval]
        Y, dY, ddY = (np.zeros((M, m.size)) for _ in range(3))
        o2 = L.order == 2
        yi = L.y_index
        Y[:, yi] = P[0][L.sY].T
        dY[:, yi] = P[1][L.sY].T
        ddY[:, yi] = P[2][L.sY].T
        dY[:, yi[o2]] = P[0][L.sV].T
        ddY[:, yi[o2]] = P[1][L.sV].T
        pres = m.slice(L.prescribed)
        Pref, Ps, dP = (np.zeros((M, m.n)) for _ in range(3))
        Fs = np.zeros((M, m.n * len(system.followers)))
        for tp in task.phases:
            i, sig = tp.index, tp.pose
            mask = ph == i
            if not np.any(mask):
                continue
            tm = t[mask]
            Y[mask, pres], dY[mask, pres], ddY[mask, pres] = (sig.evaluate(tm, r) for r in range(3))
            Ps[mask] = tp.reference
            Pref[mask] = Y[mask, pres] if tp.moving else tp.reference
            dP[mask] = dY[mask, pres] if tp.moving else 0.0
            if tp.source == "free":
                Fs[mask] = P[0][L.sF][:, mask].T
            elif tp.source == "coordinated":  # Stage-1 forces of the sampled end-of-gripping state (C block)
                Fs[mask] = dae.forces_on(i, tm, P[0][:, mask]).T
            else:
                (R0,) = evaluate(m.object_rotation, int(mask.sum()), Y[mask][:, m.slice(system.object)].T)
                Fs[mask] = task.prescribed_forces_on(i, tm, R0)
        self.Y, self.dY, self.ddY, self.Fs = Y, dY, ddY, Fs
        self.q, self.dq, self.ddq = (x.T for x in L.joint_motion(*P[:3]))  # joint polynomials (joint_space)
        self._dae, self._reference = dae, (Pref, Ps, dP)
        if close:  # (not when a caller replaces the rates first: :func:`ocp.methods.collocation.rates.output_trajectories`)
            self.close()

    def take(self, rows) -> "Trajectories":
        """The samples ``rows`` (an index or slice) of these trajectories."""
        out = copy.copy(self)
        for k in ("t", "phase", "Y", "dY", "ddY", "Fs", "q", "dq", "ddq", "nu", "dnu", "Fc", "R"):
            setattr(out, k, np.asarray(getattr(self, k))[rows])
        out._reference = tuple(a[rows] for a in self._reference)
        return out

    def close(self) -> None:
        """Twists, the leader's force and Newton's residual of every node from ``Y, dY, ddY, Fs``
        (again after a caller replaced some rates, :func:`ocp.methods.collocation.rates.output_trajectories`)."""
        dae = self._dae
        system, m, task = dae.system, dae.model, dae.task
        Y, dY, ddY, Fs = self.Y, self.dY, self.ddY, self.Fs
        M = Y.shape[0]
        self.nu = evaluate(m.twist, M, Y.T, dY.T)[0].T
        self.dnu = evaluate(m.twist_dot, M, Y.T, dY.T, ddY.T)[0].T
        forced = task.forced_on(self.phase)  # pinned followers' coordinates: their rows give their forces
        Fs = np.where(forced, 0.0, Fs)
        Fc = np.hstack([np.zeros((M, m.n)), Fs])
        R = task.residual_on(Y, self.nu, self.dnu, Fc, *self._reference)  # the leader's row: its force
        self.Fs = Fs = np.where(forced, R[:, m.n:m.n + Fs.shape[1]], Fs)
        self.Fc = np.hstack([R[:, m.slice(system.leader)], Fs])
        self.R = R - np.hstack([self.Fc - Fc, np.zeros((M, m.n))])  # Newton's law of every node
        # on a support the object's row is the support's force (ocp.results.support), not an equation
        on = np.isin(self.phase, [ph.index for ph in system.phases if ph.supported])
        self.R[np.ix_(on, np.arange(m.slice(system.object).start, m.slice(system.object).stop))] = 0.0


def residual_report(dae: ElasticDAE, tr: Transcription, traj: Trajectories, where: str,
                    label=None) -> tuple[dict, list[tuple[str, float]]]:
    """Max |Newton residual| per equation family (N or N·m) and the worst rows, named."""
    L = dae.L
    R = np.abs(traj.R[:, L.eq_rows])
    out, worst = {}, []
    for nm in L.eq_nodes:
        cols = [k for k, gi in enumerate(L.eq_rows) if L.coord_label(gi)[0] == nm]
        v = R[:, cols]
        out[f"{where}.{L.family(nm)}"] = float(np.nanmax(v)) if v.size else 0.0
    if R.size:
        flat = np.where(np.isnan(R), np.inf, R)
        for q in np.argsort(-flat.ravel())[:3]:
            s, c = np.unravel_index(q, R.shape)
            nm, coord = L.coord_label(L.eq_rows[c])
            at = label(s) if label else f"t={traj.t[s]:.6g}"
            worst.append((f"{L.family(nm)}[{at}, coord={coord}]", float(R[s, c])))
    return out, worst
