"""The book's Figs. 27–31 (section 5.4.5) by their numbers, for the book example's shape: a line
space with two contacts (``models/book_linear.yaml``), gripping then general motion.

======  =====================================================================  =======================
figure  the book's caption                                                     panels
======  =====================================================================  =======================
27      Nominals for gripping                                                  Y of the nodes; F_c
28      Nominal input to a closed-loop cooperative system for gripping        q; q̇; τ
29      Simulation results for gripping (open-loop cooperative system)        simulated Y; simulated F_c
30      Nominals for manipulated object general motion                         Y of the nodes; F_c
31      Nominal input to a closed-loop cooperative system for general motion  q; q̇; τ
======  =====================================================================  =======================

Each figure covers its phases' time span (gripping; the motion phases).  Fig. 29 is the
open-loop simulation (:func:`ocp.outputs.simulate.simulate`, no feedback, the nominal torques) of
the gripping phase, its trajectories themselves, with the nominal drawn thin and dashed beside
them.  No line is decimated: every sample drawn is a sample of the data.
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from ocp.errors import ModelError
from ocp.model.system import System
from ocp.outputs.plot_layout import (
    TIME_LABEL,
    fixed_margins,
    label,
    legend_outside,
    save,
    suptitle,
    wrap_title,
)
from ocp.results.nominal import Nominal

CAPTIONS = {
    27: "Nominals for gripping",
    28: "Nominal input to a closed-loop cooperative system for gripping",
    29: "Simulation results for gripping (open-loop cooperative system)",
    30: "Nominals for manipulated object general motion",
    31: "Nominal input to a closed-loop cooperative system for general motion",
}
_COLORS = ("tab:blue", "tab:orange", "tab:green")


def check_shape(system: System, nominal: Nominal) -> None:
    """Refuse a run not of the book example's shape (ModelError saying what differs)."""
    kinds = [ph.kind for ph in system.phases]
    why = []
    if tuple(system.coords) != ("z",):  # the book example's one vertical coordinate
        why.append(f"its space is {nominal.space!r} ({', '.join(system.coords)}), not the line's z")
    if len(nominal.contacts) != 2:
        why.append(f"it has {len(nominal.contacts)} contacts, not 2")
    if "gripping" not in kinds or "motion" not in kinds:
        why.append("it needs a gripping phase and a motion phase")
    if not nominal.names("tau."):
        why.append("it has no joint torques (solve with joints)")
    if why:
        raise ModelError("--book: the book's Figs. 27-31 are drawn for the book example's shape (a line, two "
                         f"contacts with arms, gripping then motion, like models/book_linear.yaml); this run: {'; '.join(why)}")


def _window(system: System, kind: str) -> tuple[list[str], float, float]:
    phases = [ph for ph in system.phases if ph.kind == kind]
    return [ph.name for ph in phases], min(ph.t0 for ph in phases), max(ph.t1 for ph in phases)


def _figure(number: int, phases: list[str], nominal: Nominal, panels):
    """A figure of ``panels``: each ``(ylabel, [(label, t, y, style), ...])``, stacked on one time axis."""
    from matplotlib.figure import Figure

    width = 9.0
    legend_w = 1.8
    text = wrap_title(f"Fig. {number}. {CAPTIONS[number]} — phase{'s' if len(phases) > 1 else ''} "
                      f"{', '.join(phases)} ({nominal.meta.spec_name}, {nominal.meta.method})", width + legend_w - 0.4)
    fig = Figure(figsize=(width + legend_w, 0.9 + 0.3 * text.count("\n") + 2.3 * len(panels)), dpi=100)
    fixed_margins(fig, len(panels), 1, left=1.0, right=0.2 + legend_w, bottom=0.6, top=0.7 + 0.3 * text.count("\n"),
                  hgap=0.3)
    suptitle(fig, text)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (ylabel, lines) in zip(axes, panels):
        for name, t, y, style in lines:
            ax.plot(t, y, label=name, **style)
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.margins(x=0)
        legend_outside(ax)
    axes[-1].set_xlabel(TIME_LABEL)
    return fig


def _slice(nominal: Nominal, t0: float, t1: float) -> np.ndarray:
    return (nominal.t >= t0 - 1e-12) & (nominal.t <= t1 + 1e-12)


