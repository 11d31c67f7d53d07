"""Campaign statistics against known values: Wilson's interval, the bound's verdict, quantiles, ranks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from cosim.campaign.stats import (
    Z95,
    ecdf,
    kept_bound,
    mcnemar_exact,
    quantiles,
    spearman,
    strongest_pair,
    violation,
    wilson_interval,
)


def test_wilson_interval_against_a_hand_computed_value() -> None:
    # k = 5, n = 20: p = 0.25, z^2 = 3.841459; 1 + z^2/n = 1.192073; center = (0.25 + 0.0960365) / 1.192073
    # = 0.290281; half = 1.959964 / 1.192073 * sqrt(0.25 * 0.75 / 20 + 3.841459 / 1600) = 1.644164 * 0.108517
    # = 0.178420: [0.111862, 0.468701].
    lo, hi = wilson_interval(5, 20)
    assert lo == pytest.approx(0.111862, abs=1e-6) and hi == pytest.approx(0.468701, abs=1e-6)


@pytest.mark.parametrize(("k", "n"), [(0, 1), (0, 10), (3, 10), (10, 10), (1, 256), (200, 256)])
def test_wilson_interval_matches_scipy_and_its_closed_forms(k: int, n: int) -> None:
    lo, hi = wilson_interval(k, n)
    ref = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert lo == pytest.approx(ref.low, abs=1e-12) and hi == pytest.approx(ref.high, abs=1e-12)
    if k == 0:  # no violation seen: [0, z^2 / (n + z^2)]
        assert lo == 0.0 and hi == pytest.approx(Z95**2 / (n + Z95**2), rel=1e-12)
    if k == n:
        assert hi == 1.0 and lo == pytest.approx(n / (n + Z95**2), rel=1e-12)
    assert lo <= k / n <= hi


def test_wilson_rejects_impossible_counts() -> None:
    with pytest.raises(ValueError):
        wilson_interval(0, 0)
    with pytest.raises(ValueError):
        wilson_interval(4, 3)


def test_a_run_keeps_its_bound_only_if_it_completed_below_it() -> None:
    completed = [True, True, False, False, True]
    violated = [False, True, False, True, None]  # the last has no bound (PDController)
    assert np.array_equal(kept_bound(completed, violated), [1.0, 0.0, 0.0, 0.0, np.nan], equal_nan=True)
    v = violation(completed, violated)
    assert (v.k, v.n) == (3, 4) and v.p == 0.75
    assert (v.low, v.high) == wilson_interval(3, 4)
    assert violation([True, True], [None, None]) is None


def test_quantiles_ecdf_and_spearman_on_known_data() -> None:
    assert quantiles([1.0, 2.0, 3.0, 4.0, 5.0], (0.0, 0.5, 1.0)) == [1.0, 3.0, 5.0]
    assert quantiles([None, float("nan"), 2.0], (0.5,)) == [2.0]
    assert quantiles([None], (0.5,)) == [None]
    x, f = ecdf([3.0, 1.0, None, 2.0])
    assert list(x) == [1.0, 2.0, 3.0] and list(f) == pytest.approx([1 / 3, 2 / 3, 1.0])
    t = np.linspace(0.1, 2.0, 20)
    rho, p = spearman(t, np.exp(3 * t))  # any increasing function: rho = 1
    assert rho == pytest.approx(1.0) and p < 1e-10
    rho, _ = spearman(t, -(t**3))
    assert rho == pytest.approx(-1.0)
    assert spearman(t, np.ones_like(t)) == (None, None)  # a constant has no ranks
    rho, _ = spearman([1.0, 2.0, 3.0, 4.0], [1.0, 3.0, 2.0, 4.0])
    assert math.isclose(rho, 1 - 6 * 2 / (4 * 15))  # 1 - 6 sum d^2 / (n (n^2 - 1)), sum d^2 = 2


def test_strongest_pair_finds_the_correlated_inputs() -> None:
    t = np.linspace(0.0, 1.0, 16)
    rng = np.random.default_rng(0)
    columns = {"a": rng.permutation(t), "b": t, "c": np.sqrt(t) + 3.0}  # c is a monotone function of b
    a, b, rho = strongest_pair(columns)
    assert (a, b) == ("b", "c") and rho == pytest.approx(1.0)
    assert strongest_pair({"a": t}) is None


def test_mcnemar_exact_against_its_binomial_closed_form_and_scipy() -> None:
    assert mcnemar_exact(10, 0) == pytest.approx(2 * 0.5**10)  # all 10 discordant pairs one way
    assert mcnemar_exact(0, 0) == 1.0 and mcnemar_exact(3, 3) == 1.0
    assert mcnemar_exact(2, 7) == mcnemar_exact(7, 2)  # two-sided
    for b, c in ((2, 7), (5, 20), (40, 55)):
        assert mcnemar_exact(b, c) == pytest.approx(stats.binomtest(min(b, c), b + c, 0.5).pvalue, rel=1e-12)
    with pytest.raises(ValueError, match="discordant pairs"):
        mcnemar_exact(-1, 2)
