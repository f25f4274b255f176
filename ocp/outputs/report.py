"""Console summaries for a person: residuals with their units, notes, simulation verdicts.

Only text is made here; the CLI prints it.  Every line is :func:`~ocp.core.names.printable`: a
control character of a path or a note is shown escaped, never sent to the terminal.  Units
are read off the nominal's own columns
(a residual of Newton's law has the units of the contact forces, an inverse-kinematics
residual those of the arm's node coordinates), so nothing is assumed about the space.
"""
from __future__ import annotations

from pathlib import Path

from ocp.core.names import printable
from ocp.results.nominal import PRETTY_UNITS, Nominal


def units_of(nom: Nominal, prefix: str) -> str:
    """The units of the columns starting with ``prefix``, e.g. ``"N or N·m"`` ('' if none)."""
    found = []
    for name in nom.names(prefix):
        u = PRETTY_UNITS.get(nom.units[name], nom.units[name])
        if u not in found:
            found.append(u)
    return " or ".join(found)


def residual_unit(nom: Nominal, name: str) -> str:
    """Unit of the residual ``name`` of ``nom.meta.residuals`` ('' if unknown)."""
    head, _, owner = name.partition(".")
    if name == "equilibrium_relative":
        return "(relative)"
    if name == "equilibrium_max" or head in ("collocation", "output"):
        return units_of(nom, "F.")
    if name == "nlp.max_violation":
        return "(NLP rows, mixed units)"
    if head == "ik":
        return units_of(nom, f"Y.{owner}.")
    if head == "torque_check":
        return units_of(nom, f"tau.{owner}.")
    return ""


def solve_lines(nom: Nominal, method: str, spec_name: str, out: Path) -> list[str]:
    """What ``ocp solve`` prints: status, grid, residuals with units, notes."""
    res, scales = nom.meta.residuals, nom.meta.scales
    lines = [f"{method}: {spec_name}: {nom.meta.status.value}; {nom.t.size} samples on "
             f"[{float(nom.t[0]):g}, {float(nom.t[-1]):g}] s; wrote {out}"]
    width = max((len(k) for k in res), default=0)
    for k, v in res.items():
        unit = residual_unit(nom, k)
        extra = ""
        if k == "equilibrium_relative" and "force_scale" in scales:
            extra = f" of the largest force, {scales['force_scale']:.4g} N"
            unit = ""
        lines.append(f"  residual {k:<{width}}  {v:.3g}{' ' + unit if unit else ''}{extra}")
    lines += [f"  note: {m}" for m in nom.meta.messages]
    return [printable(line) for line in lines]


# ------------------------------------------------------------------------------ simulation

def simulation_mode(kp: float, kd: float, torque_points: int | None) -> str:
    """One phrase for what is simulated, e.g. for a figure title."""
    how = "open loop" if not (kp or kd) else f"joint PD, kp = {kp:g}, kd = {kd:g}"
    torques = ("nominal torques" if torque_points is None
               else f"the book's torque points, {torque_points} per phase, and a cubic spline through them")
    return f"{how}, {torques}"


def simulate_header(spec_name: str, nom: Nominal, folder: Path, kp: float, kd: float,
                    torque_points: int | None) -> list[str]:
    """What ``ocp simulate`` prints before integrating."""
    mode = "open loop (no feedback)" if not (kp or kd) else "locally stabilized by joint PD"
    lines = [f"simulate: {spec_name}: the {nom.meta.method} nominal in {folder} "
             f"({nom.t.size} samples on [{float(nom.t[0]):g}, {float(nom.t[-1]):g}] s)",
             f"  mode:    {mode}",
             f"  gains:   kp = {kp:g} (N·m/rad revolute, N/m prismatic), "
             f"kd = {kd:g} (N·m·s/rad revolute, N·s/m prismatic)"]
    if torque_points is None:
        lines.append("  torques: the nominal torques at every sample (linear in between)")
    else:
        step = " (the book's Step 6a: a straight line)" if torque_points == 2 else ""
        lines.append(f"  torques: per phase, the book's torque points at {torque_points} equally spaced "
                     f"instants (statics at rest in gripping, the rigid transfer in motion) and a cubic "
                     f"spline through them{step}")
    return [printable(line) for line in lines]


def deviation_units(nom: Nominal, key: str) -> str:
    """Units of a deviation key ``q.<arm>`` or ``Y.<node>`` of a simulation."""
    return units_of(nom, key + ".")


def verdict(deviation: dict, tolerance: float) -> tuple[bool, str]:
    """Whether the largest deviation (m or rad) stays within ``tolerance``, and a sentence."""
    worst = max(deviation, key=lambda k: deviation[k])
    value = deviation[worst]
    if value <= tolerance:
        return True, (f"follows the nominal: largest deviation {value:.3g} ({worst}) "
                      f"<= tolerance {tolerance:g} (m or rad)")
    return False, (f"strays from the nominal: largest deviation {value:.3g} ({worst}) "
                   f"> tolerance {tolerance:g} (m or rad)")


def simulate_lines(nom: Nominal, deviation: dict, tolerance: float, files) -> list[str]:
    """What ``ocp simulate`` prints after integrating: deviations with units, verdict, files."""
    width = max(len(k) for k in deviation)
    lines = [f"  max |{k:<{width}} - nominal|  {v:.3g} {deviation_units(nom, k)}"
             for k, v in deviation.items()]
    lines.append(f"  verdict: {verdict(deviation, tolerance)[1]}")
    lines += [f"  wrote {p}" for p in files]
    return [printable(line) for line in lines]
