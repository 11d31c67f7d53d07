"""Readable ticks on the campaign figures' log axes: a few labelled major ticks, unlabelled minor ones.

Matplotlib labels the minor ticks of a log axis that spans less than about a decade (2x10^1, 3x10^1, ... on a
peak thrust of 21-30 N), and those labels ran into each other. :func:`set_log_ticks` chooses at most
``max_labels`` major ticks inside the limits, the finest of: 1-2-5 of each decade, each decade, every k-th
decade; an axis holding fewer than two of those gets evenly spaced round numbers instead (21, 24, 27, 30).
Minor ticks keep their marks but no label.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axis import Axis
from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, MaxNLocator, NullFormatter

#: Most labelled ticks on a log axis (a 5-inch axis holds 6 labels of 5 characters with room between them).
MAX_LABELS = 6


def _round_numbers(lo: float, hi: float, max_labels: int) -> list[float]:
    """Evenly spaced round numbers in [lo, hi] (MaxNLocator's 1-2-2.5-5 steps): the most, up to ``max_labels``."""
    for n in range(max_labels, 1, -1):
        ticks = MaxNLocator(nbins=n, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
        inside = [float(t) for t in ticks if lo <= t <= hi and t > 0]
        if len(inside) <= max_labels:
            return inside
    return []


def log_tick_values(lo: float, hi: float, max_labels: int = MAX_LABELS) -> list[float]:
    """The major ticks of a log axis from ``lo`` to ``hi`` (0 < lo < hi): at most ``max_labels``, at least two."""
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"log axis limits must satisfy 0 < lo < hi < inf, not [{lo!r}, {hi!r}]")
    k0, k1 = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    decades = {k: 10.0**k for k in range(k0, min(k1, 308) + 1)}  # 1e309 overflows
    fine = [t for t in (m * d for d in decades.values() for m in (1.0, 2.0, 5.0)) if lo <= t <= hi]
    if len(fine) < 3:  # about a decade or less: round numbers read better than 1-2-5
        even = _round_numbers(lo, hi, max_labels - 1)
        best = even if len(even) >= max(3, len(fine)) else fine
        return best if len(best) >= 2 else [lo, hi]
    if len(fine) <= max_labels:
        return fine
    for every in (1, 2, 3, 5, 10, 20, 25, 50, 100, 200, 500):  # more than two decades: every decade, then every k-th
        ticks = [d for k, d in decades.items() if k % every == 0 and lo <= d <= hi]
        if len(ticks) <= max_labels:
            return ticks if len(ticks) >= 2 else [lo, hi]
    return [lo, hi]  # pragma: no cover - a double spans 632 decades: 200 a tick


#: Tick values written as plain decimals; an axis with a tick outside writes every tick as a power of ten.
PLAIN = (1e-3, 1e4)


def tick_label(value: float, plain: bool | None = None) -> str:
    """A short label: ``0.05``, ``22.5``, ``1000`` (``plain``), else ``10^6`` or ``2x10^-5`` in mathtext;
    ``plain`` None: plain within :data:`PLAIN`."""
    if plain or (plain is None and PLAIN[0] <= value < PLAIN[1]):
        return f"{value:.4g}"
    k = math.floor(math.log10(value))
    if not -308 <= k <= 308:  # 10^k is not a normal double
        return f"{value:.3g}"
    mantissa = float(f"{value / 10.0**k:.3g}")
    if mantissa >= 10.0:  # 9.9996e5 rounds up to the next decade
        mantissa, k = mantissa / 10.0, k + 1
    return f"$10^{{{k}}}$" if mantissa == 1.0 else f"${mantissa:g}\\times10^{{{k}}}$"


def set_log_ticks(axis: Axis, lo: float, hi: float, max_labels: int = MAX_LABELS) -> None:
    """Limits ``[lo, hi]`` on a log ``axis`` (``ax.xaxis`` or ``ax.yaxis``) with :func:`log_tick_values` labelled,
    all in one style (plain decimals if every tick is within :data:`PLAIN`, else powers of ten)."""
    ticks = log_tick_values(lo, hi, max_labels)
    plain = all(PLAIN[0] <= t < PLAIN[1] for t in ticks)
    axis.set_major_locator(FixedLocator(ticks))
    axis.set_major_formatter(FuncFormatter(lambda v, _pos: tick_label(v, plain) if v > 0 else ""))
    axis.set_minor_locator(LogLocator(base=10.0, subs=tuple(np.arange(2, 10, dtype=float)), numticks=100))
    axis.set_minor_formatter(NullFormatter())
    if axis.axis_name == "x":
        axis.axes.set_xlim(lo, hi)
    else:
        axis.axes.set_ylim(lo, hi)
