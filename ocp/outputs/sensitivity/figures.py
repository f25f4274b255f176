'''Band figures: the nominal's forces and torques with their first-order bands ``± δp · ∂/∂p``.

Drawn as :mod:`ocp.outputs.plots` draws (fixed inch layout, decimated lines, units on every axis,
legends outside the data); a band thinner than a line at its axes' scale says so in its own
legend entry, so a reader does not take "no band" for "no effect".
'''
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ocp.results.nominal import atomic_path
from ocp.outputs.plot_layout import (
    TIME_LABEL,
    axes_width_px,
    decimate,
    decimate_band,
    fixed_margins,
    label,
    legend_outside,
    legend_width,
    pretty_unit,
    suptitle,
    thin_note,
    title_height,
    too_thin,
    wrap_title,
)
from ocp.outputs.sensitivity import Sensitivity

BAND_LABEL = "± δp·∂/∂p"
_LEFT, _RIGHT, _BOTTOM, _HGAP, _PHASE_NAMES = 1.3, 0.25, 0.6, 0.2, 0.3


def _slug(path: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", path).strip("_")


def band_figure(nominal, sens: Sensitivity, j: int):
    """Figure of every contact-force and torque column with its band for parameter ``j``.

    One axes per column (so one unit per axes); the band's legend entry is
    :data:`BAND_LABEL`, or on an axes where the band is thinner than a line,
    ``± 3e-9 N: thinner than a line`` (:func:`ocp.outputs.plot_layout.thin_note`).
    """
    from matplotlib.figure import Figure

    from ocp.outputs.plots import mark_phases

    cols = [c for c in sens.columns if c.startswith("F.") or c.startswith("tau.")]
    cols = [c for c in cols if c in nominal.columns]
    p, dp = sens.parameters.items[j], sens.delta[j]
    unit = pretty_unit(p.unit)
    legend_w = legend_width(["nominal", thin_note(3e-9, "N*m/rad")])
    width = 9.0 + legend_w
    text = wrap_title(f"First-order band for {p.path} = {p.value:.6g} ± {dp:.3g} {unit} ({sens.method})",
                      width - 0.4, fontsize=10)
    top = title_height(text, 10) + _PHASE_NAMES
    fig = Figure(figsize=(width, top + _BOTTOM + 1.6 * max(1, len(cols))), dpi=100)
    fixed_margins(fig, max(1, len(cols)), 1, left=_LEFT, right=_RIGHT + legend_w, bottom=_BOTTOM,
                  top=top, hgap=_HGAP)
    suptitle(fig, text, fontsize=10)
    axes = fig.subplots(len(cols), 1, sharex=True, squeeze=False)[:, 0] if cols else []
    for i, (ax, c) in enumerate(zip(axes, cols)):
        y, dy = np.asarray(nominal[c]), np.abs(sens.columns[c][:, j] * dp)
        px = axes_width_px(ax)
        band = ax.fill_between(*decimate_band(sens.t, y - dy, y + dy, px), color="tab:orange", alpha=0.35,
                               linewidth=0, label=BAND_LABEL)
        ax.plot(*decimate(sens.t, y, px), color="tab:blue", linewidth=1.0, label="nominal")
        ax.set_ylabel(label(c, sens.units[c]), fontsize=8)
        mark_phases(ax, nominal.phases, names=i == 0)
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.margins(x=0)
        worst = float(dy.max()) if dy.size else 0.0
        if too_thin(ax, worst):
            band.set_label(thin_note(worst, sens.units[c]))
            legend_outside(ax)
        elif i == 0:
            legend_outside(ax)
    if cols:
        axes[-1].set_xlabel(TIME_LABEL)
    return fig


def write_band_figures(nominal, sens: Sensitivity, folder) -> list[Path]:
    """``sensitivity_<parameter>.png`` per parameter."""
    out = []
    for j, p in enumerate(sens.parameters.items):
        path = Path(folder) / f"sensitivity_{_slug(p.path)}.png"
        with atomic_path(path) as tmp:
            band_figure(nominal, sens, j).savefig(tmp, format="png", dpi=100)
        out.append(path)
    return out
