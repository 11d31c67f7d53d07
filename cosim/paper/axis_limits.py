"""Axis limits for runs that may have stopped early: fit the completed runs and the approach of the others.

A run that diverges before it stops would, left to matplotlib's autoscale, set the range of every
axis it appears on (classical MRAC of Sec. V.A reaches M_y = 9.5e8 N m in its last step, MRAC-PP
stays within 0.5 N m). The limits here cover

- the *basis*: reference signals, constant lines and every completed run, always in full (when no
  run completed, the approach of the one that lasted longest joins it: :func:`kept_values`);
- the *approach* of each stopped run (:func:`approach_mask`): its samples before the first of
  (a) its first non-finite sample, (b) its final blow-up (:func:`approach_length`), and (c) its
  first exit from the band around the basis (:func:`band`), inside which a stopped run may widen
  the axis: :data:`BAND_SPANS` spans of the basis on either side (linear axis, so the basis keeps
  at least a third of the height), :data:`BAND_DECADES` decades (log axis).

Where a stopped run then leaves the limits, :func:`leave_index` says at which sample. Pure numpy:
no matplotlib here.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence

import numpy as np

#: A final stretch of samples that widens a run's range by this factor is a blow-up ...
BLOWUP_FACTOR = 4.0
#: ... when it holds at most this fraction of the samples (and at least 2 samples count as few);
BLOWUP_FRACTION = 0.02
#: a blow-up of several such stretches holds at most this fraction of the samples in all.
BLOWUP_TOTAL = 0.1
#: Linear axis: a stopped run may widen the axis by this many spans of the basis on each side.
BAND_SPANS = 1.0
#: Log axis: a stopped run may widen the axis by this many decades on each side of the basis.
BAND_DECADES = 3.0
#: Log axis: at most this many decades between the limits (a run starting from 0 reaches 1e-18).
MAX_DECADES = 10.0
#: Margin on each side, as a fraction of the data span (matplotlib's default margin).
MARGIN = 0.05

Limits = tuple[float, float]


def _values(y: np.ndarray, log: bool) -> np.ndarray:
    """``y`` as floats on the axis' scale: log10 of the positive values (NaN elsewhere) on a log axis."""
    y = np.asarray(y, dtype=float)
    if not log:
        return y
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(y > 0, np.log10(np.where(y > 0, y, 1.0)), np.nan)


def approach_length(y: np.ndarray, log: bool = False, factor: float = BLOWUP_FACTOR) -> int:
    """Number of leading samples of a stopped run's signal ``y`` that come before its final blow-up.

    The samples from the first non-finite one on are left out. Then the blow-up is peeled off the
    end, one jump at a time: with ``R`` the range (max - min) of the samples kept so far, the final
    stretch that starts at the first sample where the running range reaches ``R / factor`` is a
    blow-up if it holds few samples (at most max(2, :data:`BLOWUP_FRACTION` of them)); it is dropped
    and the rest examined again, until the blow-up would hold more than :data:`BLOWUP_TOTAL` of the
    samples (a signal that grows by ``factor`` every few samples from 1e-42 has no scale of its
    own: it keeps its first 90 %). A smooth signal (a ramp, an oscillation, an exponential slower
    than ``factor`` per few samples) loses nothing. On a log axis the range is in decades.
    """
    raw = np.asarray(y, dtype=float)
    bad = np.flatnonzero(~np.isfinite(raw))
    n = int(bad[0]) if bad.size else raw.size
    v = _values(raw[:n], log)
    floor = n - max(2, math.floor(BLOWUP_TOTAL * n))
    while n > 2:
        running = np.fmax.accumulate(v[:n]) - np.fmin.accumulate(v[:n])
        total = float(np.nanmax(running)) if np.isfinite(running).any() else 0.0
        if total <= 0.0:
            break
        start = int(np.argmax(np.nan_to_num(running, nan=0.0) >= total / factor))
        if n - start > max(2, math.ceil(BLOWUP_FRACTION * n)) or start < floor:
            break
        n = start
    return n


