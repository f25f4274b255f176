"""Band figures: the nominal's forces and torques with their first-order bands ``± δp · ∂/∂p``."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..nominal import atomic_path
from ..nominal.meta import PRETTY_UNITS
from . import Sensitivity


def _slug(path: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", path).strip("_")


def band_figure(nominal, sens: Sensitivity, j: int):
    """Figure of every contact-force and torque column with its band for parameter ``j``."""
    from matplotlib.figure import Figure

    from ..plots import mark_phases

    cols = [c for c in sens.columns if c.startswith("F.") or c.startswith("tau.")]
    cols = [c for c in cols if c in nominal.columns]
    p, dp = sens.parameters.items[j], sens.delta[j]
    fig = Figure(figsize=(9.0, max(2.0, 1.6 * len(cols))), layout="constrained")
    axes = fig.subplots(len(cols), 1, sharex=True, squeeze=False)[:, 0] if cols else []
    for ax, c in zip(axes, cols):
        y, dy = np.asarray(nominal[c]), sens.columns[c][:, j] * dp
        ax.fill_between(sens.t, y - np.abs(dy), y + np.abs(dy), color="tab:orange", alpha=0.35, linewidth=0,
                        label="± δp·∂/∂p")
        ax.plot(sens.t, y, color="tab:blue", linewidth=1.0, label="nominal")
        ax.set_ylabel(f"{c} [{PRETTY_UNITS.get(sens.units[c], sens.units[c])}]", fontsize=8)
        mark_phases(ax, nominal.phases, names=ax is axes[0])
    if cols:
        axes[0].legend(loc="upper right", fontsize=7)
        axes[-1].set_xlabel("t [s]")
    unit = PRETTY_UNITS.get(p.unit, p.unit)
    fig.suptitle(f"First-order band for {p.path} = {p.value:.6g} ± {dp:.3g} {unit} ({sens.method})", fontsize=10)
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
