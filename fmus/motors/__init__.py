"""Motors FMU ``Motors``: thrust saturation, rate limit and first-order lag of both propeller pairs.

The maths is in :mod:`.lag` (no FMI), the interface in :mod:`.ports` and the pythonfmu adapter in
:mod:`.slave`.
"""
