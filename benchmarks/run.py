"""Benchmarks of the nominal synthesis; writes benchmarks/RESULTS.md (and results.json).

Usage::

    python benchmarks/run.py            # full run (< 20 min on 2 cores)
    python benchmarks/run.py --quick    # smoke run (small meshes, one repeat; writes RESULTS-quick.md)

Every case runs in a fresh process (``benchmarks/cases.py``) with one warm-up and a timeout; the
tables give medians of the repeats and ratios of medians taken in this same run.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import report  # noqa: E402
import results_md  # noqa: E402


def plan(quick: bool) -> list[dict]:
    """The cases, in run order."""
    r3, r2 = (1, 1) if quick else (3, 2)
    D = {"spec": "book_linear_damped", "reference": "damped"}
    U = {"spec": "book_linear", "reference": "undamped"}
    cases = []

    def add(group, kind, timeout=300, **kw):
        cases.append({"group": group, "kind": kind, "timeout": timeout, **kw})

    # accuracy: book vs collocation on the book example
    for S in (U, D):
        add("accuracy", "book", repeats=1 if quick else 5, **S)
        for N in ((100, 400) if quick else (100, 200, 400, 800, 1600, 3200) + ((4000, 8000) if S is U else ())):
            add("accuracy", "collocation", N=N, solver="ipopt", repeats=r3, **S)
    # horizon: N doubling on the damped example
    Ns = (400, 800) if quick else (1000, 2000, 4000, 8000)
    for N in Ns:
        add("horizon", "collocation", N=N, solver="ipopt", repeats=r3, **D)
        add("horizon", "collocation", N=N, solver="newton", repeats=r3, **D)
    for N in ((200, 400) if quick else (1000, 2000, 4000)):
        add("horizon", "collocation", N=N, solver="fatrop", repeats=r2 if N <= 1000 else 1, timeout=400, **D)
    for N in ((100, 200) if quick else (250, 500, 1000)):
        add("horizon", "collocation", N=N, solver="proxqp", repeats=r2 if N < 1000 else 1, timeout=400, **D)
    # solvers on the same problems
    Nl = 400 if quick else 1000
    for S in (U,):
        for s in ("ipopt", "fatrop", "proxqp", "newton"):
            add("solvers", "collocation", N=Nl, solver=s, repeats=r3 if s != "proxqp" else 1, timeout=400, **S)
    for s in ("ipopt", "fatrop", "proxqp", "newton"):
        add("solvers", "collocation", spec="planar_two_arm", N=Nl, solver=s, repeats=r2, timeout=400)
    for N in ((40,) if quick else (150, 300)):
        for s in ("ipopt", "fatrop"):
            add("spatial", "collocation", spec="spatial_three_arm", optimal=True, N=N, solver=s,
                repeats=r2 if N <= 150 else 1, timeout=500)
    # the fatrop target's case: spatial_three_arm (three UR5s) in joint space, feasibility mode, the
    # output grid on the mesh (dt = 3 s / N) so q and Y of the solvers are compared at the mesh points;
    # plus IPOPT with a limited-memory Hessian on the same problem
    JS = {"spec": "spatial_three_arm", "on_mesh": True, "warmup_N": 6, "keep_prefix": ["q.", "Y."], "timeout": 600}
    for N in ((30,) if quick else (30, 60)):
        r = r2 if N <= 30 else 1
        for s in ("ipopt", "fatrop"):
            add("joint_space", "collocation", N=N, solver=s, options={"joint_space": True}, repeats=r, **JS)
        add("joint_space", "collocation", N=N, solver="ipopt", variant="lbfgs", repeats=r, **JS,
            options={"joint_space": True, "solver_options": {"ipopt.hessian_approximation": "limited-memory"}})
    if _has_joint_space():  # substitute: the planar example held by two 3R arms
        for N in ((30,) if quick else (60, 120)):
            for s in ("ipopt", "fatrop"):
                add("joint_space_planar", "collocation", generated=["planar_joint", 2], N=N, solver=s,
                    options={"joint_space": True}, repeats=r2 if N <= 60 else 1, timeout=500)
    # interval derivatives on real arms: the default path (solver auto = newton, interval Jacobian)
    # against the old one (ipopt on CasADi's derivatives of the whole NLP), ipopt on the interval
    # derivatives, and the floor (one g + J evaluation and one LU per Newton step)
    for grp_spec in (JS_SPATIAL, JS_PLANAR):
        for N in ((30,) if quick else (30, 60, 120, 240)):
            r = 1 if quick else r2
            # warm-up at the same mesh: a coarser one would put more output samples, hence more limit
            # rows, in each interval
            base = {**grp_spec, "N": N, "repeats": r, "options": {"joint_space": True}, "warmup_N": N,
                    "keep_prefix": ["q."]}
            add("interval", "collocation", solver="auto", variant="default", **base)
            add("interval", "collocation", solver="ipopt", variant="ipopt-interval", **base)
            add("interval", "interval_floor", variant="floor", **{**base, "repeats": 3})
            if N <= (60 if grp_spec is JS_SPATIAL else 240):  # the old path: 2 GB at N = 60 on the spatial one
                add("interval", "collocation", solver="ipopt", variant="casadi",
                    **{**base, "options": {"joint_space": True, "derivatives": "casadi"}})
    # MUMPS' ordering: its default against AMD (mumps_pivot_order 0), ipopt on the joint-space spatial example
    for hess in ("exact", "limited-memory"):
        for order in (None, 0):
            so = {} if order is None else {"ipopt.mumps_pivot_order": order}
            add("mumps", "collocation", N=30 if quick else 60, solver="ipopt", variant=f"{hess}{'' if order is None else ', AMD'}",
                options={"joint_space": True, "hessian": hess, "solver_options": so}, repeats=1 if quick else r2,
                **{**JS_SPATIAL, "warmup_N": 30 if quick else 60})
    # prescribed signals as numbers: the book example's motion as table profiles against the analytic ones
    for S in (U, D):
        for tb in (False, True):
            add("table", "collocation", N=800 if quick else 4000, solver="auto", table=tb,
                variant="table" if tb else "analytic", repeats=r3, **S)
    # arms: m = 2, 3, 4
    for kind, N in (("line", 400 if quick else 2000), ("planar", 200 if quick else 1000)):
        for m in (2, 3, 4):
            add("arms", "book", generated=[kind, m], repeats=r3)
            add("arms", "collocation", generated=[kind, m], N=N, solver="ipopt", repeats=r3, compare_book=True)
    # the peer: rockit on the identical OCP
    for N in ((200, 400) if quick else (1000, 2000, 4000, 8000)):
        add("rockit", "rockit", N=N, repeats=r3 if N <= 1000 else (r2 if N <= 2000 else 1), timeout=600)
    # the floor: one sparse LU of the constraint Jacobian
    add("floor", "floor", N=800 if quick else 8000, repeats=1 if quick else 5, **D)
    return cases


JS_SPATIAL = {"spec": "spatial_three_arm", "on_mesh": True, "warmup_N": 6, "timeout": 900, "label": "spatial_three_arm"}
JS_PLANAR = {"generated": ["planar_joint", 2], "on_mesh": True, "warmup_N": 6, "timeout": 900, "label": "planar 3R"}


def _has_joint_space() -> bool:
    from ocp.spec import CollocationSpec

    return "joint_space" in CollocationSpec.model_fields


def run_case(case: dict) -> dict:
    args = [sys.executable, str(HERE / "cases.py"), json.dumps({k: v for k, v in case.items() if k not in ("group", "timeout")})]
    tic = time.perf_counter()
    try:
        p = subprocess.run(args, capture_output=True, text=True, timeout=case["timeout"], env=os.environ.copy())
    except subprocess.TimeoutExpired:
        return {"case": case, "error": f"timeout after {case['timeout']} s", "wall": time.perf_counter() - tic}
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    if not lines:
        return {"case": case, "error": f"exit {p.returncode}: {p.stderr.strip().splitlines()[-1:]}", "wall": time.perf_counter() - tic}
    out = json.loads(lines[-1][len("RESULT "):])
    out["case"] = case
    out["wall"] = time.perf_counter() - tic
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short smoke run (small meshes, one repeat)")
    ap.add_argument("--only", default=None, help="comma-separated groups to run (for development)")
    ap.add_argument("--out", default=None, help="output Markdown file (default: RESULTS.md, or RESULTS-quick.md)")
    ap.add_argument("--from-json", default=None, help=argparse.SUPPRESS)  # re-render a saved run
    a = ap.parse_args(argv)
    cases = [] if a.from_json else plan(a.quick)
    import specs

    specs.write_all(HERE / "specs")
    if a.only:
        cases = [c for c in cases if c["group"] in a.only.split(",")]
    started = datetime.datetime.now().astimezone()
    env = report.environment()
    tic = time.perf_counter()
    results = []
    for i, c in enumerate(cases, 1):
        label = ", ".join(f"{k}={v}" for k, v in c.items() if k not in ("timeout",))
        print(f"[{i}/{len(cases)}] {label}", flush=True)
        res = run_case(c)
        results.append(res)
        print(f"        {res.get('error') or 'ok'} ({res['wall']:.1f} s)", flush=True)
    elapsed = time.perf_counter() - tic
    data = {"started": started.isoformat(timespec="seconds"), "elapsed_s": elapsed, "quick": a.quick,
            "env": {**env, "load": os.getloadavg()}, "results": results}
    name = a.out or ("RESULTS-quick.md" if a.quick else "RESULTS.md")
    out = HERE / name
    if a.from_json:
        data = json.loads(Path(a.from_json).read_text())
    else:
        (HERE / (Path(name).stem + ".json")).write_text(json.dumps(data, indent=1, default=float))
    text = report.markdown(data)
    if out.is_file():  # the sections other scripts wrote, and the hand-kept one (results_md.KEPT)
        text = results_md.keep_sections(out.read_text(encoding="utf-8"), text)
    tmp = out.with_suffix(".md.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, out)
    print(f"wrote {out} ({elapsed:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
