"""Parameter declarations of the controller: one :class:`Spec` per flat FMI name, name helpers, and the
units of matrix entries derived from the equation each matrix appears in.

Unit convention (the one normalization the paper leaves open): every weighting quadratic form is
dimensionless, x^T Q x, u^T R u and e^T M e alike (so the barriers (66), (68) and kappa are). A weight of
entries x_i, x_j then has unit 1/([x_i][x_j]), P of (9), (11), (17), (28), (37) has s/([x_i][x_j]) (A^T P has
the unit of Q), and the Lyapunov functions of Thms II.1-III.2 have unit s. Names follow the ports' notation
(FMI 2.0 section 2.2.2 leaves names free; this is Modelica's): ``N.m``, ``m/s2``, ``1/(rad2.s)``.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

Value = float | str

#: Units of x_p = [theta, thetadot, x_A, z_A, xdot_A, zdot_A] (Sec IV.E).
STATE_UNITS = ("rad", "rad/s", "m", "m", "m/s", "m/s")
#: Units of u = [u_inner, u_outer,1, u_outer,2] (7), (23): the moment of (60) and the forces of (55), (56).
CONTROL_UNITS = ("N.m", "N", "N")
#: Units of y = C_p x_p = [theta, x_A, z_A] (Sec IV.E).
OUTPUT_UNITS = ("rad", "m", "m")
#: Units of the augmented state x = [e_y,I; x_p] (12): e_y,I integrates y - y_cmd.
AUGMENTED_UNITS = ("rad.s", "m.s", "m.s") + STATE_UNITS

# Base units of FMI 2.0 section 2.2.2 the names use, and the named units a name may contain.
_SYMBOLS: dict[str, dict[str, int]] = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
}
_FACTOR = re.compile(r"(N|kg|m|s|rad)(\d*)")


def unit_exponents(name: str) -> dict[str, int]:
    """Base-unit exponents of a unit name such as ``N.m``, ``m3.rad/s2``, ``1/(rad2.s)`` (``1``: none)."""
    numerator, slash, denominator = name.partition("/")
    if slash and not denominator:
        raise ValueError(f"unit {name!r}: nothing after '/'")
    if denominator.startswith("(") and denominator.endswith(")"):
        denominator = denominator[1:-1]
    exponents: dict[str, int] = {}
    for part, sign in ((numerator, 1), (denominator, -1)):
        if (sign == 1 and part == "1") or (sign == -1 and not part):
            continue
        for factor in part.split("."):
            match = _FACTOR.fullmatch(factor)
            if match is None:
                raise ValueError(f"unit {name!r}: {factor!r} is not one of N, kg, m, s, rad with a power")
            power = sign * int(match.group(2) or 1)
            for base, k in _SYMBOLS[match.group(1)].items():
                exponents[base] = exponents.get(base, 0) + power * k
    return {base: k for base, k in exponents.items() if k != 0}


def unit_name(exponents: Mapping[str, int]) -> str:
    """The name of a product of base-unit powers: kg as N (with its m and s^-2), then m, rad, s."""
    e = dict(exponents)
    n = e.pop("kg", 0)
    powers = (("N", n), ("m", e.get("m", 0) - n), ("rad", e.get("rad", 0)), ("s", e.get("s", 0) + 2 * n))

    def join(factors: list[tuple[str, int]]) -> str:
        return ".".join(f"{s}{k}" if k > 1 else s for s, k in factors)

    up = join([(s, k) for s, k in powers if k > 0]) or "1"
    down = [(s, -k) for s, k in powers if k < 0]
    if not down:
        return up
    return f"{up}/{join(down)}" if len(down) == 1 else f"{up}/({join(down)})"


def derived_unit(numerator: Sequence[str] = (), denominator: Sequence[str] = ()) -> str:
    """The unit of the product of ``numerator`` over the product of ``denominator`` (unit names)."""
    total: dict[str, int] = {}
    for names, sign in ((numerator, 1), (denominator, -1)):
        for name in names:
            for base, k in unit_exponents(name).items():
                total[base] = total.get(base, 0) + sign * k
    return unit_name({base: k for base, k in total.items() if k != 0})


@dataclass(frozen=True)
class Spec:
    """One parameter: FMI name, default, unit, description (and a choice's allowed values, with one sentence each:
    the items of its FMI Enumeration)."""

    name: str
    default: Value
    unit: str
    description: str
    choices: tuple[str, ...] = ()
    items: tuple[str, ...] = ()


def choice_specs(descriptions: Mapping[str, str], items: Mapping[str, Mapping[str, str]]) -> list[Spec]:
    """One :class:`Spec` per choice: ``descriptions[name]`` says what it selects, ``items[name]`` maps each allowed
    value (the first is the default) to its sentence."""
    return [
        Spec(name, next(iter(items[name])), "", text, tuple(items[name]), tuple(items[name].values()))
        for name, text in descriptions.items()
    ]


def matrix_names(base: str, rows: int, cols: int) -> list[str]:
    """Structured 1-based names ``base[i,j]`` in row-major order."""
    return [f"{base}[{i + 1},{j + 1}]" for i in range(rows) for j in range(cols)]


def vector_names(base: str, n: int) -> list[str]:
    """Structured 1-based names ``base[k]``."""
    return [f"{base}[{k + 1}]" for k in range(n)]


def matrix_specs(base: str, value: np.ndarray, unit: str | Callable[[int, int], str], text: str) -> list[Spec]:
    """One :class:`Spec` per entry of a full matrix, named ``base[i,j]``; ``unit(i, j)`` (0-based) per entry."""
    rows, cols = value.shape
    unit_of = unit if callable(unit) else (lambda i, j: unit)
    return [
        Spec(f"{base}[{i + 1},{j + 1}]", float(value[i, j]), unit_of(i, j), f"{text}, entry [{i + 1},{j + 1}]")
        for i in range(rows)
        for j in range(cols)
    ]


def vector_specs(base: str, value: list[float], unit: str | Sequence[str], text: str) -> list[Spec]:
    """One :class:`Spec` per entry of a vector (or a diagonal), named ``base[k]``; ``unit`` one or one per entry."""
    units = [unit] * len(value) if isinstance(unit, str) else list(unit)
    if len(units) != len(value):
        raise ValueError(f"{base}: {len(units)} units for {len(value)} entries")
    names = vector_names(base, len(value))
    return [
        Spec(n, float(v), u, f"{text}, entry {n[len(base) :]}") for n, v, u in zip(names, value, units, strict=True)
    ]


def weight_unit(units: Sequence[str]) -> Callable[[int, int], str]:
    """Unit of entry (i, j) of a weight W in x^T W x, dimensionless: 1/([x_i][x_j])."""
    return lambda i, j: derived_unit((), (units[i], units[j]))


def diagonal_weight_units(units: Sequence[str]) -> list[str]:
    """Units of the diagonal of a weight in x^T W x, dimensionless: 1/[x_k]^2."""
    return [derived_unit((), (u, u)) for u in units]


def system_matrix_unit(units: Sequence[str]) -> Callable[[int, int], str]:
    """Unit of entry (i, j) of A in x' = A x: [x_i]/(s [x_j])."""
    return lambda i, j: derived_unit((units[i],), ("s", units[j]))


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
