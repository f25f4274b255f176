"""How smooth the nominals are (issue 25, item 3): the rate consistency and the chatter of
:mod:`ocp.results.smoothness` on the shipped examples by both methods and on the distributed
showcase where a torque limit binds.  They calibrate the tolerances (``RATE_TOL``,
``CHATTER_TOL``): a smooth nominal stays well below, a chattering one well above (the distributed
showcase measured 0.33–0.69 while its load distribution chose each sample's forces alone; its
whole-horizon stage now chooses them smooth in time, docs/method.md, "Load distribution").  Writes the
section "Smoothness of the nominals" of benchmarks/RESULTS.md.  Not a timed benchmark.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(k, "1")
HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "distribution"))

import results_md  # noqa: E402  (benchmarks/, beside this script)
from ocp.pipeline import solve  # noqa: E402
from ocp.results.smoothness import CHATTER_TOL, RATE_TOL  # noqa: E402
from ocp.spec import load  # noqa: E402
from test_distribution import pan_limited_spec  # noqa: E402  (the benchmark's case, as the tests build it)

SECTION = results_md.SMOOTHNESS
CASES = [(name, method) for name in ("book_linear", "book_linear_damped", "planar_two_arm", "spatial_three_arm",
                                     "two_panda_ur5") for method in ("book", "collocation")
         if (name, method) != ("two_panda_ur5", "collocation")]


def _row(label: str, nom) -> str:
    r = nom.meta.residuals
    worst = [m for m in nom.meta.messages if m.startswith("not trackable")]
    return (f"| {label} | {nom.t[1] - nom.t[0]:g} | {r['smoothness_rate']:.3g} | {r['smoothness_chatter']:.3g} | "
            f"{nom.meta.status.value} | {'; '.join(worst) or '—'} |")


def main() -> None:
    rows = []
    for name, method in CASES:
        rows.append(_row(f"models/{name}.yaml, {method}", solve(load(ROOT / "models" / f"{name}.yaml"), method=method)))
        print(rows[-1], flush=True)
    for dt in (0.05, 0.02):
        spec, limit = pan_limited_spec(dt)
        rows.append(_row(f"showcase distributed, UR5 pan limit {limit:.4g} N·m, book", solve(spec, method="book")))
        print(rows[-1], flush=True)
    text = (f"{SECTION}\n\n`python benchmarks/smoothness.py`: the largest |ẍ − dẋ/dt| relative to the block's "
            f"largest |ẍ| (rate) and the largest second difference of a force or torque relative to its range "
            f"(chatter), on the output grid, away from phase boundaries (docs/method.md, \"A nominal a controller "
            f"can track\"). Tolerances: rate {RATE_TOL:g}, chatter {CHATTER_TOL:g}.\n\n"
            "| case | dt (s) | rate | chatter | status | named |\n|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n")
    results_md.write_section(SECTION, text)


if __name__ == "__main__":
    main()