def span(values: Sequence[np.ndarray], log: bool = False) -> Limits | None:
    """Min and max of the finite values on the axis' scale (log10 on a log axis, at most
    :data:`MAX_DECADES` apart: the max sets the top); None if there is none."""
    v = np.concatenate([np.ravel(_values(a, log)) for a in values]) if values else np.zeros(0)
    v = v[np.isfinite(v)]
    if not v.size:
        return None
    lo, hi = float(v.min()), float(v.max())
    return (max(lo, hi - MAX_DECADES), hi) if log else (lo, hi)


def _width(lo: float, hi: float) -> float | None:
    """``hi - lo``, or None when it is rounding noise (a constant recorded as 19.62 and 19.619999999999997)."""
    return hi - lo if hi - lo > 1e-9 * max(abs(lo), abs(hi)) else None


def band(basis: Sequence[np.ndarray], log: bool = False) -> Limits | None:
    """The range, on the axis' scale, inside which a stopped run may widen the axis; None without a basis."""
    s = span(basis, log)
    if s is None:
        return None
    lo, hi = s
    if log:
        return lo - BAND_DECADES, hi + BAND_DECADES
    width = _width(lo, hi) or max(abs(hi), 1.0)
    return lo - BAND_SPANS * width, hi + BAND_SPANS * width


def approach_mask(y: np.ndarray, allowed: Limits | None, log: bool = False) -> np.ndarray:
    """Boolean mask of the approach of a stopped run's signal (see the module docstring)."""
    raw = np.asarray(y, dtype=float)
    n = approach_length(raw, log)
    if allowed is not None:
        v = _values(raw[:n], log)
        outside = np.flatnonzero((v < allowed[0]) | (v > allowed[1]))
        if outside.size:
            n = int(outside[0])
    mask = np.zeros(raw.size, bool)
    mask[:n] = True
    return mask


def kept_values(
    basis: Sequence[np.ndarray], stopped: Sequence[np.ndarray], lead: Collection[int] = (), log: bool = False
) -> list[np.ndarray]:
    """What the limits cover: the basis in full, the approach of the ``lead`` stopped curves (indices
    into ``stopped``; they join the basis: the longest run when none completed), and the approach,
    within the :func:`band` around that basis, of every other stopped curve."""
    base = list(basis) + [y[approach_mask(y, None, log)] for k, y in enumerate(stopped) if k in lead]
    allowed = band(base, log)
    return base + [y[approach_mask(y, allowed, log)] for k, y in enumerate(stopped) if k not in lead]


def fit(kept: Sequence[np.ndarray], log: bool = False) -> Limits | None:
    """Axis limits (data units) covering ``kept`` with a :data:`MARGIN`; at most :data:`MAX_DECADES` on a log axis."""
    s = span(kept, log)
    if s is None:
        return None
    lo, hi = s
    width = _width(lo, hi)
    pad = MARGIN * width if width else (0.5 if log else max(abs(hi), 1.0) * MARGIN)
    lo, hi = lo - pad, hi + pad
    return (10.0**lo, 10.0**hi) if log else (lo, hi)


def leave_index(y: np.ndarray, limits: Limits, log: bool = False) -> tuple[int, int] | None:
    """First sample of ``y`` outside ``limits`` and its side (+1 above, -1 below); None if it stays inside.

    On a log axis only an exit at the top counts (values at or below the bottom are small, not lost).
    A NaN is neither in nor out; +-inf are out.
    """
    y = np.asarray(y, dtype=float)
    lo, hi = limits
    above = y > hi
    below = np.zeros(y.size, bool) if log else y < lo
    out = np.flatnonzero(above | below)
    if not out.size:
        return None
    i = int(out[0])
    return i, (1 if above[i] else -1)


__all__ = [
    "BAND_DECADES",
    "BAND_SPANS",
    "BLOWUP_FACTOR",
    "MAX_DECADES",
    "approach_length",
    "approach_mask",
    "band",
    "fit",
    "kept_values",
    "leave_index",
    "span",
]
