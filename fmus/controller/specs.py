"""Parameter declarations of the controller: one :class:`Spec` per flat FMI name, and name helpers."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

Value = float | str


@dataclass(frozen=True)
class Spec:
    """One parameter: FMI name, default, unit, description (and allowed values of a String)."""

    name: str
    default: Value
    unit: str
    description: str
    choices: tuple[str, ...] = ()


def matrix_names(base: str, rows: int, cols: int) -> list[str]:
    """Structured 1-based names ``base[i,j]`` in row-major order."""
    return [f"{base}[{i + 1},{j + 1}]" for i in range(rows) for j in range(cols)]


def vector_names(base: str, n: int) -> list[str]:
    """Structured 1-based names ``base[k]``."""
    return [f"{base}[{k + 1}]" for k in range(n)]


def matrix_specs(base: str, value: np.ndarray, unit: str, text: str) -> list[Spec]:
    """One :class:`Spec` per entry of a full matrix, named ``base[i,j]``."""
    rows, cols = value.shape
    names = matrix_names(base, rows, cols)
    values = value.ravel()
    return [Spec(n, float(v), unit, f"{text}, entry {n[len(base) :]}") for n, v in zip(names, values, strict=True)]


def vector_specs(base: str, value: list[float], unit: str, text: str) -> list[Spec]:
    """One :class:`Spec` per entry of a vector (or a diagonal), named ``base[k]``."""
    names = vector_names(base, len(value))
    return [Spec(n, float(v), unit, f"{text}, entry {n[len(base) :]}") for n, v in zip(names, value, strict=True)]


def matrix_of(values: Mapping[str, Value], base: str, rows: int, cols: int) -> np.ndarray:
    """The matrix ``base`` read back from flat names ``base[i,j]``."""
    return np.array([float(values[n]) for n in matrix_names(base, rows, cols)]).reshape(rows, cols)


def vector_of(values: Mapping[str, Value], base: str, n: int) -> np.ndarray:
    """The vector ``base`` read back from flat names ``base[k]``."""
    return np.array([float(values[k]) for k in vector_names(base, n)])


def check_positive_diagonal(name: str, diagonal: np.ndarray) -> None:
    """Refuse a diagonal matrix parameter ``name[k]`` that is not symmetric positive definite."""
    k = int(np.argmin(diagonal))
    if not (np.all(np.isfinite(diagonal)) and diagonal[k] > 0.0):
        raise ValueError(
            f"{name}[{k + 1}] = {float(diagonal[k])!r}: "
            f"{name} must be symmetric positive definite (diagonal entries > 0)"
        )