def _nodes_and_forces(nominal: Nominal, sel, Y: dict | None = None, F: dict | None = None, dashed: bool = False):
    """The panels of node positions and contact forces (``Y``/``F``: node -> series to draw instead)."""
    t = nominal.t[sel]
    style = lambda j: {"color": _COLORS[j % 3], "lw": 1.5}
    nodes = [(f"{nm}{' (MC)' if nm == nominal.nodes[-1] else ''}", t,
              (Y[nm] if Y else nominal[f"Y.{nm}.z"][sel]), style(j)) for j, nm in enumerate(nominal.nodes)]
    forces = [(f"F_c at {nm}", t, (F[nm] if F else nominal[f"F.{nm}.z"][sel]), style(j))
              for j, nm in enumerate(nominal.contacts)]
    if Y:  # the simulation: the nominal beside it, thin and dashed
        for j, nm in enumerate(nominal.nodes):
            nodes.append((f"{nm} (nominal)", t, nominal[f"Y.{nm}.z"][sel], {"color": _COLORS[j % 3], "lw": 0.8, "ls": "--"}))
        for j, nm in enumerate(nominal.contacts):
            forces.append((f"F_c at {nm} (nominal)", t, nominal[f"F.{nm}.z"][sel],
                           {"color": _COLORS[j % 3], "lw": 0.8, "ls": "--"}))
    return [(label("position z", "m"), nodes), (label("contact force F_z", "N"), forces)]


def _joints(nominal: Nominal, sel):
    t = nominal.t[sel]
    panels = []
    for kind, quantity in (("q", "joint coordinate q"), ("dq", "joint rate dq/dt"), ("tau", "driving torque τ")):
        names = nominal.names(f"{kind}.")
        units = {nominal.units[n] for n in names}
        unit = units.pop() if len(units) == 1 else "/".join(sorted(units))
        panels.append((label(quantity, unit), [(n.split(".")[1], t, nominal[n][sel], {"color": _COLORS[j % 3], "lw": 1.5})
                                               for j, n in enumerate(names)]))
    return panels


def gripping_simulation(system: System, nominal: Nominal):
    """The open-loop simulation of the gripping phase(s): (its Simulation, node -> simulated z,
    contact -> simulated contact force F_z), on the nominal's samples of that span."""
    from ocp.outputs.simulate import dynamics, simulate

    _, t0, t1 = _window(system, "gripping")
    sel = _slice(nominal, t0, t1)
    part = dataclasses.replace(nominal, t=nominal.t[sel], columns={k: v[sel] for k, v in nominal.columns.items()},
                               phases=tuple(p for p in nominal.phases if p.t_end <= t1 + 1e-12))
    sim = simulate(system, part)
    F = np.asarray(dynamics(system).map(sel.sum())(sim.x.T, sim.tau.T)[4], float).T
    m = system.model
    return sim, {nm: sim.Y[nm][:, 0] for nm in nominal.nodes}, {nm: F[:, m.slice(nm).start] for nm in nominal.contacts}


def book_figures(system: System, nominal: Nominal) -> dict:
    """Figs. 27–31 as ``{number: Figure}`` (:func:`check_shape` first)."""
    check_shape(system, nominal)
    grip, g0, g1 = _window(system, "gripping")
    motion, m0, m1 = _window(system, "motion")
    gs, ms = _slice(nominal, g0, g1), _slice(nominal, m0, m1)
    _, Ysim, Fsim = gripping_simulation(system, nominal)
    return {27: _figure(27, grip, nominal, _nodes_and_forces(nominal, gs)),
            28: _figure(28, grip, nominal, _joints(nominal, gs)),
            29: _figure(29, grip, nominal, _nodes_and_forces(nominal, gs, Ysim, Fsim)),
            30: _figure(30, motion, nominal, _nodes_and_forces(nominal, ms)),
            31: _figure(31, motion, nominal, _joints(nominal, ms))}


def write_book_figures(system: System, nominal: Nominal, out_dir: str | os.PathLike) -> list[Path]:
    """Write fig27.png … fig31.png into ``out_dir``."""
    out = Path(out_dir)
    return [save(fig, out / f"fig{k}.png") for k, fig in book_figures(system, nominal).items()]
