"""The campaign's samples: a design in the unit cube from the spec's seed, mapped through each distribution.

Every number depends only on (seed, sampler, number of samples, parameters): never on the workers or on the
order in which tasks finish (docs/design.md section 11). ``sobol`` is scipy's scrambled Sobol' sequence (its first ``n``
points: a power of two keeps its balance properties), ``lhs`` scipy's Latin hypercube, ``random`` independent
uniforms per sample from ``SeedSequence(seed, sample id)``, so a sample's values do not depend on ``n``.
The nominal run (:func:`nominal_values`) flies each continuous parameter at the centre of its distribution.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from .distributions import seed_value
from .spec import CampaignSpec

#: The sample id of the nominal run of each law (each sampled parameter at its distribution's centre).
NOMINAL_ID = -1


@dataclass(frozen=True)
class Sample:
    """One sample: its id and the value of every sampled parameter (floats, ints for seeds)."""

    sample_id: int
    values: dict[str, float | int]


def _qmc_engine(cls: type, d: int, seed: int) -> qmc.QMCEngine:
    rng = np.random.default_rng(seed)
    try:
        return cls(d, scramble=True, rng=rng)
    except TypeError:  # scipy < 1.15 names it seed
        return cls(d, scramble=True, seed=rng)


def unit_design(sampler: str, n: int, d: int, seed: int) -> np.ndarray:
    """``n`` points of ``[0, 1)^d`` (shape ``(n, d)``) from ``sampler`` and ``seed``."""
    if d == 0:
        return np.empty((n, 0))
    if sampler == "sobol":
        engine = _qmc_engine(qmc.Sobol, d, seed)
        return engine.random_base2(max(0, math.ceil(math.log2(n))))[:n]
    if sampler == "lhs":
        return _qmc_engine(qmc.LatinHypercube, d, seed).random(n)
    if sampler == "random":
        return np.array([np.random.default_rng([seed, i]).random(d) for i in range(n)])
    raise ValueError(f"sampler {sampler!r} is not one of sobol, lhs, random")


def draw_samples(spec: CampaignSpec, nominal: Mapping[str, float]) -> list[Sample]:
    """The spec's samples, ids 0 .. n-1; ``nominal`` gives the nominal value of every relative parameter."""
    continuous = [p for p in spec.parameters if p.distribution.continuous]
    u = unit_design(spec.sampler, spec.samples, len(continuous), spec.seed)
    samples = []
    for i in range(spec.samples):
        values: dict[str, float | int] = {}
        k = 0
        for p in spec.parameters:
            if p.distribution.continuous:
                values[p.name] = p.distribution.value(float(u[i, k]), float(nominal.get(p.name, 0.0)))
                k += 1
            else:
                values[p.name] = seed_value(spec.seed, i, p.name)
        samples.append(Sample(i, values))
    return samples


def nominal_values(spec: CampaignSpec, nominal: Mapping[str, float | int]) -> dict[str, float | int]:
    """The values of the nominal run, in spec order: each continuous parameter at its distribution's centre
    (:meth:`.distributions.Distribution.centre`, times the model's value if relative), a seed at the model's own.

    ``nominal`` is the model's value of every parameter (:func:`.validate.validate_spec`). Taking the centre of
    what the spec samples, not the model's value, keeps the nominal run among the samples: an absolute range
    may exclude the model's value (W20 of 0.3-2.5 m/s while the Dryden preset's is 7.72 m/s).
    """
    values: dict[str, float | int] = {}
    for p in spec.parameters:
        d = p.distribution
        model = nominal.get(p.name, 0.0)
        if not d.continuous:
            values[p.name] = model
        else:
            values[p.name] = float(model) * d.centre() if d.scale == "relative" else d.centre()
    return values
