"""The damped book example as a user would write it in rockit (the peer, docs/examples.md, 'Solver notes the defaults rest on').

Same OCP as ``ocp.methods.collocation`` builds from ``models/book_linear_damped.yaml`` in feasibility
mode: two states Y1, Y3 (first-order ODEs from the damped springs), the leader force from the
object's Newton row as an expression of t, one stage over [0, 4] s with N uniform intervals
(N divisible by 4, so T_ks = 1 s and T_d = 2 s are mesh points, as in our per-phase mesh),
Radau IIA degree 3, the static start as the initial condition (no ``set_initial``: rockit's
spends seconds per thousand intervals, and a linear problem needs no guess), IPOPT with our feasibility
options (tol, constr_viol_tol, exact Hessian, MUMPS permuting/scaling off).  The profiles are
written with ``if_else`` on t; a collocation point at a phase's end (τ = 1) belongs to that
phase, like ours.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

import reference as R

EPS = 1e-9  # a collocation point at t = T_ks or T_d (τ = 1) belongs to the phase that ends there


def _profiles(t):
    w = 2 * ca.pi / R.TY
    tau = (t - R.T_KS) / (R.T_D - R.T_KS)
    s1 = 140 * tau**3 - 420 * tau**4 + 420 * tau**5 - 140 * tau**6  # σ'(τ)
    s2 = 420 * tau**2 - 1680 * tau**3 + 2100 * tau**4 - 840 * tau**5  # σ''(τ)
    s0 = 35 * tau**4 - 84 * tau**5 + 70 * tau**6 - 20 * tau**7
    grip, lift = t <= R.T_KS + EPS, t <= R.T_D + EPS
    y2 = ca.if_else(grip, R.Y2S, ca.if_else(lift, R.Y2S + (R.Y2D - R.Y2S) * s0, R.Y2D + R.AY * ca.sin(w * (t - R.T_D))))
    dy2 = ca.if_else(grip, 0, ca.if_else(lift, (R.Y2D - R.Y2S) * s1 / (R.T_D - R.T_KS), R.AY * w * ca.cos(w * (t - R.T_D))))
    ddy2 = ca.if_else(grip, 0, ca.if_else(lift, (R.Y2D - R.Y2S) * s2 / (R.T_D - R.T_KS) ** 2,
                                          -R.AY * w**2 * ca.sin(w * (t - R.T_D))))
    f2 = ca.if_else(grip, R.F0 * (1 + ca.exp(R.CF * t)),
                    ca.if_else(lift, R.FS, R.FS + R.AF * ca.sin(2 * ca.pi * (t - R.T_D) / R.TF)))
    return y2, dy2, ddy2, f2


def ipopt_options(tol: float = 1e-8, expand: bool = True) -> dict:
    """Our feasibility-mode IPOPT options (``ocp.methods.collocation.solvers._ipopt``)."""
    return {"expand": expand, "ipopt.tol": tol, "ipopt.constr_viol_tol": tol, "ipopt.max_iter": 500,
            "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "record_time": True, "calc_lam_p": False,
            "ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0, "ipopt.hessian_approximation": "exact"}


def solve(N: int, tol: float = 1e-8, expand: bool = True) -> dict:
    """Build and solve; return timings (build = transcription + nlpsol set-up), status, errors."""
    from rockit import DirectCollocation, Ocp

    if N % 4:
        raise ValueError(f"N must be divisible by 4 (phase boundaries on the mesh), got {N}")
    tic = time.perf_counter()
    ocp = Ocp(t0=0.0, T=R.T_END)
    y1, y3 = ocp.state(), ocp.state()
    y2, dy2, ddy2, f2 = _profiles(ocp.t)
    f1 = R.M * (ddy2 + R.G) - f2  # the object's Newton row (243) gives the leader force
    ocp.set_der(y1, dy2 + (f1 - R.CP * (y1 - y2 + R.S1)) / R.DP)
    ocp.set_der(y3, dy2 + (f2 - R.CK * (y3 - y2 - R.S3)) / R.DK)
    start = R.undamped(np.array([0.0]))
    ocp.subject_to(ocp.at_t0(y1) == float(start["Y1"][0]))
    ocp.subject_to(ocp.at_t0(y3) == float(start["Y3"][0]))
    ocp.add_objective(0)
    ocp.method(DirectCollocation(N=N, degree=3, scheme="radau"))
    ocp.solver("ipopt", ipopt_options(tol, expand))
    ocp._transcribed  # noqa: B018 (rockit transcribes lazily; time it apart from the solve)
    t_transcribe = time.perf_counter() - tic
    tic = time.perf_counter()
    sol = ocp.pipeline()
    t_total = time.perf_counter() - tic
    st = sol.stats
    t_ipopt = float(st.get("t_wall_total", np.nan))
    t, v1 = sol.sample(y1, grid="control")
    _, v3 = sol.sample(y3, grid="control")
    ref = R.damped(np.asarray(t))
    err = float(max(np.abs(v1 - ref["Y1"]).max(), np.abs(v3 - ref["Y3"]).max()))
    return {"transcribe": t_transcribe, "setup": t_total - t_ipopt, "solve": t_ipopt,
            "build": t_transcribe + t_total - t_ipopt, "total": t_transcribe + t_total,
            "status": str(st.get("return_status")), "iterations": st.get("iter_count"), "err_pos": err,
            "n_x": int(ocp._method.opti.nx) if hasattr(ocp._method, "opti") else None}
