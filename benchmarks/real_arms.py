"""Real arms against the Pinocchio floor (issue 22, item 5): the showcase's joints, its
distributed path and the optimal joint-space mode, each as a ratio to a plain Pinocchio loop
measured in the same run.

The showcase is models/two_panda_ur5.yaml (two 7-DOF Pandas and a UR5, 1001 samples at
dt 0.004 s).  The parts:

- ``floor``: a plain Pinocchio loop from Python over the same three arms and samples: per
  sample, four Gauss-Newton steps from the previous sample's joints onto the book nominal's node
  frame (forward kinematics, the frame Jacobian, one damped solve) and one RNEA; best of three.
  It is what the joints of a nominal cost at least when every sample is driven from Python,
  and the baseline of every ratio below;
- ``joints``: ``ocp solve models/two_panda_ur5.yaml --method book --no-plots`` in a fresh process:
  its summary.json ``timings.joints`` (inverse kinematics, rates, torques) and the book's own
  stages (``timings.total``);
- ``distributed``: the same with ``forces: distributed`` in the transport phase, ``min_squeeze``
  10 and the UR5's shoulder pan effort limit set to 90 % of what the coordinated forces need
  (benchmarks/distribution.py, :func:`distribution.case_spec`), on the showcase's own grid: the
  command's wall time;
- ``optimal``: that spec by the collocation in ``mode: optimal`` with ``joint_space: true``,
  objective ``internal_force`` 1 and ``posture`` 1e-3, a fixed mesh of K intervals (``--intervals``,
  default 32 and 200; dt = 4 s / K): wall, IPOPT iterations and status, and IPOPT's time split
  into function evaluations and its own where summary.json reports it.

Every part runs as its own process (one BLAS/OpenMP thread) whose peak resident memory is read
with ``os.wait4``.  Not a timed test: run it by hand on an idle machine::

    python benchmarks/real_arms.py [--parts floor,joints,distributed,optimal] [--intervals 32,200]

It writes benchmarks/real_arms.json and the section "Real arms against the Pinocchio floor" of
benchmarks/RESULTS.md.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import results_md  # benchmarks/, beside this script
import yaml

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MODELS = ROOT / "models"
SHOWCASE = MODELS / "two_panda_ur5.yaml"
SECTION = results_md.REAL_ARMS
THREADS = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OCP_SOLVER_THREADS")}
#: the targets of issue 22, as ratios to the floor
TARGETS = {"joints": 3.0, "distributed": 20.0, "optimal_200": 75.0}


def _run(argv: list[str], cwd: Path) -> dict:
    """A fresh ``python -m ocp`` process: its wall time (s), exit code and peak RSS (MB)."""
    env = {**os.environ, **THREADS, "PYTHONPATH": str(ROOT)}
    tic = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "ocp", *argv], cwd=cwd, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    err = proc.stderr.read().decode(errors="replace")
    _pid, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode not in (0, 1):  # 1: a run that ended, not solved (its FAILED.json says why)
        print(f"ocp {' '.join(argv[:2])}: exit {proc.returncode}: {err.strip().splitlines()[-1:]}", file=sys.stderr)
    return {"wall": time.perf_counter() - tic, "code": proc.returncode, "peak_rss_mb": usage.ru_maxrss / 1024.0}


def _summary(folder: Path) -> dict:
    """The run's summary.json, or for a run that did not end solved its FAILED.json's partial
    metadata with the status and message."""
    if (folder / "summary.json").is_file():
        return json.loads((folder / "summary.json").read_text())
    if (folder / "FAILED.json").is_file():
        record = json.loads((folder / "FAILED.json").read_text())
        return {**record.get("partial_meta", {}), "status": record.get("status"), "message": record.get("message")}
    return {}


def _spec_folder(tmp: Path, data: dict, name: str) -> Path:
    """``data`` written as ``name``.yaml in ``tmp`` beside a copy of the shipped URDFs."""
    if not (tmp / "urdf").is_dir():
        shutil.copytree(MODELS / "urdf", tmp / "urdf")
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# ---------------------------------------------------------------- the floor
def floor(repeats: int = 3, steps: int = 4, damping: float = 1e-6) -> dict:
    """The plain Pinocchio loop (see the module docstring); best of ``repeats``."""
    import pinocchio as pin

    sys.path.insert(0, str(ROOT))
    from ocp.pipeline import solve
    from ocp.spec import load

    spec = load(SHOWCASE)
    nominal = solve(spec, method="book")
    arms = []
    for c in spec.contacts:
        model = pin.buildModelFromUrdf(str(spec.base_dir / c.arm.urdf))
        data = model.createData()
        fid = model.getFrameId(c.arm.frame)
        names = [model.names[j] for j in range(1, model.njoints)]
        q, dq, ddq = (np.column_stack([nominal.columns[f"{k}.{c.name}.{j}"] for j in names]) for k in ("q", "dq", "ddq"))
        targets = []
        for qk in q:  # the node frames the loop goes to (untimed): the nominal's own
            pin.framesForwardKinematics(model, data, qk)
            targets.append(pin.SE3(data.oMf[fid]))
        arms.append((model, data, fid, q, dq, ddq, targets))
    best = np.inf
    for _ in range(repeats):
        tic = time.perf_counter()
        for model, data, fid, q, dq, ddq, targets in arms:
            qk = q[0].copy()
            for k, target in enumerate(targets):
                for _step in range(steps):
                    pin.framesForwardKinematics(model, data, qk)
                    err = pin.log6(data.oMf[fid].actInv(target)).vector
                    J = pin.computeFrameJacobian(model, data, qk, fid, pin.LOCAL)
                    qk = pin.integrate(model, qk, J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), err))
                pin.rnea(model, data, qk, dq[k], ddq[k])
        best = min(best, time.perf_counter() - tic)
    return {"seconds": best, "samples": int(nominal.t.size), "arms": len(arms), "steps": steps, "repeats": repeats}


# ---------------------------------------------------------------- the commands
def joints(tmp: Path) -> dict:
    out = tmp / "joints"
    run = _run(["solve", str(SHOWCASE), "--method", "book", "--no-plots", "--quiet", "--out", str(out)], tmp)
    s = _summary(out)
    t = s.get("timings", {})
    return {**run, "status": s.get("status"), "joints": t.get("joints"), "book": t.get("total")}


def _distributed_data(dt: float) -> dict:
    sys.path.insert(0, str(HERE))
    from distribution import case_spec

    spec, _joint, _limit = case_spec(dt)
    return spec.model_dump(mode="json", warnings=False)


def distributed(tmp: Path) -> dict:
    data = _distributed_data(0.004)
    spec = _spec_folder(tmp, data, "distributed")
    out = tmp / "distributed"
    run = _run(["solve", str(spec), "--method", "book", "--no-plots", "--quiet", "--out", str(out)], tmp)
    s = _summary(out)
    return {**run, "status": s.get("status"), "timings": s.get("timings", {}),
            "distribution": s.get("distribution")}


def optimal(tmp: Path, intervals: int) -> dict:
    data = _distributed_data(4.0 / intervals)
    data["collocation"] = {**data.get("collocation", {}), "mode": "optimal", "joint_space": True, "mesh": "fixed",
                           "intervals": intervals, "objective": {"internal_force": 1.0, "posture": 1e-3}}
    spec = _spec_folder(tmp, data, f"optimal_{intervals}")
    out = tmp / f"optimal_{intervals}"
    run = _run(["solve", str(spec), "--method", "collocation", "--no-plots", "--quiet", "--out", str(out)], tmp)
    s = _summary(out)
    row = {**run, "intervals": intervals, "status": s.get("status"), "iterations": s.get("iterations"),
           "timings": s.get("timings", {})}
    why = [m for m in s.get("messages", []) if m.startswith(("not trackable", "containment", "support"))]
    if s.get("status") != "solved" and (why or s.get("message")):
        row["message"] = (why or [s["message"]])[0]
    return row


# ---------------------------------------------------------------- the report
def _ratio(seconds, base) -> str:
    return "–" if seconds is None or not np.isfinite(seconds) else f"{seconds / base:.1f}×"


def report(res: dict) -> str:
    base = res["floor"]["seconds"]
    fl = res["floor"]
    lines = [SECTION, "",
             (f"Written by `benchmarks/real_arms.py` on {res['date']}: the showcase (`models/two_panda_ur5.yaml`, "
             f"{fl['arms']} arms, {fl['samples']} samples), every part a fresh process on one BLAS/OpenMP thread, "
             f"all in one run, each as a ratio to the Pinocchio floor measured in the same run: "
             f"{fl['steps']} Gauss-Newton steps and one RNEA per sample and arm from Python, best of {fl['repeats']}: "
             f"**{base:.3f} s**. 1-minute load average before / after: {res['load'][0]:.1f} / {res['load'][1]:.1f} "
             "on 2 cores. Numbers in `benchmarks/real_arms.json`."), "",
             "| part | seconds | ratio to the floor | target | status | peak RSS |", "|---|---:|---:|---:|---|---:|"]
    if "joints" in res:
        j = res["joints"]
        lines.append(f"| joints of the book nominal (`timings.joints`) | {j['joints']:.2f} | {_ratio(j['joints'], base)} "
                     f"| ≤ {TARGETS['joints']:.0f}× | {j['status']} | {j['peak_rss_mb']:.0f} MB |")
        lines.append(f"| the book's stages (`timings.total`) | {j['book']:.2f} | {_ratio(j['book'], base)} | | | |")
        lines.append(f"| `ocp solve --method book`, wall | {j['wall']:.2f} | {_ratio(j['wall'], base)} | | | |")
    if "distributed" in res:
        d = res["distributed"]
        lines.append(f"| distributed, own grid (dt 0.004 s), wall | {d['wall']:.1f} | {_ratio(d['wall'], base)} "
                     f"| ≤ {TARGETS['distributed']:.0f}× | {d['status']} | {d['peak_rss_mb']:.0f} MB |")
    for row in res.get("optimal", []):
        target = f"≤ {TARGETS['optimal_200']:.0f}×" if row["intervals"] == 200 else ""
        lines.append(f"| optimal joint-space mode, {row['intervals']} intervals, wall ({row['iterations']} iterations) "
                     f"| {row['wall']:.1f} | {_ratio(row['wall'], base)} | {target} | {row['status']} "
                     f"| {row['peak_rss_mb']:.0f} MB |")
    splits = [r for r in res.get("optimal", []) if "solve_evaluations" in r.get("timings", {})]
    if splits:
        lines += ["", ("IPOPT's time (summary.json `timings`: `solve_evaluations`, the NLP's functions and "
                  "derivatives, against `solve_solver`, IPOPT's own linear algebra and logic):"), ""]
        for r in splits:
            t = r["timings"]
            parts = ", ".join(f"{k[10:]} {t[k]:.1f} s" for k in sorted(t) if k.startswith("solve_nlp_"))
            lines.append(f"- {r['intervals']} intervals: evaluations {t['solve_evaluations']:.1f} s ({parts}), "
                         f"IPOPT's own {t['solve_solver']:.1f} s")
    for r in res.get("optimal", []):
        if r.get("message"):
            lines.append(f"- {r['intervals']} intervals, why `{r['status']}`: {r['message'][:400]}")
    lines += ["", ("A status other than `solved` is reported as the run gave it (`inaccurate`: the smoothness or "
              "acceptance checks of docs/method.md flagged it; `failed`: its FAILED.json). Targets are issue 22's."), ""]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="floor,joints,distributed,optimal")
    ap.add_argument("--intervals", default="32,200", help="the optimal mode's fixed meshes")
    ap.add_argument("--out", default=str(HERE / "real_arms.json"))
    ap.add_argument("--no-results-md", action="store_true", help="leave benchmarks/RESULTS.md as it is")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    res = {"date": time.strftime("%Y-%m-%d %H:%M"), "load": [os.getloadavg()[0], float("nan")]}
    res["floor"] = floor()
    print(f"floor {res['floor']['seconds']:.3f} s", flush=True)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if "joints" in parts:
            res["joints"] = joints(tmp)
            print("joints", res["joints"], flush=True)
        if "distributed" in parts:
            res["distributed"] = distributed(tmp)
            print("distributed", res["distributed"]["wall"], res["distributed"]["status"], flush=True)
        if "optimal" in parts:
            res["optimal"] = []
            for k in (int(v) for v in args.intervals.split(",") if v):
                res["optimal"].append(optimal(tmp, k))
                print("optimal", k, res["optimal"][-1]["wall"], res["optimal"][-1]["status"], flush=True)
    res["load"][1] = os.getloadavg()[0]
    Path(args.out).write_text(json.dumps(res, indent=2, default=str))
    if not args.no_results_md:
        results_md.write_section(SECTION, report(res))
    print(report(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
