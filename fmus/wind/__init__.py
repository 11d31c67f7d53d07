"""Wind FMU ``Wind``: steady wind, the 1-cosine gust and Dryden turbulence (MIL-F-8785C).

The maths is in :mod:`.gust`, :mod:`.dryden` and :mod:`.field` (no FMI), the interface in
:mod:`.ports` and the pythonfmu adapter in :mod:`.slave`.
"""
