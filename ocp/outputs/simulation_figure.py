"""The figure of a forward simulation: its deviation from the nominal, per arm and unit.

Drawn like :mod:`ocp.outputs.plots` (a ``matplotlib.figure.Figure``, no pyplot state, the same fixed
layout and phase marks), with the tolerance of ``ocp simulate`` as ± lines.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ocp.results.nominal import Nominal
from ocp.outputs.plot_layout import (
    TIME_LABEL,
    axes_width_px,
    save,
    decimate,
    fixed_margins,
    label,
    legend_outside,
    legend_width,
    pretty_unit,
    short_number,
    suptitle,
    title_height,
    too_thin,
    wrap_title,
)
from ocp.outputs.plots import BOTTOM, HGAP, LEFT, PHASE_NAMES, RIGHT, mark_phases


def _simulation_panels(nom: Nominal, sim) -> list[tuple[str, str, list[tuple[str, np.ndarray]]]]:
    """(ylabel quantity, unit, [(series label, deviation)]) per panel: an arm's joints, then the
    object's pose, each split by unit (a prismatic joint, m, apart from revolute ones, rad)."""
    panels: dict[tuple[str, str], list] = {}
    for arm in sim.q:
        for j, c in enumerate(nom.names(f"q.{arm}.")):
            panels.setdefault((f"{arm}: q − q_nom", nom.units[c]), []).append(
                (c.split(".", 2)[2], sim.q[arm][:, j] - nom[c]))
    obj = nom.nodes[-1]
    for k, c in enumerate(nom.coords):
        panels.setdefault((f"{obj}: Y − Y_nom", nom.units[f"Y.{obj}.{c}"]), []).append(
            (c, sim.Y[obj][:, k] - nom[f"Y.{obj}.{c}"]))
    return [(q, u, series) for (q, u), series in panels.items()]


def plot_simulation(nom: Nominal, sim, ax=None, what: str | None = None,
                    tolerance: float | None = 1e-3):
    """Deviation of a forward simulation (:class:`ocp.outputs.simulate.Simulation`) from the nominal.

    One panel per arm and unit (joint deviations q − q_nom in rad, or m for prismatic joints)
    and per unit of the object's pose, each with the ``tolerance`` of ``ocp simulate`` drawn as
    ± lines (None: none); a deviation too small to see at that scale says so in the legend.
    ``what`` names what was simulated in the title (e.g. "joint PD, kp = 2000, kd = 100,
    nominal torques"); default: open loop or locally stabilized.
    """
    panels = _simulation_panels(nom, sim)
    labels = [s for _, _, series in panels for s, _ in series]
    tol_text = (lambda u: f"± tolerance {short_number(tolerance)} {pretty_unit(u)}")
    # room for the longest entry a panel can get: a thin deviation's note, or the tolerance
    legend_w = legend_width([*(f"{s}: max 3e-9 rad, thinner than a line" for s in labels),
                             tol_text("rad") if tolerance is not None else ""])
    how = what or ("locally stabilized" if sim.stabilized else "open loop")
    own = ax is None
    if own:
        from matplotlib.figure import Figure
        width = 9.0 + legend_w
        text = wrap_title(f"Forward simulation ({how}): deviation from the {nom.meta.method} nominal",
                          width - 0.4, fontsize=11)
        top = title_height(text, 11) + PHASE_NAMES
        fig = Figure(figsize=(width, top + BOTTOM + 2.0 * len(panels)), dpi=100)
        fixed_margins(fig, len(panels), 1, left=LEFT, right=RIGHT + legend_w, bottom=BOTTOM,
                      top=top, hgap=HGAP)
        suptitle(fig, text, fontsize=11)
        axes = np.asarray(fig.subplots(len(panels), 1, sharex=True)).reshape(-1)
    else:
        axes = np.asarray(ax).reshape(-1)
        fig = axes[0].figure
    for a_, (quantity, unit, series) in zip(axes, panels):
        px = axes_width_px(a_)
        lines = [a_.plot(*decimate(sim.t, dev, px), lw=1.2, label=name)[0] for name, dev in series]
        if tolerance is not None:
            for sign in (1.0, -1.0):
                a_.axhline(sign * tolerance, color="tab:red", lw=1.0, ls=":",
                           label=tol_text(unit) if sign > 0 else "_tolerance")
        for line, (name, dev) in zip(lines, series):
            worst = float(np.max(np.abs(dev))) if dev.size else 0.0
            if 0 < worst and too_thin(a_, worst):
                line.set_label(f"{name}: max {short_number(worst)} {pretty_unit(unit)}, thinner than a line")
        a_.set_ylabel(label(quantity, unit))
        legend_outside(a_)
    axes[-1].set_xlabel(TIME_LABEL)
    for a_ in axes:
        mark_phases(a_, nom.phases, names=a_ is axes[0])
        a_.grid(True, lw=0.4, alpha=0.6)
        a_.margins(x=0)
        a_.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
    return fig


def write_simulation_figure(nom: Nominal, sim, out_dir: str | os.PathLike,
                            what: str | None = None, tolerance: float | None = 1e-3) -> Path:
    """Write ``simulation.png`` (:func:`plot_simulation`) into ``out_dir``."""
    return save(plot_simulation(nom, sim, what=what, tolerance=tolerance),
                 Path(out_dir) / "simulation.png")
