"""Environment capture and the Markdown report of a benchmark run (see run.py)."""
from __future__ import annotations

import importlib.metadata
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# targets of issue 4, item 5
T_ROCKIT, T_FLOOR, T_BOOK, T_LINEAR = 0.05, 3.0, 5.0, 2.2


# ---------------------------------------------------------------------- environment
def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _mem_gb() -> float:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                return int(line.split()[1]) / 1024**2
    except OSError:
        pass
    return float("nan")


def _git(*args, strip: bool = True) -> str:
    try:
        out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10).stdout
        return out.strip() if strip else out
    except (OSError, subprocess.SubprocessError):
        return ""


def _version(pkg: str) -> str:
    try:
        return importlib.metadata.version(pkg)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def _relative(path) -> str:
    """``path`` relative to the repository, ``.venv/…`` for the installed package: committed
    results name no folder of the machine they were made on."""
    root = Path(__file__).resolve().parents[1]
    path = Path(path).resolve()
    return path.relative_to(root).as_posix() if path.is_relative_to(root) else path.name


def environment() -> dict:
    import ocp

    dirty = [ln[3:] for ln in _git("status", "--porcelain", "--", "ocp", strip=False).splitlines() if ln.strip()]
    return {
        "cpu": _cpu(), "cores": os.cpu_count(), "memory_gb": round(_mem_gb(), 1),
        "os": f"{platform.system()} {platform.release()}", "python": platform.python_version(),
        "commit": _git("rev-parse", "--short", "HEAD"), "commit_date": _git("log", "-1", "--format=%cI"),
        "ocp_dirty": dirty, "ocp_path": _relative(list(ocp.__path__)[0]),
        "versions": {p: _version(p) for p in ("casadi", "numpy", "scipy", "rockit-meco", "pydantic", "ocp-nominals")},
        "load": os.getloadavg(),
    }


# ---------------------------------------------------------------------- helpers
def med(res: dict | None, key: str):
    if not res or "runs" not in res:
        return None
    v = [r.get(key) for r in res["runs"] if isinstance(r.get(key), (int, float))]
    return statistics.median(v) if v else None


def find(data, **kw) -> dict | None:
    for r in data["results"]:
        c = r["case"]
        if all(c.get(k) == v for k, v in kw.items()):
            return r
    return None


def first_run(res, key):
    return res["runs"][0].get(key) if res and res.get("runs") else None


def f_s(x) -> str:
    if x is None:
        return "–"
    return f"{x:.3g} s" if x < 100 else f"{x:.0f} s"


def f_e(x) -> str:
    return "–" if x is None else f"{x:.1e}"


def f_r(x) -> str:
    return "–" if x is None else (f"{x:.3f}" if x < 0.1 else f"{x:.2f}")


def f_mb(res, key="rss_peak_mb") -> str:
    return "–" if not res or key not in res else f"{res[key]:.0f}"


def d_mb(res) -> str:
    return "–" if not res or "rss_peak_mb" not in res else f"{res['rss_peak_mb'] - res['rss_base_mb']:.0f}"


def status(res) -> str:
    if res is None:
        return "not run"
    if "error" in res:
        return res["error"][:80]
    return ", ".join(sorted({str(r.get("status")) for r in res["runs"]}))


def n_rep(res) -> str:
    return str(len(res["runs"])) if res and "runs" in res else "0"


def verdict(ok) -> str:
    return "–" if ok is None else ("**met**" if ok else "**missed**")


def ours_total(res):
    """build + solver set-up + solve (what a caller waits for before the sampled output)."""
    b, s, v = med(res, "build"), med(res, "setup"), med(res, "solve")
    return None if None in (b, s, v) else b + s + v


# ---------------------------------------------------------------------- sections
# ---------------------------------------------------------------------- interval derivatives (issue 9)
T_INTERVAL_TIME, T_INTERVAL_RSS, T_INTERVAL_FLOOR = 0.2, 0.3, 2.0
T_TABLE = 1.5


def _iv(data, label, N, variant):
    return find(data, group="interval", label=label, N=N, variant=variant)


def _iv_labels_Ns(data):
    rs = [r["case"] for r in data["results"] if r["case"]["group"] == "interval"]
    return sorted({c["label"] for c in rs}), sorted({c["N"] for c in rs})


def _iv_floor(data, label, N):
    """iterations × (one g + J evaluation + one LU) + one last evaluation, for the default (Newton) run."""
    fl, d = _iv(data, label, N, "floor"), _iv(data, label, N, "default")
    step, ev, it = med(fl, "step"), med(fl, "eval"), first_run(d, "iterations")
    return None if None in (step, ev, it) else it * step + ev


