"""Helpers every figure module shares: unit labels, line decimation, fixed layouts, legends.

No matplotlib import here at module level (the figure modules import it lazily, and so does
:func:`legend_outside` through the axes it is given).  The rules these helpers keep:

- an axis label is ``quantity (unit)``, the unit written from the nominal's own unit codes
  (``N*m`` → ``N·m``, ``m/s^2`` → ``m/s²``), and time is always :data:`TIME_LABEL`;
- a line is decimated to the pixel columns of its axes before it is drawn (min and max of each
  column, so peaks stay): an 8000-sample series costs what a 1600-point one does;
- a layout is fixed in inches (no constrained or tight layout, which measures every text at
  every draw), with room on the right for a legend outside the data;
- a band or a deviation too small to see at the figure's scale says so in its legend entry.
"""
from __future__ import annotations

import re
import textwrap
from pathlib import Path

import numpy as np

from ocp.results.nominal import atomic_path
from ocp.results.nominal.meta import PRETTY_UNITS

#: The time axis label of every figure.
TIME_LABEL = "t (s)"
#: Pixels per inch of the written PNGs (``savefig(dpi=...)``) and of the figures made here.
DPI = 100
#: Legend font size (points) and the estimate of one character's width at it (inches).
LEGEND_FONTSIZE = 8
_CHAR_IN = 0.0625 * LEGEND_FONTSIZE / 8.0
_HANDLE_IN = 0.6  # line handle, its padding and the gap to the axes, inches

_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def pretty_unit(unit: str) -> str:
    """A unit code of the nominal's files (``N*m/rad``, ``kg*m^2``) as a reader writes it."""
    if unit in PRETTY_UNITS:
        return PRETTY_UNITS[unit]
    text = unit.replace("*", "·")
    return re.sub(r"\^(-?\d+)", lambda m: m.group(1).translate(_SUPERSCRIPT), text)


def label(quantity: str, unit: str) -> str:
    """Axis label ``quantity (unit)``; the one notation of every axis (``F_z (N)``)."""
    return f"{quantity} ({pretty_unit(unit)})"


