"""Figures of a sweep: each figure of merit against each swept parameter, the torque envelope.

matplotlib is imported lazily, inside the functions, and only through ``Figure`` objects (no
pyplot state, rcParams untouched), as in :mod:`ocp.outputs.plots`; every function returns the figure.
Every axis carries its unit (``object.mass (kg)``, ``max_F.arm1 (N)``, ``tau.arm1.slide (N)``):
the swept parameters' from the plan (:meth:`ocp.cli.plan.Plan.units`: the spec layer's), the torque
columns' from the arms' joint kinds (prismatic N, revolute N·m), see :func:`torque_units`.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from ocp.outputs.plot_layout import (
    TIME_LABEL,
    axes_width_px,
    decimate,
    decimate_band,
    fixed_margins,
    save,
    label,
    legend_outside,
    legend_width,
)
from ocp.outputs.sweep.table import Envelope

# Units of the figures of merit by their first name part (``max_tau`` is its joint's: see
# :func:`unit_of`); of a parameter by its last path part when the spec cannot say.
_UNITS = {"tau_ratio": "1", "max_F": "N", "min_squeeze": "N", "max_deviation": "m"}
_LEAF_UNITS = {"mass": "kg", "gravity": "m/s^2", "inertia": "kg*m^2", "period": "s", "phase": "rad",
               "t_end": "s", "dt": "s"}
_ENVELOPE_LABELS = ("min–max over the sweep", "min over the sweep", "max over the sweep")



def torque_units(system) -> dict[str, str]:
    """Unit code of every torque column of ``system``'s nominals: ``tau.<arm>.<joint>`` is ``N``
    for a prismatic joint, ``N*m`` for a revolute one (the arm's URDF, as
    :func:`ocp.arms.pipeline.joint_columns` writes them)."""
    return {f"tau.{name}.{joint}": "N" if prismatic else "N*m"
            for name, arm in system.arms.items() for joint, prismatic in zip(arm.joint_names, arm.prismatic)}


def unit_of(name: str, units: dict | None = None) -> str | None:
    """Unit code of a table or envelope column ``name``, or None when nothing says.

    ``units`` (a plan's :meth:`~ocp.cli.plan.Plan.units` and :func:`torque_units`) first;
    ``max_tau.<arm>.<joint>`` is the unit of ``tau.<arm>.<joint>``; then the figures of merit's
    table, then the path's last name (``object.mass`` → kg).
    """
    units = units or {}
    if name in units:
        return units[name]
    head, _, rest = name.partition(".")
    if head == "max_tau":
        return units.get(f"tau.{rest}")
    if head in _UNITS:
        return _UNITS[head]
    leaf = name.rsplit(".", 1)[-1].split("[", 1)[0]
    return _LEAF_UNITS.get(leaf)


def _axis(name: str, units: dict | None) -> str:
    """``name (unit)``, the name kept whole (its dots too); ``name (unit ?)`` when unknown."""
    unit = unit_of(name, units)
    return label(name, unit) if unit else f"{name} (unit ?)"


def _merit_columns(rows: list[dict], params: list[str]) -> list[str]:
    from ocp.outputs.sweep.table import FIXED, SERIES

    keys = sorted({k for r in rows for k in r} - set(FIXED) - set(params) - set(SERIES))
    return [k for k in keys if any(isinstance(r.get(k), (int, float)) and r.get(k) is not None for r in rows)]


def plot_merit(rows: list[dict], param: str, params: list[str], units: dict | None = None):
    """Every figure of merit of the solved rows against the swept ``param`` (one axes each).

    ``units`` maps column names to unit codes (:func:`unit_of`); the axes are labelled
    ``name (unit)``.
    """
    from matplotlib.figure import Figure

    solved = [r for r in rows if r.get("status") == "solved"]
    names = _merit_columns(solved, params)
    ncols = min(3, max(1, len(names)))
    nrows = max(1, math.ceil(len(names) / ncols))
    fig = Figure(figsize=(4.2 * ncols, 3.0 * nrows))
    fixed_margins(fig, nrows, ncols)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, name in zip(axes, names):
        pts = sorted((r[param], r[name]) for r in solved if r.get(name) is not None)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "o", ms=3)
        ax.set_xlabel(_axis(param, units))
        ax.set_ylabel(_axis(name, units))
        # the name again, upright: a dot in rotated 10-point text ("max_F.arm1") is hard to see
        ax.set_title(name, fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
    for ax in axes[len(names):]:
        ax.set_visible(False)
    fig.suptitle(f"Figures of merit against {param} ({len(solved)} solved variants)")
    return fig


def plot_envelope(env: Envelope, units: dict | None = None):
    """Min and max of every torque column over the sweep, against time (s).

    One axes per column (so one unit per axes, N or N·m from ``units``); the band and the min
    and max lines are named in a legend right of the first axes.
    """
    from matplotlib.figure import Figure

    names = sorted(env.low)
    n = max(1, len(names))
    legend_w = legend_width(_ENVELOPE_LABELS)
    fig = Figure(figsize=(9.0 + legend_w, 2.6 * n))
    fixed_margins(fig, n, 1, left=1.2, right=0.25 + legend_w, hgap=0.25)  # shared x: tick labels on the last axes only
    axes = fig.subplots(n, 1, squeeze=False, sharex=True).ravel()
    for ax, name in zip(axes, names):
        px = axes_width_px(ax)
        t, low, high = decimate_band(env.t, env.low[name], env.high[name], px)
        ax.fill_between(t, low, high, alpha=0.35, label=_ENVELOPE_LABELS[0])
        ax.plot(*decimate(env.t, env.low[name], px), lw=0.8, color="tab:blue", label=_ENVELOPE_LABELS[1])
        ax.plot(*decimate(env.t, env.high[name], px), lw=0.8, color="tab:red", label=_ENVELOPE_LABELS[2])
        ax.set_ylabel(_axis(name, units))
        ax.grid(True, alpha=0.3)
        ax.margins(x=0)
    axes[-1].set_xlabel(TIME_LABEL)
    if names:
        legend_outside(axes[0])
    fig.suptitle(f"Torque envelope over {len(env.keys)} solved variants")
    return fig


def write_figures(folder: str | os.PathLike, rows: list[dict], params: list[str],
                  env: Envelope, units: dict | None = None) -> list[Path]:
    """``merit_<param>.png`` for every swept parameter and ``envelope.png``; the paths.

    ``units``: see :func:`unit_of` (without it a torque's unit is unknown on the axes).
    """
    folder = Path(folder)
    out = []
    if any(r.get("status") == "solved" for r in rows):
        for p in params:
            safe = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in p)
            out.append(save(plot_merit(rows, p, params, units), folder / f"merit_{safe}.png"))
    if env.t is not None and env.low and not env.mixed:
        out.append(save(plot_envelope(env, units), folder / "envelope.png"))
    return out
