"""The NLP's first and second derivatives assembled interval by interval.

CasADi's own derivatives of the whole NLP differentiate the mapped interval function as one graph:
on the joint-space examples its forward derivative Function and its forward-over-adjoint Hessian are
many times the interval function, and they cost set-up time, memory and most of the solve
(benchmarks/RESULTS.md, "Real arms: interval derivatives against CasADi's derivatives of the whole
NLP"; the sizes: "Measurements behind the code's choices").  Here each phase's interval is
differentiated once, symbolically (SX, pruned):

- the Jacobian of its rows ``(gap, path)`` with respect to ``z = (X_k, U_k, X_k+1)``,
- the Hessian of its Lagrangian contribution ``λᵀ(gap, path) + σ·cost`` (upper triangle),
- the gradient of its cost,

each mapped over the phase's intervals; the blocks' nonzeros are scattered into the global
sparsity by index maps computed once in numpy (an entry two intervals share is summed), so the
set-up grows linearly with the number of intervals.  The initial and final rows (a few, at one
mesh point) are differentiated by CasADi directly.

The Functions have the signatures ``nlpsol`` takes as its ``grad_f``, ``jac_g`` and
``hess_lag`` options::

    grad_f(x, p) -> (f, grad_f_x)
    jac_g(x, p) -> (g, jac_g_x)
    hess_lag(x, p, lam_f, lam_g) -> triu_hess_gamma_x_x
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass
class _Scatter:
    """Triplets (one per block entry) → the nonzeros of one global sparsity."""

    sparsity: ca.Sparsity
    inverse: np.ndarray  # triplet -> its nonzero

    @classmethod
    def of(cls, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]) -> "_Scatter":
        key = cols.astype(np.int64) * shape[0] + rows.astype(np.int64)
        unique, inverse = np.unique(key, return_inverse=True)  # column-major = CasADi's nonzero order
        sp = ca.Sparsity.triplet(shape[0], shape[1], (unique % shape[0]).tolist(), (unique // shape[0]).tolist())
        return cls(sp, inverse)

    def matrix(self, values: ca.MX) -> ca.MX:
        """The global matrix from the triplets' values (a column, in triplet order)."""
        nnz = self.sparsity.nnz()
        if self.inverse.size == nnz:  # every entry once: a permutation
            order = np.empty(nnz, dtype=np.int64)
            order[self.inverse] = np.arange(nnz)
            nz = values[order.tolist()] if nnz else ca.MX(0, 1)
        else:
            S = ca.DM(ca.Sparsity.triplet(nnz, self.inverse.size, self.inverse.tolist(),
                                          list(range(self.inverse.size))), 1.0)
            nz = ca.mtimes(S, values)
        return ca.MX(self.sparsity, nz)


def _triplet(M) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of every nonzero of ``M``, in CasADi's nonzero order."""
    r, c = M.sparsity().get_triplet()
    return np.asarray(r, dtype=np.int64), np.asarray(c, dtype=np.int64)