def interval_targets(data) -> list[str]:
    labels, Ns = _iv_labels_Ns(data)
    if not labels:
        return ["| joint-space targets (interval derivatives) | not measured | – |", *table_targets(data)]
    L = []
    sp = "spatial_three_arm"
    new, old = _iv(data, sp, 60, "default"), _iv(data, sp, 60, "casadi")
    t_new, t_old = med(new, "total"), med(old, "total")
    if t_new and t_old:
        x = t_new / t_old
        L.append(f"| joint-space spatial, N = 60: total ≤ {T_INTERVAL_TIME}× the `derivatives: casadi` path (ipopt) | "
                 f"{x:.3f}× ({f_s(t_new)} vs {f_s(t_old)}) | {verdict(x <= T_INTERVAL_TIME)} |")
    if new and old and "rss_peak_mb" in new and "rss_peak_mb" in old:
        x = new["rss_peak_mb"] / old["rss_peak_mb"]
        L.append(f"| joint-space spatial, N = 60: peak RSS ≤ {T_INTERVAL_RSS}× | {x:.2f}× ({f_mb(new)} vs {f_mb(old)} MB) | "
                 f"{verdict(x <= T_INTERVAL_RSS)} |")
    fl = _iv_floor(data, sp, 60)
    if new and fl:
        x = (med(new, "setup") + med(new, "solve")) / fl
        L.append(f"| joint-space spatial, N = 60: set-up + solve ≤ {T_INTERVAL_FLOOR}× the floor (iterations × one g + J "
                 f"evaluation and one LU) | {x:.2f}× ({f_s(med(new, 'setup') + med(new, 'solve'))} vs {f_s(fl)}) | "
                 f"{verdict(x <= T_INTERVAL_FLOOR)} |")
    for label in labels:
        rs = [(N, med(_iv(data, label, N, "default"), "total")) for N in Ns]
        pairs = [(a, tb / ta) for (a, ta), (b, tb) in zip(rs, rs[1:]) if b == 2 * a and ta and tb]
        if pairs:
            L.append(f"| joint-space {label}: t(2N)/t(N) ≤ {T_LINEAR} (total, N = {Ns[0]} to {Ns[-1]}) | "
                     + ", ".join(f"{N}→{2 * N}: {x:.2f}" for N, x in pairs)
                     + f" | {verdict(all(x <= T_LINEAR for _, x in pairs))} |")
    return L + table_targets(data)


def table_targets(data) -> list[str]:
    L = []
    for ref in ("undamped", "damped"):
        a = find(data, group="table", variant="analytic", reference=ref)
        b = find(data, group="table", variant="table", reference=ref)
        if med(a, "total") and med(b, "total"):
            x = med(b, "total") / med(a, "total")
            L.append(f"| a table-profile spec ≤ {T_TABLE}× the same motion as analytic profiles (book example, {ref}, "
                     f"N = {a['case'].get('N')}) | {x:.2f}× ({f_s(med(b, 'total'))} vs {f_s(med(a, 'total'))}) | "
                     f"{verdict(x <= T_TABLE)} |")
        else:
            L.append(f"| a table-profile spec ≤ {T_TABLE}× the same motion as analytic profiles ({ref}) | not measured | – |")
    return L


