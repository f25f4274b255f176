"""Whether a nominal is realizable: the forward simulation of :mod:`ocp.outputs.simulate` under its
torques, and its largest deviation from the nominal against a tolerance (``ocp compare``'s
"realizable" row).

The simulation is the one ``ocp simulate DIR`` runs, with the same defaults (open loop, the
connections' damping as in the spec, tolerance 1e-3 m or rad), on the compared run's own grid.  It
runs where that command can: every contact holds an arm and a massless connection, the elastic
element is one whose forces follow from the node poses, the nominal has torques.  Elsewhere the
verdict says why there is none, and nothing is simulated.  ``ocp compare --no-simulation`` skips it.
"""
from __future__ import annotations

import time

from ocp.errors import ModelError, SolveError

__all__ = ["TOLERANCE", "cell", "realizability"]

#: ``ocp simulate``'s default tolerance, m or rad
TOLERANCE = 1e-3


def realizability(system, nominal, kp: float = 0.0, kd: float = 0.0, tolerance: float = TOLERANCE) -> dict:
    """The forward simulation's verdict on ``nominal`` of ``system``.

    Returns
    -------
    dict
        ``simulated`` (bool); if simulated: ``max_deviation`` (m or rad), ``worst`` (the column
        group, e.g. ``"q.ur5"``), ``tolerance``, ``kp``, ``kd``, ``follows_nominal`` (bool),
        ``verdict`` (a sentence) and ``seconds``; if not: ``verdict`` says why.
    """
    from ocp.outputs.report import verdict
    from ocp.outputs.simulate import simulate

    tic = time.perf_counter()
    try:
        sim = simulate(system, nominal, kp=kp, kd=kd)
    except ModelError as err:
        return {"simulated": False, "verdict": f"not simulated: {err}"}
    except SolveError as err:  # diverged or the integrator gave up: not realizable as it stands
        return {"simulated": True, "follows_nominal": False, "max_deviation": None, "worst": "",
                "tolerance": tolerance, "kp": kp, "kd": kd, "verdict": f"fails: {err}",
                "seconds": time.perf_counter() - tic}
    ok, sentence = verdict(sim.deviation, tolerance)
    worst = max(sim.deviation, key=sim.deviation.get)
    return {"simulated": True, "follows_nominal": ok, "max_deviation": sim.deviation[worst], "worst": worst,
            "tolerance": tolerance, "kp": kp, "kd": kd, "verdict": sentence,
            "seconds": time.perf_counter() - tic}


def cell(r: dict | None) -> str:
    """The row's cell of one run: ``pass``/``fail`` with the largest deviation against the tolerance."""
    if r is None:
        return "not checked"
    if not r["simulated"]:
        return r["verdict"]
    if r["max_deviation"] is None:
        return f"fail ({r['verdict']})"
    gains = f", kp {r['kp']:g}, kd {r['kd']:g}" if r["kp"] or r["kd"] else ", open loop"
    return (f"{'pass' if r['follows_nominal'] else 'fail'}: {r['max_deviation']:.3g} ({r['worst']}) "
            f"{'<=' if r['follows_nominal'] else '>'} {r['tolerance']:g}{gains}")
