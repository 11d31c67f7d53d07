"""Port declarations shared by every FMU of the project.

A model declares its FMI interface once, as a tuple of :class:`Port`. The
pythonfmu adapter (:mod:`fmus.common.slave`) registers the variables from it,
and the build (:mod:`fmus.packaging`) completes ``modelDescription.xml`` from
the same tuple (units, descriptions, output dependencies, enumerations). Nothing here
imports pythonfmu, so the declarations can be read without it.

A choice (a String parameter with a fixed set of allowed values) is an FMI 2.0 Enumeration (section 2.2.3):
items valued 1..n in declaration order, each with its own description, so that a tool offers the choices.
The model reads the item's name (``values["law"] == "mrac-pp"``); the adapter maps the item's value.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

Value = float | str | int | bool

INPUT = "input"
OUTPUT = "output"
PARAMETER = "parameter"

#: All inputs (the default for an output's ``depends_on``).
ALL_INPUTS = ("*",)

#: A start value with |start| at most the first or at least the second is "far from 1": its magnitude is the
#: variable's nominal (FMI 2.0 section 2.2.7: the scale of tolerances and solvers, 1 when absent).
NOMINAL_FAR = (1e-3, 1e3)


@dataclass(frozen=True)
class Port:
    """One FMI scalar variable.

    Attributes:
        name: FMI name (structured convention: ``Gamma_g[3,3]`` is allowed).
        causality: ``"input"``, ``"output"`` or ``"parameter"``.
        unit: SI unit in FMI notation (``"m/s"``, ``"N.m"``, ``"1"``); ``""`` for strings.
        description: What the variable is, with the paper's equation where it has one.
        start: Start value (inputs and parameters); outputs are calculated.
        kind: ``"Real"``, ``"Integer"``, ``"Boolean"`` or ``"String"``: the type of the value the model reads
            (a choice's is the item's name, a String; its FMI type is :attr:`fmi_type`).
        depends_on: For outputs, the inputs they depend on directly (direct
            feedthrough); ``()`` for none, :data:`ALL_INPUTS` for all.
        low, high: Closed valid range of a Real or Integer parameter or input
            (``None``: unbounded). Checked at initialization.
        choices: Allowed values of a String parameter (``()``: any): the names of its Enumeration's items.
        nominal: Typical magnitude of a Real (> 0); ``None``: :meth:`typical` derives it from ``start``.
        items: One sentence per choice, in the order of ``choices``: each item's description.
    """

    name: str
    causality: str
    unit: str
    description: str
    start: Value = 0.0
    kind: str = "Real"
    depends_on: tuple[str, ...] = ALL_INPUTS
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    nominal: float | None = None
    items: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.choices:
            return
        if self.kind != "String" or self.causality != PARAMETER:
            raise ValueError(f"port {self.name}: only a String parameter has choices")
        if len(self.items) != len(self.choices) or not all(text.strip() for text in self.items):
            raise ValueError(f"port {self.name}: give one description per choice ({len(self.choices)})")
        if len(set(self.choices)) != len(self.choices) or self.start not in self.choices:
            raise ValueError(f"port {self.name}: choices must differ and hold the start {self.start!r}")

    @property
    def fmi_type(self) -> str:
        """The type its modelDescription declares: ``"Enumeration"`` for a choice, else :attr:`kind`."""
        return "Enumeration" if self.choices else self.kind

    @property
    def type_name(self) -> str:
        """Name of a choice's SimpleType (FMI 2.0 section 2.2.3): the port's name in CamelCase (``GustShape``)."""
        return "".join(part[:1].upper() + part[1:] for part in self.name.split("_"))

    def item_value(self, name: object) -> int | None:
        """The value (1..n) of the item ``name`` of a choice; None if it is not one."""
        try:
            return self.choices.index(name) + 1  # type: ignore[arg-type]
        except ValueError:
            return None

    def item_name(self, value: object) -> str | None:
        """The name of the item valued ``value`` (1..n) of a choice; None if there is none."""
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= len(self.choices):
            return None
        return self.choices[value - 1]

    def allowed_items(self) -> str:
        """``1 'mrac-pp', 2 'mrac'``: a choice's items as a message lists them."""
        return ", ".join(f"{k} {name!r}" for k, name in enumerate(self.choices, start=1))

    def typical(self) -> float | None:
        """The nominal to declare: ``nominal``, else |start| when it is far from 1 (:data:`NOMINAL_FAR`), else None.

        The largest double is the ports' "no limit" (Motors' T_max), not a magnitude: it gets none.
        """
        if self.nominal is not None or self.kind != "Real" or self.causality == OUTPUT:
            return self.nominal
        size = abs(float(self.start))  # type: ignore[arg-type]
        small, large = NOMINAL_FAR
        if size == 0.0 or size >= sys.float_info.max or not math.isfinite(size) or small < size < large:
            return None
        return size

    def check(self, value: Value) -> str | None:
        """Return a one-line reason why ``value`` is not valid for this port, or None."""
        if self.kind == "String":
            if self.choices and value not in self.choices:
                allowed = ", ".join(repr(c) for c in self.choices)
                return f"{self.name} = {value!r} is not one of {allowed}"
            return None
        if self.kind == "Boolean":
            return None
        v = float(value)  # type: ignore[arg-type]
        if not math.isfinite(v):
            return f"{self.name} = {v!r} is not finite"
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high
        if not lo <= v <= hi:
            if self.kind == "Integer":  # exact bounds: a seed's 2147483647 is not 2.14748e+09
                bounds = ", ".join(str(int(b)) if math.isfinite(b) else f"{b:g}" for b in (lo, hi))
                return f"{self.name} = {int(v)} is outside its valid range [{bounds}]"
            return f"{self.name} = {v!r} is outside its valid range [{lo:g}, {hi:g}]"
        return None


def real_input(name: str, unit: str, description: str, start: float = 0.0) -> Port:
    """A Real input port."""
    return Port(name, INPUT, unit, description, start)


def real_output(name: str, unit: str, description: str, depends_on: tuple[str, ...] = ALL_INPUTS) -> Port:
    """A Real output port (calculated)."""
    return Port(name, OUTPUT, unit, description, 0.0, "Real", depends_on)


def real_parameter(
    name: str,
    unit: str,
    description: str,
    start: float,
    low: float | None = None,
    high: float | None = None,
) -> Port:
    """A fixed Real parameter with its valid range."""
    return Port(name, PARAMETER, unit, description, start, "Real", (), low, high)


def string_parameter(name: str, description: str, start: str) -> Port:
    """A fixed String parameter of free text (a file name)."""
    return Port(name, PARAMETER, "", description, start, "String", (), None, None)


def choice_parameter(name: str, description: str, start: str, items: Mapping[str, str]) -> Port:
    """A fixed choice, an Enumeration in FMI: ``items`` maps each allowed value to its description, in item order."""
    return Port(
        name, PARAMETER, "", description, start, "String", (), None, None, tuple(items), None, tuple(items.values())
    )


def by_causality(ports: Iterable[Port], causality: str) -> tuple[Port, ...]:
    """The ports of one causality, in declaration order."""
    return tuple(p for p in ports if p.causality == causality)


def output_dependencies(ports: Iterable[Port]) -> dict[str, tuple[str, ...]]:
    """Map each output name to the input names it depends on directly."""
    ports = tuple(ports)
    inputs = tuple(p.name for p in by_causality(ports, INPUT))
    deps = {}
    for p in by_causality(ports, OUTPUT):
        deps[p.name] = inputs if p.depends_on == ALL_INPUTS else tuple(p.depends_on)
    return deps
