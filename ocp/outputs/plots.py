"""Figures of nominals: node trajectories, contact forces, joints, torques, overlays, the mesh
(the simulation figure is :mod:`ocp.outputs.simulation_figure`).

With :mod:`ocp.outputs.simulation_figure`, the only modules that import matplotlib, lazily, inside
functions.  Figures are
``matplotlib.figure.Figure`` objects (no pyplot state, rcParams untouched), so this works
headless and on nominals read back from files.  Every function takes a :class:`Nominal`
and an optional axes array and returns the figure; phases are shaded alternately, named at
the top, with dashed lines at the boundaries.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ocp.results.nominal import JOINT_KINDS, Nominal, Phase
from ocp.outputs.plot_layout import (
    TIME_LABEL,
    save,
    axes_width_px,
    decimate,
    fixed_margins,
    label,
    legend_outside,
    legend_width,
    pretty_unit,
    suptitle,
    title_height,
    wrap_title,
)

_QUANTITY = {"Y": "position", "dY": "velocity", "ddY": "acceleration", "q": "q", "dq": "dq/dt",
             "ddq": "d²q/dt²", "tau": "τ"}
_ANGULAR = {"Y": "angle", "dY": "angular velocity", "ddY": "angular acceleration"}
_TITLES = {"Y": "Node positions Y", "dY": "Node velocities dY/dt",
           "ddY": "Node accelerations d²Y/dt²", "F": "Contact forces on the elastic network",
           "q": "Joint positions q", "dq": "Joint velocities dq/dt",
           "ddq": "Joint accelerations d²q/dt²", "tau": "Driving torques τ"}
_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink", "tab:gray", "tab:olive", "tab:cyan")
# Fixed layout, inches: left margin (tick and axis labels), bottom (time axis), gap between
# stacked axes (shared time axis: no tick labels between them), the phase names above the top.
LEFT, BOTTOM, HGAP, PHASE_NAMES, RIGHT = 1.0, 0.6, 0.25, 0.3, 0.25


def _ylabel(kind: str, group: str, unit: str) -> str:
    if kind == "F":
        return label(f"moment M_{group[1]}" if group.startswith("r") else f"force F_{group}", unit)
    if kind in JOINT_KINDS:
        return label(f"{group}: {_QUANTITY[kind]}", unit)
    quantity = _ANGULAR.get(kind) if group.startswith("r") else None
    return label(f"{quantity or _QUANTITY.get(kind, kind)} {group}", unit)


def _groups(names: list[str], units) -> dict[tuple[str, str], list[str]]:
    """Columns grouped per subplot: by coordinate for nodes/forces, by (arm, unit) for joints.

    Every subplot so holds one unit: a prismatic and a revolute joint of one arm (m and rad,
    N and N·m) are two subplots.
    """
    groups: dict[tuple[str, str], list[str]] = {}
    for name in names:
        kind, owner, last = name.split(".", 2)
        key = (owner, units[name]) if kind in JOINT_KINDS else (last, units[name])
        groups.setdefault(key, []).append(name)
    return groups


def _grid(n_groups: int, rows_per_group: int, ax, title: str, legend_w: float = 0.0,
          legends_everywhere: bool = False, height_ratios=None, width: float = 9.0):
    """Axes (one column, ``rows_per_group`` per group), figure, whether it is new, top groups.

    A new figure has one column up to 3 groups, else two, in a fixed inch layout (see
    :func:`ocp.outputs.plot_layout.fixed_margins`) with ``legend_w`` inches right of the last column
    for a legend outside the data (and right of every column with ``legends_everywhere``);
    its title is wrapped to the width.  ``ax`` is checked for size.
    """
    ncols = 1 if n_groups <= 3 else 2
    nrows = math.ceil(n_groups / ncols) * rows_per_group
    if ax is not None:
        axes = np.asarray(ax, dtype=object).reshape(-1)
        if axes.size < n_groups * rows_per_group:
            raise ValueError(f"ax: expected at least {n_groups * rows_per_group} axes, got {axes.size}")
        axes = axes[:n_groups * rows_per_group].reshape(-1, 1)
        axes[-1, 0].set_xlabel(TIME_LABEL)
        return axes, axes[0, 0].figure, False, {0}
    from matplotlib.figure import Figure
    per_group = 2.4 if rows_per_group == 1 else 4.2       # inches: a plot, or plot + difference
    extra = legend_w * (ncols - 1) if legends_everywhere else 0.0
    fig_w = (width if ncols == 1 else 1.4 * width) + legend_w + extra
    text = wrap_title(title, fig_w - 0.4)
    top = title_height(text) + PHASE_NAMES
    height = top + BOTTOM + per_group * nrows / rows_per_group
    fig = Figure(figsize=(fig_w, min(height, 16.0)), dpi=100)
    fixed_margins(fig, nrows, ncols, left=LEFT, right=RIGHT + legend_w, bottom=BOTTOM, top=top,
                  wgap=LEFT + (legend_w if legends_everywhere else 0.0), hgap=HGAP)
    suptitle(fig, text)
    ratios = (height_ratios * (nrows // rows_per_group)) if height_ratios else None
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False,
                        gridspec_kw={"height_ratios": ratios} if ratios else None)
    # Column-major: group g owns rows [g*rpg, (g+1)*rpg) of column g // groups_per_column.
    per_col = nrows // rows_per_group
    ordered = [axes[(g % per_col) * rows_per_group + r, g // per_col]
               for g in range(n_groups) for r in range(rows_per_group)]
    for spare in axes.T.reshape(-1)[len(ordered):]:
        spare.remove()
    for col in range(ncols):
        axes[-1, col].set_xlabel(TIME_LABEL)
    if n_groups % ncols and ncols > 1:
        # The last used axis of a short column gets its own time label.
        ordered[-1].xaxis.set_tick_params(labelbottom=True)
        ordered[-1].set_xlabel(TIME_LABEL)
    tops = set(range(0, n_groups, per_col))      # groups heading a figure column
    return np.array(ordered, dtype=object).reshape(-1, 1), fig, True, tops


def _same_series(groups) -> bool:
    """True if every subplot shows the same owners (then one legend suffices)."""
    owners = {tuple(n.split(".")[1] for n in cols) for cols in groups.values()}
    return len(owners) == 1 and all(n.split(".")[0] not in JOINT_KINDS
                                    for cols in groups.values() for n in cols)


def _series_label(nom: Nominal, kind: str, name: str) -> str:
    owner, last = name.split(".", 2)[1:]
    if kind in JOINT_KINDS:
        return last
    return owner + (" (MC)" if owner == nom.nodes[-1] and kind != "F" else "")


def mark_phases(ax, phases: tuple[Phase, ...], names: bool = True) -> None:
    """Shade every other phase, draw its boundaries, and (``names``) write its name on top."""
    from matplotlib.transforms import blended_transform_factory
    top = blended_transform_factory(ax.transData, ax.transAxes)
    for i, p in enumerate(phases):
        if i % 2 == 0:
            ax.axvspan(p.t_start, p.t_end, color="0.93", lw=0, zorder=0)
        if names:
            ax.text(0.5 * (p.t_start + p.t_end), 1.02, p.name, transform=top, ha="center",
                    va="bottom", fontsize=9, color="0.35", clip_on=False)
    edges = sorted({e for p in phases for e in (p.t_start, p.t_end)})
    for e in edges[1:-1]:
        ax.axvline(e, color="0.55", lw=0.8, ls="--", zorder=1)


def _title(nom: Nominal, title: str) -> str:
    m = nom.meta
    spec = f", spec {m.spec_name}" if m.spec_name else ""
    return f"{title} — {m.method} ({m.status.value}{spec})"


def _finish(axes) -> None:
    for a in axes.reshape(-1):
        a.grid(True, lw=0.4, alpha=0.6)
        a.margins(x=0)


STAGE1_LABEL = "Stage 1 (quasi-static)"


def _plot_groups(nom: Nominal, kind: str, prefix: str, ax, what: str):
    names = list(nom.names(prefix))
    if not names:
        raise ValueError(f"no {prefix!r} columns to plot ({what}); columns start with "
                         f"{sorted({n.split('.')[0] + '.' for n in nom.columns})}")
    groups = _groups(names, nom.units)
    same = _same_series(groups)
    title = _title(nom, _TITLES[kind] + ("" if kind in JOINT_KINDS else " (world frame)"))
    labels = [_series_label(nom, kind, n) for n in names]
    labels += [STAGE1_LABEL] if kind == "Y" and nom.stage1 is not None else []
    axes, fig, own, tops = _grid(len(groups), 1, ax, title, legend_width(labels), not same)
    legend_group = max(tops)  # one legend, right of the last column's head, when all are alike
    for i, ((group, unit), cols) in enumerate(groups.items()):
        a = axes[i, 0]
        mark_phases(a, nom.phases, names=i in tops)
        px = axes_width_px(a)
        for j, name in enumerate(cols):
            a.plot(*decimate(nom.t, nom[name], px), color=_COLORS[j % len(_COLORS)], lw=1.5,
                   label=_series_label(nom, kind, name))
        stage1 = [n for n in cols if kind == "Y" and nom.stage1 is not None and n in nom.stage1.columns]
        for j, name in enumerate(stage1):  # Stage 1 of the coordinated phases beside the nominal, dashed
            a.plot(*decimate(nom.stage1.t, nom.stage1[name], px), color=_COLORS[cols.index(name) % len(_COLORS)],
                   lw=1.0, ls="--", label=STAGE1_LABEL if j == 0 else "_nolegend_")  # one legend entry
        a.set_ylabel(_ylabel(kind, group, unit))
        if i == legend_group or not same:
            legend_outside(a)
    _finish(axes)
    return fig


def plot_nodes(nom: Nominal, ax=None, kind: str = "Y"):
    """Trajectory of every node, one subplot per coordinate (book Figs. 27/30).

    ``kind`` is ``"Y"`` (m, rad), ``"dY"`` or ``"ddY"``.  Returns the Figure.
    """
    if kind not in ("Y", "dY", "ddY"):
        raise ValueError(f"kind: expected 'Y', 'dY' or 'ddY', got {kind!r}")
    return _plot_groups(nom, kind, kind + ".", ax, "node trajectories")


def plot_forces(nom: Nominal, ax=None):
    """World-frame contact forces (N) and moments (N·m), one subplot per coordinate."""
    return _plot_groups(nom, "F", "F.", ax, "contact forces")


def plot_joints(nom: Nominal, ax=None, kind: str = "q"):
    """Joint trajectories (``kind`` q, dq or ddq), one subplot per arm and unit."""
    if kind not in ("q", "dq", "ddq"):
        raise ValueError(f"kind: expected 'q', 'dq' or 'ddq', got {kind!r}")
    return _plot_groups(nom, kind, kind + ".", ax, "joint trajectories")


def plot_torques(nom: Nominal, ax=None):
    """Driving torques τ, one subplot per arm and unit (N for prismatic, N·m for revolute joints)."""
    return _plot_groups(nom, "tau", "tau.", ax, "driving torques")


def plot_overlay(a: Nominal, b: Nominal, prefix: str, labels=("book", "collocation"), ax=None):
    """Overlay of ``a`` (solid) and ``b`` (dashed) per common ``prefix`` column, and b − a below.

    The difference is taken on ``a``'s grid (``b`` linearly interpolated where the grids
    differ, only inside ``b``'s time span).  Returns the Figure.
    """
    names = [n for n in a.names(prefix) if n in b.columns]
    if not names:
        raise ValueError(f"no common {prefix!r} columns in the two nominals")
    kind = prefix.split(".")[0]
    groups = _groups(names, a.units)
    same_series = _same_series(groups)
    keys = [n.split(".", 2)[2] if kind in JOINT_KINDS else n.split(".")[1] for n in names]
    axes, fig, own, tops = _grid(len(groups), 2, ax, f"{_TITLES.get(kind, prefix)}: {labels[0]} vs {labels[1]}",
                                 legend_width([*keys, *labels]), not same_series, height_ratios=[2.0, 1.0])
    legend_group = max(tops)
    same = np.array_equal(a.t, b.t)
    span = (a.t >= b.t[0]) & (a.t <= b.t[-1])
    from matplotlib.lines import Line2D
    for i, ((group, unit), cols) in enumerate(groups.items()):
        top, bottom = axes[2 * i, 0], axes[2 * i + 1, 0]
        mark_phases(top, a.phases, names=i in tops)
        mark_phases(bottom, a.phases, names=False)
        px = axes_width_px(top)
        handles, diffs = [], []
        for j, name in enumerate(cols):
            color = _COLORS[j % len(_COLORS)]
            owner, last = name.split(".", 2)[1:]
            # a wide and pale, b thin and dashed on top: both stay visible where they agree.
            top.plot(*decimate(a.t, a[name], px), color=color, lw=3.5, alpha=0.35, solid_capstyle="butt")
            top.plot(*decimate(b.t, b[name], px), color=color, lw=1.2, ls=(0, (5, 3)))
            diff = b[name] - a[name] if same else np.interp(a.t, b.t, b[name]) - a[name]
            diffs.append((color, diff if same else diff[span]))
            handles.append(Line2D([], [], color=color, lw=2.0,
                                  label=last if kind in JOINT_KINDS else owner))
        worst = roundoff_difference(a, b, cols, [d for _, d in diffs])
        if worst is None:
            for color, diff in diffs:
                bottom.plot(*decimate(a.t if same else a.t[span], diff, px), color=color, lw=1.2)
        else:
            # A round-off "barcode" would look like a disagreement: say what it is instead.
            note = (f"difference at round-off, max {worst:.1g} {pretty_unit(unit)}" if worst > 0
                    else "no difference (identical)")
            bottom.text(0.5, 0.5, note,
                        transform=bottom.transAxes, ha="center", va="center", fontsize=9,
                        color="0.3")
            bottom.set_ylim(-1.0, 1.0)
            bottom.set_yticks([])
        handles += [Line2D([], [], color="k", lw=3.5, alpha=0.35, label=labels[0]),
                    Line2D([], [], color="k", lw=1.2, ls=(0, (5, 3)), label=labels[1])]
        if i == legend_group or not same_series:
            legend_outside(top, handles=handles)
        top.set_ylabel(_ylabel(kind, group, unit))
        bottom.set_ylabel(f"{labels[1]} − {labels[0]}\n({pretty_unit(unit)})", fontsize=9)
        bottom.axhline(0.0, color="0.3", lw=0.6)
        if worst is None:
            bottom.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3), useMathText=True)
    _finish(axes)
    return fig


ROUNDOFF = 1e3 * np.finfo(float).eps


def roundoff_difference(a: Nominal, b: Nominal, cols, diffs) -> float | None:
    """max |b − a| over ``cols`` if it is at round-off, else None.

    Round-off: below :data:`ROUNDOFF` (1e3 machine epsilons) times the largest magnitude of
    the columns in ``a`` and ``b`` (the scale their subtraction can resolve).
    """
    worst = max((float(np.abs(d).max()) if d.size else 0.0) for d in diffs)
    scale = max(max(float(np.abs(a[c]).max()), float(np.abs(b[c]).max())) for c in cols)
    return worst if worst <= ROUNDOFF * scale else None


def plot_mesh(nom: Nominal, ax=None):
    """The collocation mesh's density (intervals per second) against time, and its history.

    Reads ``nom.meta.mesh`` (``edges``, ``history``; see :class:`ocp.results.nominal.Meta`), so it
    works on a nominal read back from files.  Returns the Figure.
    """
    mesh = nom.meta.mesh
    edges = np.asarray(mesh.get("edges", ()), dtype=float)
    if edges.size < 2:
        raise ValueError("no collocation mesh to plot: the nominal's meta.mesh has no edges "
                         f"(method {nom.meta.method!r})")
    h = np.diff(edges)
    names = [f"{mesh.get('kind', '')} mesh, {h.size} intervals", "one interval per output step"]
    axes, fig, own, _ = _grid(1, 1, ax, _title(nom, "Collocation mesh"), legend_width(names))
    a = axes[0, 0]
    mark_phases(a, nom.phases)
    a.stairs(1.0 / h, edges, color=_COLORS[0], lw=1.5, baseline=None, label=names[0])
    if nom.t.size > 1:
        step = float(np.min(np.diff(nom.t)))
        a.axhline(1.0 / step, color="0.4", lw=0.8, ls=":", label=names[1])
    a.set_yscale("log")
    a.set_ylim(bottom=float(np.min(1.0 / h)) / 5)  # room for the history below the curve
    a.set_ylabel(label("mesh density", "intervals/s"))
    hist = mesh.get("history", [])
    if hist:
        steps = " → ".join(f"{sum(e['intervals'].values())} ({e['worst_residual']:.2g})" for e in hist)
        a.text(0.01, 0.03, f"solves: intervals (worst residual, N or N·m): {steps}", transform=a.transAxes,
               fontsize=8, va="bottom", bbox={"facecolor": "white", "edgecolor": "0.8", "alpha": 0.85})
    legend_outside(a)
    _finish(axes)
    return fig


def write_figures(nom: Nominal, out_dir: str | os.PathLike) -> list[Path]:
    """Write nodes.png, forces.png and, when those columns exist, joints.png and torques.png;
    mesh.png when the nominal has a collocation mesh (:func:`plot_mesh`)."""
    out = Path(out_dir)
    paths = [save(plot_nodes(nom), out / "nodes.png"), save(plot_forces(nom), out / "forces.png")]
    if nom.names("q."):
        paths.append(save(plot_joints(nom), out / "joints.png"))
    if nom.names("tau."):
        paths.append(save(plot_torques(nom), out / "torques.png"))
    if len(nom.meta.mesh.get("edges", ())) > 1:
        paths.append(save(plot_mesh(nom), out / "mesh.png"))
    return paths


def write_comparison_figures(a: Nominal, b: Nominal, out_dir: str | os.PathLike,
                             labels=("book", "collocation")) -> list[Path]:
    """Write overlay_{nodes,forces,joints,torques}.png for the prefixes both nominals have."""
    out = Path(out_dir)
    paths = []
    for prefix, stem in (("Y.", "nodes"), ("F.", "forces"), ("q.", "joints"), ("tau.", "torques")):
        if any(n in b.columns for n in a.names(prefix)):
            paths.append(save(plot_overlay(a, b, prefix, labels), out / f"overlay_{stem}.png"))
    return paths
