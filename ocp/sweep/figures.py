"""Figures of a sweep: each figure of merit against each swept parameter, the torque envelope.

matplotlib is imported lazily, inside the functions, and only through ``Figure`` objects (no
pyplot state, rcParams untouched), as in :mod:`ocp.plots`; every function returns the figure.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from ..runfolder import atomic_path
from .table import Envelope

_UNITS = {"max_tau": "N or N·m", "tau_ratio": "1", "max_F": "N", "min_squeeze": "N",
          "max_deviation": "m"}


def _merit_columns(rows: list[dict], params: list[str]) -> list[str]:
    from .table import FIXED, SERIES

    keys = sorted({k for r in rows for k in r} - set(FIXED) - set(params) - set(SERIES))
    return [k for k in keys if any(isinstance(r.get(k), (int, float)) and r.get(k) is not None for r in rows)]


def _fixed_margins(fig, nrows: int, ncols: int, *, left=0.9, right=0.2, bottom=0.6, top=0.55,
                   wgap=1.0, hgap=0.75) -> None:
    """Margins and gaps in inches (room for the tick labels, the axis labels and the title).

    A fixed layout, not matplotlib's constrained one: that one measures every text of every
    axes and takes most of a sweep's figure time (about 0.8 s of 1.6 s on 11 axes).
    """
    w, h = fig.get_size_inches()
    aw = (w - left - right - (ncols - 1) * wgap) / ncols  # one axes' width, inches
    ah = (h - top - bottom - (nrows - 1) * hgap) / nrows
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        wspace=wgap / aw, hspace=hgap / ah)


def plot_merit(rows: list[dict], param: str, params: list[str]):
    """Every figure of merit of the solved rows against the swept ``param`` (one axes each)."""
    from matplotlib.figure import Figure

    solved = [r for r in rows if r.get("status") == "solved"]
    names = _merit_columns(solved, params)
    ncols = min(3, max(1, len(names)))
    nrows = max(1, math.ceil(len(names) / ncols))
    fig = Figure(figsize=(4.2 * ncols, 3.0 * nrows))
    _fixed_margins(fig, nrows, ncols)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, name in zip(axes, names):
        pts = sorted((r[param], r[name]) for r in solved if r.get(name) is not None)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "o", ms=3)
        ax.set_xlabel(param)
        ax.set_ylabel(f"{name} ({_UNITS.get(name.split('.')[0], '')})")
        ax.grid(True, alpha=0.3)
    for ax in axes[len(names):]:
        ax.set_visible(False)
    fig.suptitle(f"Figures of merit against {param} ({len(solved)} solved variants)")
    return fig


def plot_envelope(env: Envelope):
    """Min and max of every torque column over the sweep, against time (s)."""
    from matplotlib.figure import Figure

    names = sorted(env.low)
    fig = Figure(figsize=(9.0, 2.6 * max(1, len(names))))
    _fixed_margins(fig, max(1, len(names)), 1, hgap=0.25)  # shared x: tick labels on the last axes only
    axes = fig.subplots(max(1, len(names)), 1, squeeze=False, sharex=True).ravel()
    for ax, name in zip(axes, names):
        ax.fill_between(env.t, env.low[name], env.high[name], alpha=0.35, label="min–max over the sweep")
        ax.plot(env.t, env.low[name], lw=0.8)
        ax.plot(env.t, env.high[name], lw=0.8)
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    axes[0].legend(loc="best", fontsize="small")
    fig.suptitle(f"Torque envelope over {len(env.keys)} solved variants")
    return fig


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    return path


def write_figures(folder: str | os.PathLike, rows: list[dict], params: list[str],
                  env: Envelope) -> list[Path]:
    """``merit_<param>.png`` for every swept parameter and ``envelope.png``; the paths."""
    folder = Path(folder)
    out = []
    if any(r.get("status") == "solved" for r in rows):
        for p in params:
            safe = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in p)
            out.append(_save(plot_merit(rows, p, params), folder / f"merit_{safe}.png"))
    if env.t is not None and env.low and not env.mixed:
        out.append(_save(plot_envelope(env), folder / "envelope.png"))
    return out
