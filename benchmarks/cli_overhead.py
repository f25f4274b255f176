"""What the ``ocp`` command costs beyond the work it reports (issue 23, item 5).

For the shipped line, planar and spatial examples and both methods, the wall time of
``ocp solve SPEC --method M --out DIR`` (a fresh process, figures on, one BLAS/OpenMP thread)
against the work its ``summary.json`` reports (``timings``: the method, the mesh, the joints),
and the same without figures; then the wall time of ``ocp --help`` and ``ocp validate`` and the
import time of ``ocp.cli``.  Not a timed test: run it by hand on an idle machine.

``--source DIR`` measures another checkout's sources (e.g. an earlier revision unpacked with
``git archive``, with the compiled bridge copied in) for a before/after comparison; only the
current tree's run writes ``benchmarks/cli_overhead.json`` and the section "Command-line
overhead" of ``benchmarks/RESULTS.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import results_md  # benchmarks/, beside this script

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SECTION = results_md.CLI_OVERHEAD
EXAMPLES = ("book_linear", "planar_two_arm", "spatial_three_arm")
TARGET = 1.5
THREADS = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OCP_SOLVER_THREADS")}


def _env(source: Path) -> dict:
    return {**os.environ, **THREADS, "PYTHONPATH": str(source)}


def _wall(argv: list[str], source: Path, cwd: Path) -> tuple[float, int]:
    tic = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "ocp", *argv], cwd=cwd, env=_env(source),
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - tic, r.returncode


def work(summary: dict) -> float:
    """Seconds of work a run reports: the method's own total (book) or its parts (collocation), and the joints."""
    t = summary.get("timings", {})
    if "total" in t:
        return t["total"] + t.get("joints", 0.0)
    return sum(v for v in t.values() if isinstance(v, (int, float)))


def solve_row(example: str, method: str, source: Path, tmp: Path) -> dict:
    spec = ROOT / "models" / f"{example}.yaml"
    row = {"example": example, "method": method}
    for label, extra in (("figures", []), ("no_figures", ["--no-plots"])):
        out = tmp / f"{example}-{method}-{label}"
        wall, code = _wall(["solve", str(spec), "--method", method, "--out", str(out), *extra], source, tmp)
        record = out / ("summary.json" if code == 0 else "FAILED.json")
        summary = json.loads(record.read_text()) if record.is_file() else {}
        row[label] = {"wall_s": wall, "exit": code, "work_s": work(summary)}
    return row


def import_time(source: Path) -> float:
    """Seconds ``import ocp.cli`` takes in a fresh process (``-X importtime``, the cumulative column)."""
    r = subprocess.run([sys.executable, "-X", "importtime", "-c", "import ocp.cli"], env=_env(source),
                       capture_output=True, text=True, cwd=ROOT)
    last = [ln for ln in r.stderr.splitlines() if ln.rstrip().endswith("| ocp.cli")]
    return int(last[-1].split("|")[1]) / 1e6 if last else float("nan")


def measure(source: Path, examples) -> dict:
    with tempfile.TemporaryDirectory(prefix="cli-overhead-") as d:
        tmp = Path(d)
        rows = [solve_row(e, m, source, tmp) for e in examples for m in ("book", "collocation")]
        startup = {"help_s": _wall(["--help"], source, ROOT)[0],
                   "validate_s": _wall(["validate", "models/book_linear.yaml"], source, ROOT)[0],
                   "import_ocp_cli_s": import_time(source)}
    return {"rows": rows, "startup": startup}


def _ratio(cell: dict) -> str:
    return f"{cell['wall_s'] / cell['work_s']:.2f}×" if cell.get("work_s") else "—"


def _cell(cell: dict) -> str:
    """``wall / work = ratio`` of one run (each run's own reported work)."""
    return f"{cell['wall_s']:.2f} s / {cell['work_s']:.2f} s = {_ratio(cell)}"


def table(data: dict, before: dict | None) -> str:
    old = {(r["example"], r["method"]): r for r in (before or {}).get("rows", [])}
    head = "| example | method | figures: wall / work = ratio | no figures: wall / work = ratio |"
    rule = "|---|---|---:|---:|"
    if before:
        head += " before: ratio, figures / none |"
        rule += "---:|"
    lines = [head, rule]
    for r in data["rows"]:
        f, n = r["figures"], r["no_figures"]
        cells = [r["example"], r["method"], _cell(f), _cell(n)]
        if before:
            o = old.get((r["example"], r["method"]))
            cells.append(f"{_ratio(o['figures'])} / {_ratio(o['no_figures'])}" if o else "—")
        lines.append("| " + " | ".join(cells) + " |")
    s = data["startup"]
    lines += ["", "| start-up | now |" + (" before |" if before else ""), "|---|---:|" + ("---:|" if before else "")]
    for key, label in (("help_s", "`ocp --help`, wall"), ("validate_s", "`ocp validate models/book_linear.yaml`, wall"),
                       ("import_ocp_cli_s", "`import ocp.cli` (`-X importtime`)")):
        lines.append(f"| {label} | {s[key]:.2f} s |" + (f" {before['startup'][key]:.2f} s |" if before else ""))
    return "\n".join(lines) + "\n"


def write_section(text: str) -> None:
    """Replace (or append) this benchmark's section of RESULTS.md."""
    results_md.write_section(SECTION, text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", type=Path, default=ROOT, help="the sources to measure (default: this tree)")
    ap.add_argument("--before", type=Path, help="a JSON this script wrote with --source for an earlier tree")
    ap.add_argument("--json", type=Path, help="where to write the numbers (default: benchmarks/cli_overhead.json)")
    ap.add_argument("--examples", nargs="+", default=list(EXAMPLES), choices=EXAMPLES)
    args = ap.parse_args()
    started = time.strftime("%Y-%m-%d %H:%M")
    load0 = os.getloadavg()
    data = measure(args.source.resolve(), args.examples)
    data.update(started=started, load_before=load0, load_after=os.getloadavg())
    before = json.loads(args.before.read_text()) if args.before else None
    text = table(data, before)
    print(text)
    (args.json or HERE / "cli_overhead.json").write_text(json.dumps(data, indent=2) + "\n")
    if args.source.resolve() != ROOT or args.json:
        return
    write_section(
        f"{SECTION}\n\nWritten by `benchmarks/cli_overhead.py` on {started}: each row a fresh `ocp solve` "
        "process on the shipped example, one BLAS/OpenMP thread, all in one run; *work* is what the "
        "run's `summary.json` reports in `timings` (the method, mesh and joints), the *ratio* wall / work "
        f"(target ≤ {TARGET}×). 1-minute load average before / after: {load0[0]:.1f} / "
        f"{data['load_after'][0]:.1f} on {os.cpu_count()} cores.  Numbers in `benchmarks/cli_overhead.json`"
        + (f"; *before*: the same script on the revision before issue 23's command-line work, at a 1-minute "
           f"load average of {before['load_before'][0]:.1f} (ratios at different loads compare only roughly)."
           if before else ".")
        + f"\n\n{text}\n"
        "Where the rest goes: the interpreter start and imports (numpy, CasADi, pydantic, the spec "
        "layer: the start-up table), loading and checking the spec (the arms' URDFs), copying it into the "
        "run, writing the CSV/NPZ and, with figures, Matplotlib's import and the figures themselves, "
        "which no `timings` entry covers.  `ocp solve --verbose` logs each stage's duration.\n")


if __name__ == "__main__":
    main()
