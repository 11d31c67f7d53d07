"""Statistics of a campaign's table: the bound's violation probability, quantiles, ECDFs, rank correlations.

A run *keeps its bound* if it reached its stop time and e^T M e stayed below the bound at every recorded
point (``completed`` and ``bound_violated`` False): that is the paper's claim over the horizon. Every other
run with a bound counts as a violation (a run that stopped early has no bound over the horizon).
Runs of a controller without e^T M e (PDController) have no bound: their probability is not defined.

The 95 % confidence interval of a binomial proportion is Wilson's score interval (E. B. Wilson, "Probable
inference, the law of succession, and statistical inference", JASA 22 (1927) 209-212):

    center = (p + z^2 / (2 n)) / (1 + z^2 / n),
    half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2)),

with p = k / n and z the 97.5 % point of the standard normal. Unlike the Wald interval it stays inside
[0, 1] and is not empty for k = 0 or k = n (then [0, z^2 / (n + z^2)] and its mirror).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

#: z of a two-sided 95 % interval: the 0.975 quantile of N(0, 1).
Z95 = 1.959963984540054
#: Metrics whose quantiles the report gives.
QUANTILE_METRICS = ("bound_ratio_max", "L2_error", "Linf_error", "L2_position", "min_altitude", "peak_thrust")
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson's score interval for k successes in n trials (see the module docstring)."""
    if n <= 0:
        raise ValueError("a proportion needs n >= 1 trials")
    if not 0 <= k <= n:
        raise ValueError(f"k = {k} successes must be in [0, n = {n}]")
    p = k / n
    denom = 1.0 + z * z / n
    center = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # The closed forms at the ends (k = 0: lower 0; k = n: upper 1), exact rather than 1 - 1e-16.
    return (0.0 if k == 0 else max(0.0, center - half)), (1.0 if k == n else min(1.0, center + half))


def kept_bound(completed: Sequence[bool], violated: Sequence[object]) -> np.ndarray:
    """Per run: 1.0 if it kept its bound, 0.0 if not, NaN if it has no bound (``violated`` is None)."""
    out = np.full(len(completed), np.nan)
    for i, (c, v) in enumerate(zip(completed, violated, strict=True)):
        if v is None or (isinstance(v, float) and math.isnan(v)):
            continue
        out[i] = 1.0 if (bool(c) and not bool(v)) else 0.0
    return out


@dataclass(frozen=True)
class Violation:
    """P(bound violated) of one law: k violations out of n runs with a bound, and its Wilson 95 % interval."""

    k: int
    n: int
    low: float
    high: float

    @property
    def p(self) -> float:
        return self.k / self.n


def violation(completed: Sequence[bool], violated: Sequence[object]) -> Violation | None:
    """The violation probability of a set of runs, or None if none of them has a bound."""
    kept = kept_bound(completed, violated)
    has = ~np.isnan(kept)
    n = int(has.sum())
    if n == 0:
        return None
    k = int(n - kept[has].sum())
    lo, hi = wilson_interval(k, n)
    return Violation(k, n, lo, hi)


def quantiles(values: Sequence[float], qs: Sequence[float] = QUANTILES) -> list[float | None]:
    """Quantiles of the finite values (linear interpolation, numpy's default), None where there are none."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return [None] * len(qs)
    return [float(x) for x in np.quantile(v, qs)]


def ecdf(values: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """The empirical CDF of the finite values: sorted x and F(x) = i / n at each."""
    v = np.sort(np.asarray([x for x in values if x is not None], dtype=float))
    v = v[np.isfinite(v)]
    return v, np.arange(1, v.size + 1) / max(v.size, 1)


def spearman(x: Sequence[float], y: Sequence[float]) -> tuple[float | None, float | None]:
    """Spearman's rank correlation of the pairs where both are finite, and its p-value (None if undefined)."""
    a = np.asarray(x, dtype=float)
    b = np.asarray([np.nan if v is None else v for v in y], dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3 or np.ptp(a[ok]) == 0 or np.ptp(b[ok]) == 0:
        return None, None
    res = stats.spearmanr(a[ok], b[ok])
    return float(res.statistic), float(res.pvalue)


def strongest_pair(columns: dict[str, Sequence[float]]) -> tuple[str, str, float] | None:
    """The two sampled parameters whose values are the most rank-correlated (|Spearman|), and their rho.

    A design of few points in many dimensions can correlate two inputs (the first 16 points of a scrambled
    Sobol' sequence in 10 dimensions did, at 0.94): the bound ratio's correlation with either then cannot
    tell them apart. None for fewer than two parameters.
    """
    names = list(columns)
    best: tuple[str, str, float] | None = None
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            rho, _ = spearman(columns[a], columns[b])
            if rho is not None and (best is None or abs(rho) > abs(best[2])):
                best = (a, b, rho)
    return best


def mcnemar_exact(only_first: int, only_second: int) -> float:
    """Two-sided exact McNemar p-value for paired yes/no outcomes: ``only_first`` pairs where the event happened
    in the first condition only, ``only_second`` in the second only (the concordant pairs do not enter).

    Under the null (the condition does not change the chance of the event) each discordant pair falls either way
    with probability 1/2: p = min(1, 2 P[Binomial(b + c, 1/2) <= min(b, c)]) (McNemar, Psychometrika 12, 1947;
    the exact binomial form). 1.0 when there is no discordant pair.
    """
    if only_first < 0 or only_second < 0:
        raise ValueError(f"discordant pairs = ({only_first}, {only_second}): counts must be >= 0")
    n = only_first + only_second
    if n == 0:
        return 1.0
    return float(min(1.0, 2.0 * stats.binom.cdf(min(only_first, only_second), n, 0.5)))
