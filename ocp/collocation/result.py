"""From a collocation solution to physical trajectories, independent residuals and a Nominal.

Everything here is numeric: the polynomials are evaluated with the Lagrange basis
(:meth:`Transcription.sample`), the prescribed pose and forces with their signals, and Newton's
law of every node with the model's own ``inertial``/``elastic``/``damping`` Functions, not with
the NLP's graph.
"""
from __future__ import annotations

import numpy as np

from ..elastic import rotate_wrench
from .problem import ElasticDAE
from .transcription import Transcription


def _phase_of(spec, t: np.ndarray) -> np.ndarray:
    """Phase index per time; a boundary belongs to the phase that ends there."""
    ends = np.array([ph.t_end for ph in spec.phases])
    tol = 1e-9 * max(1.0, abs(spec.t_end))
    return np.minimum(np.searchsorted(ends, t - tol, side="left"), len(ends) - 1)


class Trajectories:
    """Stacked Y, dY, ddY, twists and contact forces (internal order) at given times."""

    def __init__(self, dae: ElasticDAE, tr: Transcription, w: np.ndarray, t: np.ndarray,
                 interval: np.ndarray | None = None, tau: np.ndarray | None = None):
        spec, m, L = dae.spec, dae.model, dae.L
        self.t = t = np.asarray(t, float)
        M = t.size
        if interval is None:
            P = [tr.sample(w, t, r) for r in range(3)]
        else:
            P = [tr.sample_at(w, interval, tau, r) for r in range(3)]
        self.phase = ph = _phase_of(spec, t) if interval is None else tr.phase_of[interval]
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
        Fs = np.zeros((M, m.n * len(spec.followers)))
        for i, sig in enumerate(dae.poses):
            mask = ph == i
            if not np.any(mask):
                continue
            tm = t[mask]
            Y[mask, pres], dY[mask, pres], ddY[mask, pres] = (sig.evaluate(tm, r) for r in range(3))
            ref, moving = dae.references[i]
            Ps[mask] = ref
            Pref[mask] = Y[mask, pres] if moving else ref
            dP[mask] = dY[mask, pres] if moving else 0.0
            if L.free[i]:
                Fs[mask] = P[0][L.sF][:, mask].T
            elif L.coordinated[i]:  # Stage-1 forces of the sampled end-of-gripping state (C block)
                Fs[mask] = np.asarray(dae.force_function(i).map(int(mask.sum()))(tm[None, :], P[0][:, mask])).T
            else:
                Fs[mask] = self._prescribed(dae, i, tm, Y[mask])
        self.Y, self.dY, self.ddY, self.Fs = Y, dY, ddY, Fs
        self.q, self.dq, self.ddq = (P[r][L.sQ].T for r in range(3))  # joint polynomials (joint_space)
        N = M
        self.nu = np.asarray(m.twist.map(N)(Y.T, dY.T)).T
        self.dnu = np.asarray(m.twist_dot.map(N)(Y.T, dY.T, ddY.T)).T
        R = np.asarray(m.inertial.map(N)(Y.T, self.nu.T, self.dnu.T) + m.elastic.map(N)(Y.T, Pref.T, Ps.T)).T - m.G
        if spec.damping:
            R = R + np.asarray(m.damping.map(N)(Y.T, self.nu.T, Pref.T, Ps.T, dP.T)).T
        lead = m.slice(spec.leader)
        self.Fc = np.hstack([R[:, lead], Fs])  # the leader's force from its own row
        self.R = R - np.hstack([self.Fc, np.zeros((M, m.n))])  # Newton's law of every node

    @staticmethod
    def _prescribed(dae, i, t, Y):
        spec, m = dae.spec, dae.model
        f = dae.forces[i]
        out = []
        R0 = m.object_rotation.map(len(t))(Y[:, m.slice(spec.object.name)].T)
        for nm in spec.followers:
            if nm not in f:
                out.append(np.zeros((len(t), m.n)))
                continue
            w = f[nm].signal.evaluate(t)
            if f[nm].frame == "object":
                pos = m.n if spec.space == "line" else (2 if spec.space == "planar" else 3)
                w = np.array([np.asarray(rotate_wrench(spec.space, np.asarray(R0[:, q * pos:(q + 1) * pos]), w[q])).ravel()
                              for q in range(len(t))])
            out.append(w)
        return np.hstack(out)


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
