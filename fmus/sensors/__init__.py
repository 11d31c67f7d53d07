"""Sensors FMU ``Sensors``: bias, seeded white Gaussian noise and a delay of whole steps on the plant's outputs.

The maths is in :mod:`.measurement` (no FMI), the interface in :mod:`.ports` and the pythonfmu
adapter in :mod:`.slave`.
"""