def mumps(data) -> list[str]:
    rows = [r for r in data["results"] if r["case"].get("group") == "mumps"]
    if not rows:
        return []
    L = ["## MUMPS ordering: its default against AMD (`ipopt.mumps_pivot_order: 0`)\n",
         "ipopt on `spatial_three_arm` in joint space (feasibility, the output grid on the mesh), interval derivatives; "
         "*solve* = ipopt's own solve time (medians).  AMD would be made the default where it measures faster.\n",
         "| Hessian | ordering | N | solve (s) | total (s) | iterations | status |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        c = r["case"]
        hess, _, amd = c["variant"].partition(", ")
        L.append(f"| {hess} | {'AMD' if amd else 'default'} | {c['N']} | {f_s(med(r, 'solve'))} | {f_s(med(r, 'total'))} | "
                 f"{first_run(r, 'iterations') if 'runs' in r else '–'} | {status(r)} |")
    return L + [""]


def interval(data) -> list[str]:
    labels, Ns = _iv_labels_Ns(data)
    if not labels:
        return []
    L = ["## Real arms: interval derivatives against CasADi's derivatives of the whole NLP\n",
         "`joint_space: true`, feasibility mode, Radau IIA degree 3, tol 1e-8, the output grid on the mesh "
         "(dt = T/N, so the joint limits are path inequalities at the interval start and the collocation points). "
         "*spatial_three_arm* = `models/spatial_three_arm.yaml` (three UR5s); *planar 3R* = the planar example held "
         "by two 3R arms (`benchmarks/specs.py:planar_joint`).  *default* = `solver: auto` (Newton on the interval "
         "Jacobian, one sparse LU per step, the limits checked on the solution); *ipopt-interval* = ipopt with the "
         "interval Jacobian and exact Hessian; *casadi* = ipopt with `derivatives: casadi` (the former default path). "
         "The warm-up runs the same case (a coarser mesh would put more output samples, hence more limit rows, "
         "in each interval). *total* = "
         "`solve_collocation` end to end (build, set-up, solve, the solver's teardown, residual check, sampling); "
         "peak RSS per case in its own process.  *floor* = iterations × (one residual + Jacobian evaluation + one "
         "sparse LU and back-substitution) + one evaluation, measured in the same run.  Δq = max |q − q_casadi| (rad) "
         "on the output grid.\n",
         *([f"These rows come from a separate run of `benchmarks/run.py --only interval` on {iv['started']} "
            f"(git commit `{iv.get('commit') or '?'}`, {iv['elapsed_s'] / 60:.1f} min, load average at its end "
            f"{', '.join(f'{x:.2f}' for x in iv['load'])}); the rest of this file is the full run named at its top.\n"]
           if (iv := data.get("interval_run")) else []),
         "| example | N | path | r | build | set-up | solve | total | ÷ casadi | peak RSS (MB) | ÷ casadi | iterations | "
         "floor | (set-up + solve) ÷ floor | Δq vs casadi | status |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label in labels:
        for N in Ns:
            old = _iv(data, label, N, "casadi")
            fl = _iv_floor(data, label, N)
            for variant in ("default", "ipopt-interval", "casadi"):
                r = _iv(data, label, N, variant)
                if r is None:
                    continue
                if "runs" not in r:
                    L.append(f"| {label} | {N} | {variant} | 0 | {status(r)} | | | | | | | | | | | |")
                    continue
                tot, tot_old = med(r, "total"), med(old, "total")
                rss_x = r["rss_peak_mb"] / old["rss_peak_mb"] if old and "rss_peak_mb" in old else None
                sv = (med(r, "setup") or 0.0) + (med(r, "solve") or 0.0)
                it = first_run(r, "iterations")
                L.append(f"| {label} | {N} | {variant} | {n_rep(r)} | {f_s(med(r, 'build'))} | {f_s(med(r, 'setup'))} | "
                         f"{f_s(med(r, 'solve'))} | {f_s(tot)} | {f_r(tot / tot_old) if tot and tot_old else '–'} | "
                         f"{f_mb(r)} | {f_r(rss_x)} | {it if it is not None else '–'} | "
                         f"{f_s(fl) if variant == 'default' else ''} | "
                         f"{f_r(sv / fl) if variant == 'default' and fl else ''} | "
                         f"{'–' if r is old or old is None else f_e(_col_diff(old, r, 'q.'))} | {status(r)} |")
    return L + [""]


def markdown(data: dict) -> str:
    env = data["env"]
    L = []
    w = L.append
    w(f"# Benchmarks{' (quick smoke run)' if data['quick'] else ''}\n")
    w(f"Generated by `benchmarks/run.py{' --quick' if data['quick'] else ''}` (`make bench`) on {data['started']}, "
      f"{data['elapsed_s'] / 60:.1f} min in all.  Git commit `{env['commit']}` ({env['commit_date']})"
      + (f"; `ocp/` had uncommitted changes by other sessions in: {', '.join(env['ocp_dirty'])}" if env["ocp_dirty"] else "")
      + f".  `ocp` imported from `{env['ocp_path']}`.\n")
    w("## Machine and versions\n")
    w(f"- CPU: {env['cpu']}, {env['cores']} cores; memory {env['memory_gb']} GB; {env['os']}; Python {env['python']}")
    w(f"- load average at the end of the run: {', '.join(f'{x:.2f}' for x in env['load'])} (shared, noisy machine)")
    w("- " + ", ".join(f"{k} {v}" for k, v in env["versions"].items()) + "\n")
    w("## How it is measured\n")
    w("- Every case runs in a fresh Python process (`benchmarks/cases.py`): one uncounted warm-up at a small mesh "
      "(plugin loading, CasADi caches), then the repeats; tables give the **median** of the repeats (column *r*) and "
      "ratios of medians measured in this same run.")
    w("- Time is wall-clock (`time.perf_counter`).  Ours: *build* = elastic model + DAE + transcription (MX graph), "
      "*set-up* = `nlpsol`/`conic` construction, *solve* = the solver call, *total* = `ocp.methods.collocation.solve_collocation` end to "
      "end (adds the independent residual check and sampling on the output grid).  Book: `ocp.methods.book.solve_book` end to end.")
    w("- Memory is the process's **peak RSS** (`ru_maxrss`; tracemalloc would miss CasADi's C++ allocations), and "
      "Δ = peak − RSS after the warm-up (what the case itself adds).  It includes Python, NumPy, SciPy and CasADi "
      "(~100 MB).")
    w("- Accuracy: max |error| of Y.arm1.z and Y.arm2.z (m) and of F.arm1.z (N) against an independent reference "
      "(`benchmarks/reference.py`): closed forms without damping; with damping the two first-order ODEs of docs/examples.md "
      "('Book example') by scipy `solve_ivp` Radau, rtol 1e-12, atol 1e-14, phase by phase (its own error, estimated against rtol "
      "1e-13, is ~1e-13 m).  *grid* = on the 0.0005 s output grid; *mesh* = at the mesh points only.\n")
    L += targets(data)
    L += accuracy(data)
    L += rockit(data)
    L += floor(data)
    L += interval(data)
    L += mumps(data)
    L += joint_space(data)
    L += solvers(data)
    L += horizon(data)
    L += arms(data)
    L += distribution()
    L += mumps_order()
    L += sensitivity_section()
    L += mesh()
    L += failures(data)
    return "\n".join(L) + "\n"


def _at_book_accuracy(data, ref):
    book = find(data, group="accuracy", kind="book", reference=ref)
    e_book = med(book, "err_pos")
    cands = [r for r in data["results"] if r["case"].get("kind") == "collocation" and r["case"].get("solver") == "ipopt"
             and r["case"].get("reference") == ref and "runs" in r]
    best = {}
    for r in cands:
        N = r["case"]["N"]
        if N not in best or len(r["runs"]) > len(best[N]["runs"]):
            best[N] = r
    cands = [best[N] for N in sorted(best)]
    hit = next((r for r in cands if e_book is not None and med(r, "err_pos") is not None and med(r, "err_pos") <= e_book), None)
    return book, e_book, cands, hit


def targets(data) -> list[str]:
    L = ["## Targets (issue 4, item 5)\n", "| target | measured in this run | verdict |", "|---|---|---|"]
    # 1. rockit
    rows = []
    for N in sorted({r["case"]["N"] for r in data["results"] if r["case"]["kind"] == "rockit"}):
        rk = find(data, kind="rockit", N=N)
        ours = find(data, group="horizon", kind="collocation", solver="ipopt", N=N) or \
            find(data, kind="collocation", solver="ipopt", reference="damped", N=N)
        t_rk, t_us = med(rk, "total"), ours_total(ours)
        if t_rk and t_us:
            rows.append((N, t_us / t_rk, t_us, t_rk))
    if rows:
        txt = "; ".join(f"N = {N}: {x:.3f}× ({f_s(a)} vs {f_s(b)})" for N, x, a, b in rows)
        L.append(f"| ours ≤ {T_ROCKIT}× rockit's time, identical OCP (build + set-up + solve) | {txt} | "
                 f"{verdict(all(x <= T_ROCKIT for _, x, _, _ in rows))} |")
    else:
        L.append("| ours ≤ 0.05× rockit | not measured | – |")
    # 2. floor
    fl = find(data, kind="floor")
    N = fl["case"]["N"] if fl else None
    for solver in ("ipopt", "newton"):
        ours = find(data, group="horizon", kind="collocation", solver=solver, N=N)
        t_fl, t_us = med(fl, "lu_backsub"), ours_total(ours)
        if t_fl and t_us:
            L.append(f"| linear feasibility at N = {N} ({solver}): build + set-up + solve ≤ {T_FLOOR}× one sparse LU + "
                     f"back-substitution | {t_us / t_fl:.1f}× ({f_s(t_us)} vs {f_s(t_fl)}) | {verdict(t_us / t_fl <= T_FLOOR)} |")
    # 3. book accuracy
    for ref, name in (("damped", "book_linear_damped"), ("undamped", "book_linear")):
        book, e_book, cands, hit = _at_book_accuracy(data, ref)
        t_book = med(book, "total")
        if hit and t_book:
            x = med(hit, "total") / t_book
            L.append(f"| collocation at the book's accuracy ≤ {T_BOOK}× the book's time ({name}) | book {f_e(e_book)} m "
                     f"in {f_s(t_book)}; collocation N = {hit['case']['N']}: {f_e(med(hit, 'err_pos'))} m in "
                     f"{f_s(med(hit, 'total'))}: {x:.2f}× | {verdict(x <= T_BOOK)} |")
        elif t_book and cands:
            best = min(cands, key=lambda r: med(r, "err_pos") or 1.0)
            L.append(f"| collocation at the book's accuracy ≤ {T_BOOK}× the book's time ({name}) | book {f_e(e_book)} m in "
                     f"{f_s(t_book)}; no mesh reaches it: best N = {best['case']['N']}, {f_e(med(best, 'err_pos'))} m in "
                     f"{f_s(med(best, 'total'))} | **missed** (accuracy) |")
    # 4. real arms: the interval derivatives (issue 9); fatrop has no speed target (its set-up is O(N²))
    L += interval_targets(data)
    # 5. linear growth
    for solver in ("ipopt", "newton", "fatrop", "proxqp"):
        rs = sorted([r for r in data["results"] if r["case"]["group"] == "horizon" and r["case"].get("solver") == solver
                     and "runs" in r], key=lambda r: r["case"]["N"])
        pairs = [(a["case"]["N"], ours_total(b) / ours_total(a)) for a, b in zip(rs, rs[1:])
                 if b["case"]["N"] == 2 * a["case"]["N"] and ours_total(a) and ours_total(b)]
        if pairs:
            L.append(f"| time grows at most linearly in N: t(2N)/t(N) ≤ {T_LINEAR} ({solver}, build + set-up + solve) | "
                     + ", ".join(f"{N}→{2 * N}: {x:.2f}" for N, x in pairs) + f" | {verdict(all(x <= T_LINEAR for _, x in pairs))} |")
    return L + [""]


def _js(data, N, solver, variant=None):
    """The joint-space spatial case at N (variant None = the plain solver, 'lbfgs' = limited-memory IPOPT)."""
    return find(data, group="joint_space", solver=solver, N=N, variant=variant)


def _col_diff(a, b, prefix):
    """max |a − b| over the columns starting with ``prefix`` on the output grid (first repeats), or None."""
    ca_, cb = (first_run(r, "columns") for r in (a, b))
    if not ca_ or not cb:
        return None
    keys = [k for k in ca_ if k.startswith(prefix) and k in cb]
    if not keys:
        return None
    import numpy as np

    return float(max(np.max(np.abs(np.asarray(ca_[k]) - np.asarray(cb[k]))) for k in keys))


def _js_Ns(data):
    return sorted({r["case"]["N"] for r in data["results"] if r["case"]["group"] == "joint_space"})


def joint_space(data) -> list[str]:
    Ns = _js_Ns(data)
    if not Ns:
        return []
    L = ["## The joint-space spatial example: ipopt and fatrop\n",
         "`models/spatial_three_arm.yaml` (three UR5 arms), `joint_space: true` (the 18 joint positions are NLP "
         "unknowns, tied to the contact nodes by the closure; URDF position, velocity and effort limits as path "
         "inequalities), feasibility mode (the motion phase's `forces: coordinated`), Radau IIA degree 3, tol 1e-8, "
         "N mesh intervals over the 3 s with the spec's `dt` set to 3 s / N, so the output grid is the mesh "
         "(`benchmarks/specs.py:on_mesh`).  *ipopt (limited-memory)* = `solver_options: "
         "{ipopt.hessian_approximation: limited-memory}`.  The last two columns: max over the q.* (rad) and Y.* "
         "(m, rad) columns on the output grid of |this solver's − exact-Hessian IPOPT's|.\n",
         "| N | solver | r | build | set-up | solve | build + set-up + solve | ÷ ipopt's | iterations | peak RSS (MB) | max abs Δq vs ipopt | max abs ΔY vs ipopt | status |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for N in Ns:
        ip = _js(data, N, "ipopt")
        base = ours_total(ip)
        for solver, variant, name in (("ipopt", None, "ipopt"), ("fatrop", None, "fatrop"),
                                      ("ipopt", "lbfgs", "ipopt (limited-memory)")):
            r = _js(data, N, solver, variant)
            if r is None:
                continue
            if "runs" not in r:
                L.append(f"| {N} | {name} | 0 | {status(r)} | | | | | | | | | |")
                continue
            tot = ours_total(r)
            same = r is ip
            L.append(f"| {N} | {name} | {n_rep(r)} | {f_s(med(r, 'build'))} | {f_s(med(r, 'setup'))} | "
                     f"{f_s(med(r, 'solve'))} | {f_s(tot)} | {f_r(tot / base) if tot and base else '–'} | "
                     f"{first_run(r, 'iterations') if first_run(r, 'iterations') is not None else '–'} | {f_mb(r)} | "
                     f"{'–' if same else f_e(_col_diff(ip, r, 'q.'))} | {'–' if same else f_e(_col_diff(ip, r, 'Y.'))} | "
                     f"{status(r)} |")
    return L + [""]


def accuracy(data) -> list[str]:
    L = ["## Collocation against the book method (book example)\n",
         "Collocation: Radau IIA degree 3, feasibility mode, IPOPT, tol 1e-8, N mesh intervals over 4 s.\n",
         "| spec | method | N | r | total | build | set-up | solve | error grid (m) | error mesh (m) | F.arm1 error (N) | status |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for ref, name in (("undamped", "book_linear"), ("damped", "book_linear_damped")):
        book, e_book, cands, hit = _at_book_accuracy(data, ref)
        if book:
            L.append(f"| {name} | book (CVODES / Newton) | – | {n_rep(book)} | {f_s(med(book, 'total'))} | | | | "
                     f"{f_e(med(book, 'err_pos'))} | | {f_e(med(book, 'err_force'))} | {status(book)} |")
        for r in cands:
            mark = " ← book's accuracy" if r is hit else ""
            L.append(f"| {name} | collocation{mark} | {r['case']['N']} | {n_rep(r)} | {f_s(med(r, 'total'))} | "
                     f"{f_s(med(r, 'build'))} | {f_s(med(r, 'setup'))} | {f_s(med(r, 'solve'))} | {f_e(med(r, 'err_pos'))} | "
                     f"{f_e(med(r, 'err_pos_mesh'))} | {f_e(med(r, 'err_force'))} | {status(r)} |")
    L.append("\nThe leader force of the collocation is its spring-and-damper row evaluated on the polynomials (Ẏ1 is a "
             "polynomial derivative), so between mesh points it is less accurate than the positions; the book "
             "evaluates the object's Newton row exactly.\n")
    return L


def rockit(data) -> list[str]:
    L = ["## The peer: rockit on the identical OCP\n",
         "`benchmarks/rockit_book.py`: the damped book example as `rockit.Ocp` with two states, the leader force "
         "from the object's row as an expression of t (`if_else` phase profiles), `DirectCollocation(N, degree=3, "
         "scheme='radau')`, `ocp.solver('ipopt', …)` with our options (tol 1e-8, `mumps_permuting_scaling=0`, "
         "`mumps_scaling=0`, exact Hessian, `expand=True`).  Same unknowns (8N + 2) and the same mesh as ours.  "
         "rockit *build* = transcription + `Opti`/`nlpsol` set-up (its `solve()` wall minus IPOPT's `t_wall_total`); "
         "*solve* = IPOPT's `t_wall_total`.  Errors at the mesh points against the reference.\n",
         "| N | r | rockit build | rockit solve | rockit total | rockit error (m) | ours build + set-up | ours solve | ours total | ours error mesh (m) | ours/rockit | rockit peak RSS (MB) | ours peak RSS (MB) |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted([r for r in data["results"] if r["case"]["kind"] == "rockit"], key=lambda r: r["case"]["N"]):
        N = r["case"]["N"]
        ours = find(data, group="horizon", kind="collocation", solver="ipopt", N=N) or \
            find(data, kind="collocation", solver="ipopt", reference="damped", N=N)
        if "runs" not in r:
            L.append(f"| {N} | 0 | {status(r)} | | | | | | | | | | |")
            continue
        bs = (med(ours, "build") or 0) + (med(ours, "setup") or 0) if ours else None
        tot = ours_total(ours)
        ratio = tot / med(r, "total") if tot else None
        L.append(f"| {N} | {n_rep(r)} | {f_s(med(r, 'build'))} | {f_s(med(r, 'solve'))} | {f_s(med(r, 'total'))} | "
                 f"{f_e(med(r, 'err_pos'))} | {f_s(bs)} | {f_s(med(ours, 'solve'))} | {f_s(tot)} | "
                 f"{f_e(med(ours, 'err_pos_mesh'))} | {f_r(ratio)} | {f_mb(r)} | {f_mb(ours)} |")
    return L + [""]


def floor(data) -> list[str]:
    fl = find(data, kind="floor")
    if not fl:
        return []
    N = fl["case"]["N"]
    L = [f"## The floor: linear feasibility at N = {N}\n"]
    if "runs" not in fl:
        return L + [f"not measured: {status(fl)}", ""]
    run0 = fl["runs"][0]
    L.append(f"One `scipy.sparse.linalg.splu` of the constraint Jacobian of our transcription (damped book example; "
             f"{run0['n']} × {run0['n']}, {run0['nnz']} nonzeros, fill (L+U)/A = {run0['fill']:.2f}), the Jacobian "
             f"from `casadi.Function('jac_g', [w], [g, jacobian(g, w)])` evaluated once; one Newton step from our "
             f"initial guess leaves max|g| = {f_e(run0['residual_after_step'])} (the problem is linear).\n")
    L += ["| piece | median (r = %s) |" % n_rep(fl), "|---|---|",
          f"| splu | {f_s(med(fl, 'lu'))} |", f"| back-substitution | {f_s(med(fl, 'backsub'))} |",
          f"| **LU + back-substitution (the floor)** | **{f_s(med(fl, 'lu_backsub'))}** |",
          f"| one evaluation of g and its Jacobian (MX graph) | {f_s(med(fl, 'jac_eval'))} |",
          f"| building that Jacobian Function | {f_s(med(fl, 'jac_function'))} |",
          f"| our transcription (model + DAE + MX graph) | {f_s(med(fl, 'transcription'))} |"]
    for solver in ("ipopt", "newton"):
        ours = find(data, group="horizon", kind="collocation", solver=solver, N=N)
        if ours and "runs" in ours:
            L.append(f"| ours, {solver}: build {f_s(med(ours, 'build'))} + set-up {f_s(med(ours, 'setup'))} + solve "
                     f"{f_s(med(ours, 'solve'))} | {f_s(ours_total(ours))} = "
                     f"{ours_total(ours) / med(fl, 'lu_backsub'):.1f}× the floor |")
    return L + [""]


def _solver_rows(data, group, spec=None, **kw):
    rows = []
    for r in data["results"]:
        c = r["case"]
        if c["group"] != group or (spec and c.get("spec") != spec) or any(c.get(k) != v for k, v in kw.items()):
            continue
        rows.append(r)
    return rows


def solvers(data) -> list[str]:
    L = ["## Solvers: ipopt, fatrop, proxqp (and our Newton/LU) on the same problems\n",
         "Feasibility mode except the node-space spatial rows, which use the optimal mode (objective `coordination: "
         "1e6, force_rate: 1e-2` as in the tests; the joint-space spatial example in feasibility mode has its own "
         "section above).  proxqp needs a linear-quadratic "
         "problem (the line and planar feasibility problems are: the rotation is prescribed).\n",
         "| problem | N | solver | r | build | set-up | solve | build + set-up + solve | ÷ ipopt's | iterations | peak RSS (MB) | status |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    groups = [("solvers", "book_linear"), ("solvers", "planar_two_arm"), ("horizon", "book_linear_damped"),
              ("spatial", "spatial_three_arm"), ("joint_space_planar", None)]
    for group, spec in groups:
        rows = _solver_rows(data, group, spec)
        for N in sorted({r["case"]["N"] for r in rows}):
            base = ours_total(next((r for r in rows if r["case"]["N"] == N and r["case"]["solver"] == "ipopt"), None))
            for r in [r for r in rows if r["case"]["N"] == N]:
                c, tot = r["case"], ours_total(r)
                name = c.get("spec") or ("planar_two_arm held by two 3R arms (joint space)"
                                         if c.get("generated", [None])[0] == "planar_joint" else str(c.get("generated")))
                L.append(f"| {name}{' (optimal)' if c.get('optimal') else ''} | {N} | "
                         f"{c['solver']} | {n_rep(r)} | {f_s(med(r, 'build'))} | {f_s(med(r, 'setup'))} | "
                         f"{f_s(med(r, 'solve'))} | {f_s(tot)} | {f_r(tot / base) if tot and base else '–'} | "
                         f"{first_run(r, 'iterations') if first_run(r, 'iterations') is not None else '–'} | {f_mb(r)} | {status(r)} |")
    return L + [""]


def horizon(data) -> list[str]:
    L = ["## Horizon: N doubling (damped book example, feasibility)\n",
         "| solver | N | r | build | set-up | solve | build + set-up + solve | t(N)/t(N/2) | total (with residuals, sampling) | peak RSS (MB) | Δ RSS (MB) | error mesh (m) |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for solver in ("ipopt", "newton", "fatrop", "proxqp"):
        rs = sorted(_solver_rows(data, "horizon", solver=solver), key=lambda r: r["case"]["N"])
        prev = None
        for r in rs:
            tot = ours_total(r)
            g = f_r(tot / ours_total(prev)) if prev and tot and ours_total(prev) and r["case"]["N"] == 2 * prev["case"]["N"] else ""
            L.append(f"| {solver} | {r['case']['N']} | {n_rep(r)} | {f_s(med(r, 'build'))} | {f_s(med(r, 'setup'))} | "
                     f"{f_s(med(r, 'solve'))} | {f_s(tot)} | {g} | {f_s(med(r, 'total'))} | {f_mb(r)} | {d_mb(r)} | "
                     f"{f_e(med(r, 'err_pos_mesh'))} |" if "runs" in r else
                     f"| {solver} | {r['case']['N']} | 0 | {status(r)} | | | | | | | | |")
            prev = r
    rk = sorted([r for r in data["results"] if r["case"]["kind"] == "rockit" and "runs" in r], key=lambda r: r["case"]["N"])
    prev = None
    for r in rk:
        g = f_r(med(r, "total") / med(prev, "total")) if prev and r["case"]["N"] == 2 * prev["case"]["N"] else ""
        L.append(f"| rockit (ipopt, expand) | {r['case']['N']} | {n_rep(r)} | {f_s(med(r, 'build'))} | | {f_s(med(r, 'solve'))} | "
                 f"{f_s(med(r, 'total'))} | {g} | | {f_mb(r)} | {d_mb(r)} | {f_e(med(r, 'err_pos'))} |")
        prev = r
    return L + [""]


def arms(data) -> list[str]:
    L = ["## Arms: m = 2, 3, 4 contacts\n",
         "Generated by `benchmarks/specs.py` (YAML copies in `benchmarks/specs/`): *line* = the damped book example with "
         "extra followers stacked above the object, each with its own spring/damper and the book's force profile "
         "scaled by 1/(m−1); *planar* = the planar example with followers on a circle around the object, each "
         "squeezing inwards and carrying 1/m of the weight.  Collocation with IPOPT, feasibility mode.\n",
         "| space | m | N | book total | collocation build + set-up + solve | collocation total | colloc./book | book peak RSS (MB) | colloc. peak RSS (MB) | colloc. Δ RSS (MB) | max |Y_book − Y_colloc| | status |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for kind in ("line", "planar"):
        for m in (2, 3, 4):
            b = find(data, group="arms", kind="book", generated=[kind, m])
            c = find(data, group="arms", kind="collocation", generated=[kind, m])
            if not (b or c):
                continue
            tb, tc = med(b, "total"), med(c, "total")
            L.append(f"| {kind} | {m} | {c['case']['N'] if c else '–'} | {f_s(tb)} | {f_s(ours_total(c))} | {f_s(tc)} | "
                     f"{f_r(tc / tb) if tb and tc else '–'} | {f_mb(b)} | {f_mb(c)} | {d_mb(c)} | "
                     f"{'–' if not c or 'runs' not in c else f_e(c['runs'][0].get('diff_book'))} | {status(c)} |")
    L.append("\nThe last but one column: max over the node columns Y.* on the output grid (m, rad), a check that both "
             "methods solved the generated problem.\n")
    return L + [""]


def sensitivity_section(path: Path = ROOT / "benchmarks" / "sensitivity.json") -> list[str]:
    """The section of ``benchmarks/sensitivity.py`` (its own run, read from its JSON file)."""
    if not path.exists():
        return []
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import sensitivity

    return sensitivity.markdown(json.loads(path.read_text()))


def distribution(path: Path = ROOT / "benchmarks" / "distribution.json") -> list[str]:
    """The section of ``benchmarks/distribution.py`` (its own run, read from its JSON file)."""
    if not path.exists():
        return []
    d = json.loads(path.read_text())
    q, c = d["distribution"], d["collocation"]
    obj = lambda r: ", ".join(f"{v:.6g}" for v in r.get("objective", {}).values()) or "—"  # noqa: E731
    L = ["## Load distribution: per-sample QP against the collocation's optimal mode\n",
         f"Generated by `benchmarks/distribution.py` (dt = {d['dt']:g} s, {d['samples']} samples): the showcase "
         f"`models/two_panda_ur5.yaml` with `forces: distributed`, `min_squeeze: 10` N and the effort limit of "
         f"`{d['limited_joint']}` lowered to {d['effort_limit']:.4g} N·m (90 % of what the coordinated forces need in the transport phase).  "
         "*objective* = the squeeze deviation ∫ Σ_f |R₀ᵀF_f − ŵ_f|² dt of the written nominal (N²·s), the same "
         "function for both; *torque excess* = the largest |τ| over an effort limit (N·m, 0 inside).\n",
         "| method | wall time (s) | objective (N²·s) | torque excess (N·m) | status |", "|---|---|---|---|---|",
         f"| QP distribution + book (`ocp.pipeline.solve`) | {q['seconds']:.3g} | {obj(q)} | {q['torque_excess']:.3g} | "
         f"{q['note']} |",
         f"| collocation, optimal mode, joint space | {c['seconds']:.3g} | {obj(c)} | "
         f"{c['torque_excess'] if 'torque_excess' in c else float('nan'):.3g} | {c['status']}"
         + (f", {c['iterations']} ipopt iterations on a fixed mesh of {c['intervals']} intervals (Newton's law to "
            f"{c['equilibrium_relative']:.1g} relative)" if "intervals" in c else "") + " |", ""]
    if "distribution_own_grid" in d:
        o = d["distribution_own_grid"]
        L[-1:-1] = [f"| QP distribution + book on the showcase's own grid (dt = {o['dt']:g} s, {o['samples']} samples; "
                    f"pan limit {o['effort_limit']:.4g} N·m) | {o['seconds']:.3g} | {obj(o)} | {o['torque_excess']:.3g} | "
                    f"{o['note']} |"]
    L += ["The collocation has one mesh interval per output step, so the two methods meet on the coarser grid; "
          "*QP on own motion* (N²·s): the per-sample QP's optimum on each nominal's own node and arm motion (no "
          "nominal within the limits on that motion is below it); *rate consistency*: the largest |ẍ − dẋ/dt| of "
          "its nodes and joints.\n",
          "| nominal | QP on own motion (N²·s) | rate consistency (m/s², rad/s²) | torque excess (N·m) |", "|---|---|---|---|"]
    rows = [("QP distribution + book", q), ("collocation", c)]
    if "forces_on_their_motion" in c:
        rows.append(("the collocation's forces prescribed to the book (the motion they give)", c["forces_on_their_motion"]))
    for name, r in rows:
        if "qp_on_own_motion" in r:
            L.append(f"| {name} | {', '.join(f'{v:.4g}' for v in r['qp_on_own_motion'].values())} | "
                     f"{r['rate_consistency']:.3g} ({r['rate_consistency_where']}) | {r['torque_excess']:.3g} |")
    L.append("")
    return L


def mumps_order(path: Path = ROOT / "benchmarks" / "mumps_order.json") -> list[str]:
    """The section of ``benchmarks/mumps_order.py`` (its own run, read from its JSON file)."""
    if not path.exists():
        return []
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import mumps_order

    return mumps_order.markdown(json.loads(path.read_text()))


def mesh(path: Path = ROOT / "benchmarks" / "mesh.json") -> list[str]:
    """The section of ``benchmarks/mesh.py`` (its own run, read from its JSON file)."""
    if not path.exists():
        return []
    d = json.loads(path.read_text())
    e = lambda v: "–" if v is None else f"{v:.2g}"  # noqa: E731
    L = ["## Adaptive mesh against fixed meshes\n",
         f"Generated by `benchmarks/mesh.py` ({d['repeats']} repeats, the minimum wall time; load average "
         f"{d['load'][0]:.1f} on {os.cpu_count()} cores; {d['threads']} thread): `solve_collocation` end to end with default "
         "settings (`mesh: adaptive`, `mesh_tol` 2e-8) and with fixed uniform meshes (`intervals: N`). *pos*, *vel*, "
         "*F_c1*: largest error on the output grid against `benchmarks/reference.py` (m, m/s, N); *residual*: Newton's "
         "law on the output grid relative to the force scale.\n"]
    for c in d["cases"]:
        a = c["adaptive"]
        L += [f"**{c['spec']}** ({c['output_steps']} output steps): adaptive {a['intervals']} intervals in {a['solves']} "
              f"solves ({' → '.join(str(h['intervals']) for h in a['history'])}); the smallest fixed mesh that meets "
              f"the same requirement (residual within `mesh_tol`, positions within 1e-9 m where measured) is N = "
              f"{c['same_accuracy']}: time fixed/adaptive {e(c['ratio_same_accuracy'])}; one interval per output step: "
              f"{e(c['ratio_default_fixed'])}.\n",
              "| mesh | intervals | wall time (s) | pos (m) | vel (m/s) | F_c1 (N) | residual |", "|---|---|---|---|---|---|---|"]
        for r in [a, *c["fixed"]]:
            name = "adaptive" if not r["overrides"] else f"fixed N = {r['intervals']}"
            L.append(f"| {name} | {r['intervals']} | {r['seconds']:.3g} | {e(r.get('pos'))} | {e(r.get('vel'))} | "
                     f"{e(r.get('force'))} | {e(r['residual_relative'])} |")
        L.append("")
    return L


def failures(data) -> list[str]:
    bad = [r for r in data["results"] if "error" in r or any(str(x.get("status")) not in ("solved", "Solve_Succeeded")
                                                             for x in r.get("runs", []))]
    if not bad:
        return []
    L = ["## Failures and non-solved runs\n"]
    for r in bad:
        c = {k: v for k, v in r["case"].items() if k not in ("timeout",)}
        msg = r.get("error") or "; ".join(str(x.get("message", x.get("status"))) for x in r["runs"])
        L.append(f"- `{c}`: {msg[:400]}")
    return L + [""]