class IntervalDerivatives:
    """``grad_f``, ``jac_g`` and ``hess_lag`` of a :class:`~.transcription.Transcription`."""

    def __init__(self, tr, rows: str = "all", hessian_rows: str | None = "all", parameters: bool = False):
        """``rows``/``hessian_rows``: 'all' constraint rows, or only the 'equality' rows (``lb == ub``) in
        the Jacobian / in the Lagrangian whose Hessian is taken (the others' multipliers are ignored);
        ``hessian_rows=None``: no Hessian and no cost gradient (``hess_lag`` and ``grad_f`` are None);
        ``parameters``: also ``jac_g_p(x, p) -> ∂g/∂p`` (the same rows, by the NLP's parameter vector)."""
        self.tr = tr
        V, C = tr.variables.blocks, tr.constraints.blocks
        nx, nc = tr.variables.size, tr.constraints.size
        x, lam_g, lam_f = tr.w, ca.MX.sym("lam_g", nc), ca.MX.sym("lam_f")  # x: the NLP's own symbol
        p = tr.par
        J_vals, J_rows, J_cols = [], [], []
        H_vals, H_rows, H_cols = [], [], []
        G_vals, G_rows = [], []
        P_vals, P_rows, P_cols = [], [], []
        for i, ph in enumerate(tr.problem.phases):
            ks = np.flatnonzero(tr.phase_of == i)
            if ks.size == 0:
                continue
            zidx = np.vstack([V["mesh"].index[:, ks], V["colloc"].index[:, ks], V["mesh"].index[:, ks + 1]])
            cidx = np.vstack([C["continuity"].index[:, ks], C[f"path@{ph.name}"].index[:, tr.local_k[ks]]])
            block = C[f"path@{ph.name}"]
            eq = np.r_[np.ones(tr.problem.n_p, bool), block.lb[:, 0] == block.ub[:, 0]]
            keep_j = eq if rows == "equality" else np.ones(eq.size, bool)
            keep_h = None if hessian_rows is None else eq if hessian_rows == "equality" else np.ones(eq.size, bool)
            F = tr.interval_function(ph)
            jac, (jr, jc), second = tr.functions.get(
                ("interval_derivatives", F, keep_j.tobytes(), None if keep_h is None else keep_h.tobytes()),
                lambda: self._interval(F, keep_j, keep_h))
            jr = np.flatnonzero(keep_j)[jr]  # local row among the kept -> among all of the interval's
            ni = ks.size
            Z = ca.reshape(x[zidx.ravel(order="F").tolist()], zidx.shape[0], ni)
            tk, h = ca.DM(tr.t_mesh[ks]).T, ca.DM(tr.h[ks]).T
            S, theta = tr.phase_parameters(i, p)
            J_vals.append(ca.vec(jac.map(ni, "serial")(tk, h, Z, S, theta)))
            J_rows.append(cidx[jr].ravel(order="F"))
            J_cols.append(zidx[jc].ravel(order="F"))
            if parameters:
                pjac, (pr, pc) = tr.functions.get(("interval_parameter_jacobian", F, keep_j.tobytes()),
                                                  lambda: self._parameter_block(F, keep_j))
                n_s = pjac.size1_in(3)
                pidx = np.vstack([tr.signal_slices[i].start + np.arange(n_s)[:, None] + n_s * tr.local_k[ks][None, :],
                                  np.repeat(np.arange(tr.n_theta)[:, None], ni, axis=1)])
                P_vals.append(ca.vec(pjac.map(ni, "serial")(tk, h, Z, S, theta)))
                P_rows.append(cidx[np.flatnonzero(keep_j)[pr]].ravel(order="F"))
                P_cols.append(pidx[pc].ravel(order="F"))
            if second is None:
                continue
            hess, grad, (hr, hc), gr = second
            lidx = cidx[keep_h]
            Lam = ca.reshape(lam_g[lidx.ravel(order="F").tolist()], lidx.shape[0], ni)
            H_vals.append(ca.vec(hess.map(ni, "serial")(tk, h, Z, S, theta, Lam, lam_f)))
            a, b = zidx[hr], zidx[hc]
            H_rows.append(np.minimum(a, b).ravel(order="F"))
            H_cols.append(np.maximum(a, b).ravel(order="F"))
            G_vals.append(ca.vec(grad.map(ni, "serial")(tk, h, Z, S, theta)))
            G_rows.append(zidx[gr].ravel(order="F"))
        self.rows = rows
        pb = tr.problem
        boundary = (("initial", None if pb.initial is None else tr.initial_rows, 0),
                    ("final", None if pb.final is None else (lambda X, P: pb.final(tr.t_mesh[-1], X)), tr.N))
        for name, rows_of, col in boundary:
            if rows_of is None or C[name].size == 0:
                continue
            self._boundary(rows_of, V["mesh"].index[:, col], C[name].index[:, 0], x, p, lam_g,
                           (J_vals, J_rows, J_cols), None if hessian_rows is None else (H_vals, H_rows, H_cols))

        def cat(parts, dtype=np.int64):
            return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype)

        self.jac_scatter = _Scatter.of(cat(J_rows), cat(J_cols), (nc, nx))
        self.hess_scatter = _Scatter.of(cat(H_rows), cat(H_cols), (nx, nx))
        self.grad_scatter = _Scatter.of(cat(G_rows), np.zeros(sum(r.size for r in G_rows), np.int64), (nx, 1))
        J = self.jac_scatter.matrix(ca.vertcat(*J_vals) if J_vals else ca.MX(0, 1))
        f, g = tr.f, tr.g
        self.jac_g = ca.Function("nlp_jac_g", [x, p], [g, J], ["x", "p"], ["g", "jac_g_x"])
        self.jac_g_p = None
        if parameters:
            rows_of = tr.initial_rows if tr.problem.initial is not None and C["initial"].size else None
            if rows_of is not None:
                self._boundary_p(rows_of, V["mesh"].index[:, 0], C["initial"].index[:, 0], x, p, (P_vals, P_rows, P_cols))
            self.par_scatter = _Scatter.of(cat(P_rows), cat(P_cols), (nc, p.numel()))
            Jp = self.par_scatter.matrix(ca.vertcat(*P_vals) if P_vals else ca.MX(0, 1))
            self.jac_g_p = ca.Function("nlp_jac_g_p", [x, p], [Jp], ["x", "p"], ["jac_g_p"])
        self.hess_lag = self.grad_f = None
        if hessian_rows is None:
            return
        H = self.hess_scatter.matrix(ca.vertcat(*H_vals) if H_vals else ca.MX(0, 1))
        grad_f = ca.densify(self.grad_scatter.matrix(ca.vertcat(*G_vals) if G_vals else ca.MX(0, 1)))
        self.hess_lag = ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [H],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
        self.grad_f = ca.Function("nlp_grad_f", [x, p], [f, grad_f], ["x", "p"], ["f", "grad_f_x"])

    @staticmethod
    def _interval(F: ca.Function, keep_j: np.ndarray, keep_h: np.ndarray | None):
        """Jacobian of the rows ``keep_j`` with its local pattern; unless ``keep_h`` is None also the Hessian
        of the cost and the rows ``keep_h`` (upper triangle, local order) and the cost gradient."""
        tk, h = ca.SX.sym("t_k"), ca.SX.sym("h")
        X, U, Xn, S, th = (ca.SX.sym(nm, F.size1_in(j)) for j, nm in ((2, "X"), (3, "U"), (4, "Xn"), (5, "S"), (6, "theta")))
        z = ca.vertcat(X, U, Xn)
        gap, path, cost = F(tk, h, X, U, Xn, S, th)
        c = ca.vertcat(gap, path)

        def nonzeros(M):
            return ca.vertcat(*M.nonzeros()) if M.nnz() else ca.SX(0, 1)

        Jz = ca.jacobian(c[np.flatnonzero(keep_j).tolist()], z)
        jac = ca.Function("interval_jac", [tk, h, z, S, th], [nonzeros(Jz)])
        if keep_h is None:
            return jac, _triplet(Jz), None
        ch = c[np.flatnonzero(keep_h).tolist()]
        lam, sigma = ca.SX.sym("lam", ch.numel()), ca.SX.sym("sigma")
        Hz = ca.tril(ca.hessian(sigma * cost + ca.dot(lam, ch), z)[0]).T  # upper triangle, local order
        gz = ca.jacobian(cost, z).T
        hess = ca.Function("interval_hess", [tk, h, z, S, th, lam, sigma], [nonzeros(Hz)])
        grad = ca.Function("interval_grad", [tk, h, z, S, th], [nonzeros(gz)])
        return jac, _triplet(Jz), (hess, grad, _triplet(Hz), _triplet(gz)[0])

    @staticmethod
    def _parameter_block(F: ca.Function, keep_j: np.ndarray):
        """Jacobian of the rows ``keep_j`` with respect to the interval's signals and theta, with its pattern."""
        tk, h = ca.SX.sym("t_k"), ca.SX.sym("h")
        X, U, Xn, S, th = (ca.SX.sym(nm, F.size1_in(j)) for j, nm in ((2, "X"), (3, "U"), (4, "Xn"), (5, "S"), (6, "theta")))
        gap, path, _ = F(tk, h, X, U, Xn, S, th)
        Jp = ca.jacobian(ca.vertcat(gap, path)[np.flatnonzero(keep_j).tolist()], ca.vertcat(S, th))
        nz = ca.vertcat(*Jp.nonzeros()) if Jp.nnz() else ca.SX(0, 1)
        return ca.Function("interval_jac_p", [tk, h, ca.vertcat(X, U, Xn), S, th], [nz]), _triplet(Jp)

    @staticmethod
    def _boundary_p(rows_of, xidx, cidx, x, p, parts):
        """∂(initial rows)/∂p at the first mesh point (few rows, by CasADi)."""
        Xs, Ps = ca.MX.sym("X", xidx.size), ca.MX.sym("p", p.numel())
        Je = ca.jacobian(rows_of(Xs, Ps), Ps)
        r, c = _triplet(Je)
        f = ca.Function("boundary_jac_p", [Xs, Ps], [Je.nz[:] if Je.nnz() else ca.MX(0, 1)])
        parts[0].append(ca.vec(f(x[xidx.tolist()], p)))
        parts[1].append(cidx[r])
        parts[2].append(c)

    @staticmethod
    def _boundary(rows_of, xidx, cidx, x, p, lam_g, J_parts, H_parts):
        """The initial or final rows ``rows_of(X, par)`` at one mesh point, differentiated by CasADi (few
        rows; SX where the rows allow it, a tenth of MX's set-up; the Hessian only when asked)."""
        try:
            Xs, Ps = ca.SX.sym("X", xidx.size), ca.SX.sym("p", p.numel())
            e = rows_of(Xs, Ps)
        except (NotImplementedError, RuntimeError, TypeError):
            Xs, Ps = ca.MX.sym("X", xidx.size), ca.MX.sym("p", p.numel())
            e = rows_of(Xs, Ps)
        Je = ca.jacobian(e, Xs)
        rJ, cJ = _triplet(Je)
        Jf = ca.Function("boundary_jac", [Xs, Ps], [Je.nz[:] if Je.nnz() else type(Xs)(0, 1)])
        Xg = x[xidx.tolist()]
        J_parts[0].append(ca.vec(Jf(Xg, p)))
        J_parts[1].append(cidx[rJ])
        J_parts[2].append(xidx[cJ])
        if H_parts is None:
            return
        lam = type(Xs).sym("lam", e.numel())
        He = ca.triu(ca.hessian(ca.dot(lam, e), Xs)[0])
        rH, cH = _triplet(He)
        Hf = ca.Function("boundary_hess", [Xs, Ps, lam], [He.nz[:] if He.nnz() else type(Xs)(0, 1)])
        H_parts[0].append(ca.vec(Hf(Xg, p, lam_g[cidx.tolist()])))
        a, b = xidx[rH], xidx[cH]
        H_parts[1].append(np.minimum(a, b))
        H_parts[2].append(np.maximum(a, b))

    def options(self, hessian: bool = True) -> dict:
        """``nlpsol`` options handing these derivatives over (the Hessian only when ``hessian``)."""
        opts = {"jac_g": self.jac_g}
        if self.grad_f is not None:
            opts["grad_f"] = self.grad_f
        if hessian and self.hess_lag is not None:
            opts["hess_lag"] = self.hess_lag
        return opts