def decimate(t, y, width_px: int):
    """``(t2, y2)``: the samples of ``y(t)`` a ``width_px``-pixel wide line can show.

    The time span is cut into ``width_px`` equal columns; of each column the samples with the
    least and the largest value are kept (in time order), and the first and last samples of
    the series, so every peak and every column's range stay exactly as drawn from the full
    series.  A series of at most ``4 · width_px`` samples is returned as given.

    Parameters
    ----------
    t : array_like, shape (N,)
        Increasing times.
    y : array_like, shape (N,)
    width_px : int
        Pixel width of the axes the line is drawn in (at least 1).

    Returns
    -------
    t2, y2 : numpy.ndarray
        Views of kept samples (copies), at most ``2 · width_px + 2`` of them.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    keep = kept_samples(t, y, width_px)
    return (t, y) if keep is None else (t[keep], y[keep])


def decimate_band(t, low, high, width_px: int):
    """``(t2, low2, high2)``: a band's samples a ``width_px``-pixel wide fill can show.

    The union of the samples :func:`decimate` keeps of each edge, so both edges keep their
    extremes (the band is drawn on one time grid).
    """
    t, low, high = (np.asarray(a, dtype=float) for a in (t, low, high))
    k_lo, k_hi = kept_samples(t, low, width_px), kept_samples(t, high, width_px)
    if k_lo is None or k_hi is None:
        return t, low, high
    keep = np.union1d(k_lo, k_hi)
    return t[keep], low[keep], high[keep]


def kept_samples(t: np.ndarray, y: np.ndarray, width_px: int) -> np.ndarray | None:
    """Sorted indices :func:`decimate` keeps, or None when it keeps every sample."""
    width_px = max(1, int(width_px))
    if t.size <= 4 * width_px or t[-1] <= t[0]:
        return None
    column = np.minimum(((t - t[0]) / (t[-1] - t[0]) * width_px).astype(np.intp), width_px - 1)
    order = np.lexsort((y, column))          # by column, then by value (NaN last)
    starts = np.flatnonzero(np.r_[True, column[order][1:] != column[order][:-1]])
    ends = np.r_[starts[1:], order.size] - 1
    finite = np.isfinite(y[order])
    # the largest finite value of a column: step back over NaNs at its end
    last_finite = np.maximum.accumulate(np.where(finite, np.arange(order.size), -1))[ends]
    keep = np.concatenate([order[starts], order[np.maximum(last_finite, starts)], [0, t.size - 1]])
    return np.unique(keep)


def legend_width(labels, fontsize: float = LEGEND_FONTSIZE) -> float:
    """Estimated width (inches) of a one-column legend of ``labels`` outside the axes."""
    longest = max((len(str(s)) for s in labels), default=0)
    return _HANDLE_IN + longest * _CHAR_IN * fontsize / LEGEND_FONTSIZE


def legend_outside(ax, handles=None, labels=None, fontsize: float = LEGEND_FONTSIZE):
    """A legend to the right of ``ax``, outside its data area (the figure leaves room for it)."""
    kw = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
          "fontsize": fontsize, "frameon": False}
    if handles is not None:
        return ax.legend(handles=handles, **kw) if labels is None else ax.legend(handles, labels, **kw)
    return ax.legend(**kw)


def fixed_margins(fig, nrows: int, ncols: int, *, left=0.9, right=0.2, bottom=0.6, top=0.55,
                  wgap=1.0, hgap=0.75) -> None:
    """Margins and gaps in inches (room for the tick labels, the axis labels and the title).

    A fixed layout, not matplotlib's constrained one: that one measures every text of every
    axes and takes most of a figure's time.
    """
    w, h = fig.get_size_inches()
    aw = (w - left - right - (ncols - 1) * wgap) / ncols  # one axes' width, inches
    ah = (h - top - bottom - (nrows - 1) * hgap) / nrows
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        wspace=wgap / aw if ncols > 1 else 0.2, hspace=hgap / ah if nrows > 1 else 0.2)


def wrap_title(text: str, width_in: float, fontsize: float = 12.0) -> str:
    """``text`` broken into lines that fit ``width_in`` inches at ``fontsize`` points.

    Kept short by construction: a character of DejaVu Sans is at most about 0.62 em wide on
    average over words, so this errs on the side of an early break.
    """
    chars = max(20, int(width_in * 72.0 / (0.62 * fontsize)))
    return textwrap.fill(text, width=chars, break_on_hyphens=False)


def suptitle(fig, text: str, fontsize: float = 12.0) -> None:
    """The figure's title at a fixed 0.12 in below its top edge (see :func:`wrap_title`)."""
    h = fig.get_size_inches()[1]
    fig.suptitle(text, fontsize=fontsize, y=1.0 - 0.12 / h, va="top")


def title_height(text: str, fontsize: float = 12.0) -> float:
    """Inches a title of ``text`` (its lines) takes, with the 0.12 in above it."""
    return 0.12 + (text.count("\n") + 1) * fontsize * 1.25 / 72.0


def axes_width_px(ax) -> int:
    """Pixel width of ``ax`` in the written PNG (:data:`DPI`)."""
    return max(1, int(round(ax.get_position().width * ax.figure.get_size_inches()[0] * DPI)))


def too_thin(ax, half_width: float, lw_points: float = 1.0) -> bool:
    """True if a band of ``half_width`` (data units) is thinner than a line on ``ax`` now.

    Uses the axes' current y limits (so call it once the curves are drawn) and its height in
    the written PNG.
    """
    lo, hi = ax.get_ylim()
    span = abs(hi - lo)
    if span == 0 or not np.isfinite(half_width):
        return False
    height_in = ax.get_position().height * ax.figure.get_size_inches()[1]
    return 2.0 * abs(half_width) / span * height_in * 72.0 < lw_points


def thin_note(half_width: float, unit: str) -> str:
    """Legend text of a band too thin to see: ``± 3e-09 m: thinner than a line``."""
    return f"± {short_number(half_width)} {pretty_unit(unit)}: thinner than a line"


def short_number(x: float) -> str:
    """One significant digit, exponent without padding: ``3e-9``, ``0.002``, ``1e+3`` → ``1e3``."""
    text = f"{x:.1g}"
    return re.sub(r"e([+-])0*(\d)", lambda m: "e" + ("-" if m.group(1) == "-" else "") + m.group(2), text)


def save(fig, path: Path) -> Path:
    """Write ``fig`` as a PNG to ``path`` atomically (100 dpi, the fixed layouts' unit); return
    ``path``."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    return path
