"""Seeded standard normal draws for the stochastic FMUs (Wind, Sensors). Pure numpy, no FMI.

Every random draw of a model comes from one :class:`NormalStream`: numpy's PCG64 bit generator
seeded by ``SeedSequence((seed, stream))``, where ``seed`` is the model's Integer parameter and
``stream`` a constant of the model (:data:`WIND`, :data:`SENSORS`), so two models given the same
seed in one loop still draw independent noise. The draws are ``Generator.standard_normal``
(numpy's ziggurat), consumed in a fixed order by each model: the series depends on the seed and
the number of draws only, not on the host, the buffering or the time of the calls. PCG64 and
SeedSequence are stable streams by numpy's policy (NEP 19); the normal transform has not changed
since numpy 1.17 but numpy does not promise it across versions.
"""

from __future__ import annotations

import numpy as np

#: Stream constants (ASCII of the model's name), one per model that draws.
WIND = 0x57494E44  # "WIND"
SENSORS = 0x53454E53  # "SENS"

#: Largest seed: FMI 2.0 Integer variables are 32-bit signed.
SEED_MAX = 2**31 - 1

_BLOCK = 1024  # normals drawn from the generator at a time (the series does not depend on it)


class NormalStream:
    """Independent standard normal numbers, the same series for the same ``(seed, stream)``.

    ``take(n)`` returns the next ``n`` numbers of the series. Buffering draws the same numbers
    as one call per number would (numpy fills arrays in draw order; tested).
    """

    def __init__(self, seed: int, stream: int) -> None:
        if not 0 <= seed <= SEED_MAX:
            raise ValueError(f"seed = {seed} is outside its valid range [0, {SEED_MAX}]")
        self._generator = np.random.Generator(np.random.PCG64(np.random.SeedSequence((int(seed), int(stream)))))
        self._buffer: list[float] = []
        self._next = 0

    def take(self, n: int) -> list[float]:
        """The next ``n`` standard normal numbers of the series."""
        if self._next + n > len(self._buffer):
            rest = self._buffer[self._next :]
            self._buffer = rest + self._generator.standard_normal(max(_BLOCK, n)).tolist()
            self._next = 0
        out = self._buffer[self._next : self._next + n]
        self._next += n
        return out
