"""The distributions a campaign draws a parameter from, as inverse CDFs of a point of the unit interval.

A sampler (:mod:`.sampling`) gives one u in (0, 1) per sample and continuous parameter; :meth:`Distribution.value`
maps it through the inverse CDF, so a Sobol or Latin hypercube design in the unit cube becomes a design in the
parameters with the right marginals. ``scale = "relative"`` draws a factor of the nominal value (a +-50 %
uniform is ``low = 0.5, high = 1.5``); ``"absolute"`` draws the value itself (what a nominal of 0 needs).
A ``seed`` parameter (an Integer port of a disturbance FMU) is not a dimension of the design: it is drawn
from the spec's seed, the sample id and the parameter's name alone (:func:`seed_value`).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np
from scipy import stats

KINDS = ("uniform", "normal", "truncnormal", "loguniform", "seed")
SCALES = ("relative", "absolute")
#: Largest seed drawn (FMI Integer is 32-bit signed).
SEED_MAX = 2**31 - 1
#: u is clipped to [U_EPS, 1 - U_EPS] before an unbounded inverse CDF (a scrambled Sobol point may be 0).
U_EPS = 1e-12


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution.

    Attributes:
        kind: One of :data:`KINDS`.
        scale: ``"relative"`` (a factor of the nominal value) or ``"absolute"``; ``""`` for ``seed``.
        low, high: Bounds of ``uniform``, ``loguniform`` and ``truncnormal`` (factors if relative).
        mean, sd: Mean and standard deviation of ``normal`` and ``truncnormal`` (of the factor if relative).
    """

    kind: str
    scale: str = "absolute"
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    sd: float | None = None

    @property
    def continuous(self) -> bool:
        """True if the parameter is a dimension of the sampling design (everything but ``seed``)."""
        return self.kind != "seed"

    def draw(self, u: float) -> float:
        """The drawn number (a factor if relative) for u in (0, 1): the inverse CDF at u."""
        if self.kind == "uniform":
            return float(self.low + u * (self.high - self.low))  # type: ignore[operator]
        if self.kind == "loguniform":
            lo, hi = math.log(self.low), math.log(self.high)  # type: ignore[arg-type]
            return float(math.exp(lo + u * (hi - lo)))
        u = min(max(u, U_EPS), 1.0 - U_EPS)
        if self.kind == "normal":
            return float(self.mean + self.sd * stats.norm.ppf(u))  # type: ignore[operator]
        if self.kind == "truncnormal":
            a = (self.low - self.mean) / self.sd  # type: ignore[operator]
            b = (self.high - self.mean) / self.sd  # type: ignore[operator]
            x = float(stats.truncnorm.ppf(u, a, b, loc=self.mean, scale=self.sd))
            return min(max(x, self.low), self.high)  # type: ignore[type-var]
        raise ValueError(f"distribution {self.kind!r} has no inverse CDF")

    def centre(self) -> float:
        """The number (a factor if relative) the campaign's nominal run flies: the centre of the distribution.

        The midpoint of a uniform range, the geometric midpoint of a log-uniform one (its median), the spec's
        ``mean`` of a normal or truncated normal (inside [low, high], :func:`.spec.parse_spec` checks): so the
        nominal run lies inside what the samples cover, whatever the model's own value (a Dryden W20 of
        7.72 m/s against samples of 0.3-2.5 m/s).
        """
        if self.kind == "uniform":
            return 0.5 * (self.low + self.high)  # type: ignore[operator]
        if self.kind == "loguniform":
            return math.sqrt(self.low * self.high)  # type: ignore[operator]
        if self.kind in ("normal", "truncnormal"):
            return float(self.mean)  # type: ignore[arg-type]
        raise ValueError(f"distribution {self.kind!r} has no centre")

    def centre_rule(self) -> str:
        """How :meth:`centre` is taken, in words (the report's table of the nominal run)."""
        return {
            "uniform": "midpoint of [low, high]",
            "loguniform": "geometric midpoint of [low, high]",
            "normal": "mean",
            "truncnormal": "mean",
        }.get(self.kind, "the model's own value")

    def value(self, u: float, nominal: float) -> float:
        """The parameter value for u: :meth:`draw`, times ``nominal`` if relative."""
        x = self.draw(u)
        return nominal * x if self.scale == "relative" else x

    def support(self, nominal: float) -> tuple[float, float]:
        """Closed range of the values this distribution can give (infinite for ``normal``)."""
        if self.kind == "normal":
            lo, hi = -math.inf, math.inf
        else:
            lo, hi = float(self.low), float(self.high)  # type: ignore[arg-type]
        if self.scale != "relative":
            return lo, hi
        if nominal == 0:
            return 0.0, 0.0
        ends = (nominal * lo, nominal * hi)
        return min(ends), max(ends)


def seed_value(campaign_seed: int, sample_id: int, name: str) -> int:
    """The seed of a disturbance FMU for one sample: a function of the spec's seed, the sample id and the name only.

    numpy's SeedSequence hashes (campaign seed, sample id, CRC-32 of the name) into a well-mixed 32-bit word, so
    two samples, or two seeded FMUs of one sample, never share a stream by construction of the ids.
    """
    seq = np.random.SeedSequence(entropy=campaign_seed, spawn_key=(sample_id + 1, zlib.crc32(name.encode())))
    return int(seq.generate_state(1, dtype=np.uint32)[0] % SEED_MAX) + 1
