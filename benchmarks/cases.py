"""One benchmark case per call, run in a fresh process (``python benchmarks/cases.py JSON``).

A case is a dict ``{"kind": ..., "repeats": r, ...}``.  The child runs one uncounted warm-up
(plugins load, CasADi caches fill), then ``r`` timed repeats, and prints one JSON line: the
per-repeat measurements, the process's peak RSS (``ru_maxrss``: C++ allocations included, which
tracemalloc cannot see) and its RSS after the warm-up, so the growth a case causes is
``peak − baseline``.
"""
from __future__ import annotations

import json
import resource
import sys
import time
import traceback
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import reference as R  # noqa: E402
import specs as SP  # noqa: E402

OBJECTIVE = {"coordination": 1e6, "force_rate": 1e-2}  # the optimal-mode weights of the planar tests


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _spec(c):
    if "generated" in c:
        kind, m = c["generated"]
        return SP.generated(kind, m, c["N"] if c.get("on_mesh") else None)
    if c.get("table"):  # the same motion through table profiles
        return SP.tabled(c["spec"])
    if c.get("on_mesh"):  # output grid = the mesh (dt = T/N)
        return SP.on_mesh(c["spec"], c["N"])
    return SP.load(c["spec"])


def _accuracy(nom, c, N=None) -> dict:
    """Errors against the reference (book example only): on the output grid and at mesh points."""
    if c.get("reference") is None:
        return {}
    damping = c["reference"] == "damped"
    y1, y3, f1 = nom["Y.arm1.z"], nom["Y.arm2.z"], nom["F.arm1.z"]
    out = {f"err_{k}": v for k, v in R.errors(nom.t, y1, y3, f1, damping).items()}
    if N:
        step = (nom.t[-1] - nom.t[0]) / N / (nom.t[1] - nom.t[0])
        if abs(step - round(step)) < 1e-9:
            k = np.arange(0, nom.t.size, int(round(step)))
            e = R.errors(nom.t[k], y1[k], y3[k], f1[k], damping)
            out["err_pos_mesh"] = e["pos"]
    return out


def book(c, spec):
    from ocp.methods.book import solve_book
    from ocp.model.task import Task
    from ocp.pipeline import system_of

    tic = time.perf_counter()
    nom = solve_book(Task(system_of(spec)))
    return {"total": time.perf_counter() - tic, **_accuracy(nom, c), "status": nom.meta.status.value}


def _task_and_options(spec, **overrides):
    """The collocation's input: the spec's task (its system built once) and its options with ``overrides``."""
    from ocp.model.task import Task
    from ocp.pipeline import system_of
    from ocp.spec import with_collocation

    return Task(system_of(spec)), with_collocation(spec, **overrides).collocation if overrides else spec.collocation


