"""What the kernel knows of one model variable: name, FMI type, causality, unit, and how values convert.

FMI 2.0 has five scalar types. Values travel in four *kinds* (one fmi2Get/fmi2Set function each):
``Real``, ``Integer``, ``Boolean``, ``String``; an ``Enumeration`` travels as an ``Integer``
(FMI 2.0 section 2.1.7: fmi2SetInteger / fmi2GetInteger), and may be set by the name of one of its items.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import SystemDescriptionError

#: The FMI 2.0 scalar types.
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
#: Transfer kinds, in the order the kernel exchanges them (Enumeration travels as Integer).
KINDS = ("Real", "Integer", "Boolean", "String")
#: numpy dtype of a recorded column of each kind.
DTYPES = {"Real": np.float64, "Integer": np.int64, "Boolean": np.bool_, "String": object}

_TRUE = ("1", "true", "yes", "on")
_FALSE = ("0", "false", "no", "off")


@dataclass(frozen=True)
class Variable:
    """One scalar variable of a model.

    Attributes:
        name: Its name (FMI structured names such as ``Gamma[1,2]`` included).
        vr: Value reference.
        type: One of :data:`TYPES`.
        causality: ``input``, ``output``, ``parameter``, ``calculatedParameter``, ``local``, ``independent``.
        variability: ``constant``, ``fixed``, ``tunable``, ``discrete`` or ``continuous``.
        unit: Unit (FMI notation), ``""`` if none.
        description: What it is.
        start: Start value as declared (text), if any.
        declared_type: Name of its type definition (Enumerations), if any.
        items: ``(name, value)`` of an Enumeration's items.
    """

    name: str
    vr: int
    type: str
    causality: str
    variability: str = "continuous"
    unit: str = ""
    description: str = ""
    start: str | None = None
    declared_type: str | None = None
    items: tuple[tuple[str, int], ...] = field(default=())

    @property
    def kind(self) -> str:
        """How its values travel: the type, with Enumeration as Integer."""
        return "Integer" if self.type == "Enumeration" else self.type

    def convert(self, value: object, owner: str = "") -> float | int | bool | str:
        """``value`` as this variable's type; a one-line error naming the variable otherwise.

        Reals take numbers and numeric text; Integers whole numbers; Booleans ``true/false/1/0/yes/no``;
        Enumerations an item's name or value; Strings any text.
        """
        where = f"{owner}.{self.name}" if owner else self.name
        if self.type == "String":
            return str(value)
        if self.type == "Boolean":
            if isinstance(value, (bool, np.bool_)):
                return bool(value)
            text = str(value).strip().lower()
            if text in _TRUE:
                return True
            if text in _FALSE:
                return False
            raise SystemDescriptionError(f"{where} is Boolean: {value!r} is not one of true, false, 1, 0, yes, no")
        if self.type == "Enumeration":
            names = {n: v for n, v in self.items}
            if isinstance(value, str) and value.strip() in names:
                return names[value.strip()]
            number = _whole(value)
            allowed = ", ".join(f"{n} ({v})" for n, v in self.items)
            if number is None or (self.items and number not in names.values()):
                raise SystemDescriptionError(f"{where} is an Enumeration: {value!r} is not one of {allowed}")
            return number
        if self.type == "Integer":
            number = _whole(value)
            if number is None or not -(2**31) <= number < 2**31:
                raise SystemDescriptionError(f"{where} is Integer: {value!r} is not a whole number in 32 bits")
            return number
        try:
            return float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise SystemDescriptionError(f"{where} is Real: {value!r} is not a number") from None


def _whole(value: object) -> int | None:
    """``value`` as an int if it is a whole number (``3``, ``"3"``, ``3.0``), else None."""
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    try:
        number = float(str(value).strip())
    except ValueError:
        return None
    if not math.isfinite(number) or number != int(number):
        return None
    return int(number)


def empty_column(kind: str, n: int) -> np.ndarray:
    """A column of ``n`` values of a kind, to record into."""
    return np.empty(n, dtype=DTYPES[kind])


class Interface:
    """The static interface of a unit: its variables and each output's direct-feedthrough inputs.

    What connecting, checking and ordering a system needs, with nothing loaded or running.

    Args:
        name: The unit's name in the system.
        variables: Every variable, by name.
        depends: Output name -> the input names it depends on directly.
        label: How messages name the unit (default: ``name``), e.g. ``plant (QuadBiplane.fmu)``.
    """

    def __init__(
        self, name: str, variables: dict[str, Variable], depends: dict[str, frozenset[str]], label: str | None = None
    ) -> None:
        self.name = name
        self.label = label or name
        self.variables = variables
        self.depends = depends
        self.outputs: tuple[Variable, ...] = tuple(v for v in variables.values() if v.causality == "output")
        self.inputs: dict[str, Variable] = {v.name: v for v in variables.values() if v.causality == "input"}
        self.out_vars: dict[str, tuple[Variable, ...]] = {
            k: tuple(v for v in self.outputs if v.kind == k) for k in KINDS
        }
        self.feedthrough_inputs: frozenset[str] = frozenset().union(*depends.values()) if depends else frozenset()

    def variable(self, name: str) -> Variable:
        """A variable by name; a one-line error with the closest names otherwise."""
        try:
            return self.variables[name]
        except KeyError:
            close = [n for n in self.variables if n.lower() == name.lower() or n.startswith(name)]
            hint = f" (did you mean {', '.join(close[:5])}?)" if close else ""
            raise SystemDescriptionError(f"{self.label} has no variable {name!r}{hint}") from None