def collocation(c, spec, N=None):
    from ocp.methods.collocation import solve_collocation
    from ocp.errors import SolveError

    N = N or c["N"]
    kw = {"intervals": N, "solver": c.get("solver", "ipopt"), **c.get("options", {})}
    if c.get("optimal"):
        kw.update(mode="optimal", objective=OBJECTIVE)
    tic = time.perf_counter()
    try:
        nom = solve_collocation(*_task_and_options(spec, **kw))
        status, extra = nom.meta.status.value, {}
    except SolveError as err:
        nom, status, extra = err.partial, err.status.value, {"message": str(err)[:300]}
    total = time.perf_counter() - tic
    t = dict(nom.meta.timings) if nom is not None else {}
    out = {"total": total, "build": t.get("build"), "setup": t.get("solver_setup"), "solve": t.get("solve"),
           "residuals": t.get("residuals"), "status": status, "iterations": nom.meta.iterations if nom else None, **extra}
    if nom is not None:
        out.update(_accuracy(nom, c, N))
        out["nlp_violation"] = nom.meta.residuals.get("nlp.max_violation")
        if c.get("compare_book"):
            from ocp.methods.book import solve_book
            from ocp.model.task import Task
            from ocp.pipeline import system_of

            ref = solve_book(Task(system_of(spec)))
            out["diff_book"] = float(max(np.max(np.abs(ref[k] - nom[k])) for k in ref.names() if k.startswith("Y.")))
        if c.get("keep"):
            out["sample"] = {k: nom[k][:: max(1, nom.t.size // 400)].tolist() for k in c["keep"]}
        if c.get("keep_prefix"):  # every column with these prefixes, on the whole output grid
            out["columns"] = {k: nom[k].tolist() for p in c["keep_prefix"] for k in nom.names(p)}
    return out


def rockit(c, spec, N=None):
    import rockit_book

    return rockit_book.solve(N or c["N"], expand=c.get("expand", True))


def floor(c, spec, N=None):
    """One sparse LU of our transcription's constraint Jacobian, plus the back-substitution."""
    import casadi as ca
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu

    from ocp.methods.collocation.method import mesh_intervals
    from ocp.methods.collocation.problem import ElasticDAE
    from ocp.methods.collocation.transcription import Transcription

    N = N or c["N"]
    tic = time.perf_counter()
    task, opts = _task_and_options(spec, intervals=N)
    tr = Transcription(ElasticDAE(task, opts).problem(mesh_intervals(task.system, opts)), opts.scheme, opts.degree)
    t_build = time.perf_counter() - tic
    tic = time.perf_counter()
    F = tr.fn("jac_g", tr.g, ca.jacobian(tr.g, tr.w))
    t_jacfun = time.perf_counter() - tic
    x0 = tr.variables.init
    tic = time.perf_counter()
    g, J = F(x0)
    sp = J.sparsity()
    A = csc_matrix((np.asarray(J.nonzeros()), np.asarray(sp.row()), np.asarray(sp.colind())), shape=sp.shape)
    g = np.asarray(g).ravel()
    t_eval = time.perf_counter() - tic
    tic = time.perf_counter()
    lu = splu(A)
    t_lu = time.perf_counter() - tic
    tic = time.perf_counter()
    x = x0 + lu.solve(-g)
    t_sub = time.perf_counter() - tic
    res = float(np.abs(np.asarray(F(x)[0]).ravel()).max())
    return {"lu": t_lu, "backsub": t_sub, "lu_backsub": t_lu + t_sub, "jac_eval": t_eval, "jac_function": t_jacfun,
            "transcription": t_build, "n": int(A.shape[0]), "nnz": int(A.nnz),
            "fill": float((lu.L.nnz + lu.U.nnz) / A.nnz), "residual_after_step": res, "status": "solved"}


def interval_floor(c, spec, N=None):
    """The floor of a Newton solve with the interval derivatives: one residual + Jacobian evaluation
    and one sparse LU with its back-substitution (times the solve's iteration count in the report)."""
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu

    from ocp.methods.collocation.derivatives import IntervalDerivatives
    from ocp.methods.collocation.method import _output_taus, mesh_intervals
    from ocp.methods.collocation.problem import ElasticDAE
    from ocp.methods.collocation.transcription import Transcription

    N = N or c["N"]
    task, opts = _task_and_options(spec, intervals=N, **c.get("options", {}))
    iv = mesh_intervals(task.system, opts)
    tr = Transcription(ElasticDAE(task, opts).problem(iv), opts.scheme, opts.degree,
                       _output_taus(task.system, iv, opts))
    F = IntervalDerivatives(tr, rows="equality", hessian_rows=None).jac_g
    eq = np.flatnonzero(tr.constraints.lb == tr.constraints.ub)
    x0 = tr.variables.init
    F(x0, [])  # first call: memory pools
    tic = time.perf_counter()
    g, J = F(x0, [])
    sp = J.sparsity()
    A = csc_matrix((np.asarray(J.nonzeros()), np.asarray(sp.row()), np.asarray(sp.colind())), shape=sp.shape)[eq]
    t_eval = time.perf_counter() - tic
    tic = time.perf_counter()
    splu(A.tocsc()).solve(-np.asarray(g).ravel()[eq])
    t_lu = time.perf_counter() - tic
    return {"eval": t_eval, "lu_backsub": t_lu, "step": t_eval + t_lu, "n": int(A.shape[0]), "nnz": int(A.nnz),
            "status": "solved"}


KINDS = {"book": book, "collocation": collocation, "rockit": rockit, "floor": floor, "interval_floor": interval_floor}


def main(case: dict) -> dict:
    fn = KINDS[case["kind"]]
    spec = _spec(case) if case["kind"] != "rockit" else None
    if case.get("warmup", True):
        if case["kind"] == "book":
            fn(case, spec)
        else:
            fn({**case, "keep": None, "keep_prefix": None, "compare_book": False}, spec, N=case.get("warmup_N", 40))
    base = _rss_mb()
    runs = [fn(case, spec) for _ in range(case.get("repeats", 1))]
    return {"case": case, "runs": runs, "rss_base_mb": base, "rss_peak_mb": _peak_mb()}


if __name__ == "__main__":
    case = json.loads(sys.argv[1])
    try:
        out = main(case)
    except Exception as err:  # noqa: BLE001 (reported in the results, never hidden)
        root = str(Path(__file__).resolve().parents[1]) + "/"  # committed results name no machine's folders
        out = {"case": case, "error": f"{type(err).__name__}: {err}"[:500],
               "trace": traceback.format_exc()[-1500:].replace(root, "")}
    print("RESULT " + json.dumps(out, default=float))
