"""The exchange plan of a system: checked connections, the Gauss-Seidel order, and who feeds which buffer slot.

- :func:`auto_connections` connects every input to the one output of the same name in another unit.
- :func:`check_connections` refuses what FMI 2.0 does not allow: an output into an output, two sources
  for one input, different types (an Enumeration only into an Enumeration of the same declared type).
- :func:`evaluation_order` sorts the units so that every direct-feedthrough input is computed before it
  is used (Gauss-Seidel by the declared dependencies); a cycle through direct feedthrough is an
  algebraic loop, which only Jacobi coupling can run.
- :class:`Route` names one source unit's outputs of one kind and the destination's input slots they fill
  (:mod:`.exchange` makes the copies).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .errors import SystemDescriptionError
from .stepper import Stepper
from .system import Connection
from .variables import Interface


def auto_connections(units: Mapping[str, Interface]) -> list[Connection]:
    """Connect every input to the unique output of the same name in another unit."""
    connections = []
    for dst, unit in units.items():
        for name in unit.inputs:
            sources = [
                s
                for s, u in units.items()
                if s != dst and name in u.variables and u.variables[name].causality == "output"
            ]
            if len(sources) > 1:
                raise SystemDescriptionError(f"input {dst}.{name} matches outputs of {', '.join(sources)}: connect it")
            if sources:
                connections.append(Connection(sources[0], name, dst, name))
    return connections


def check_connections(
    connections: Sequence[Connection], units: Mapping[str, Interface], parameters: Mapping[str, Mapping[str, object]]
) -> None:
    """One-line errors for connections or parameter values FMI 2.0 does not allow."""
    seen: dict[tuple[str, str], Connection] = {}
    for c in connections:
        for comp in (c.src, c.dst):
            if comp not in units:
                raise SystemDescriptionError(f"connection {c}: no component {comp!r}")
        out = units[c.src].variable(c.src_port)
        inp = units[c.dst].variable(c.dst_port)
        if out.causality != "output":
            raise SystemDescriptionError(f"connection {c}: {c.src}.{c.src_port} is an {out.causality}, not an output")
        if inp.causality != "input":
            raise SystemDescriptionError(f"connection {c}: {c.dst}.{c.dst_port} is an {inp.causality}, not an input")
        if out.type != inp.type:
            raise SystemDescriptionError(f"connection {c}: type mismatch, {out.type} output to {inp.type} input")
        if out.type == "Enumeration" and out.declared_type != inp.declared_type:
            raise SystemDescriptionError(
                f"connection {c}: Enumeration {out.declared_type} output to Enumeration {inp.declared_type} input"
            )
        key = (c.dst, c.dst_port)
        if key in seen:
            raise SystemDescriptionError(f"input {c.dst}.{c.dst_port} is connected twice ({seen[key]}, {c})")
        seen[key] = c
    for comp, values in parameters.items():
        if comp not in units:
            raise SystemDescriptionError(f"parameter of {comp!r}: no such component (components: {', '.join(units)})")
        for var in values:
            if (comp, var) in seen:
                raise SystemDescriptionError(f"{comp}.{var} is connected from {seen[(comp, var)]}; it cannot be set")
            v = units[comp].variable(var)
            if v.causality not in ("parameter", "input"):
                raise SystemDescriptionError(f"{comp}.{var} is an {v.causality}, not a parameter or input")


def evaluation_order(units: Mapping[str, Interface], connections: Sequence[Connection]) -> list[str]:
    """Units sorted so that every direct-feedthrough input is computed before it is used.

    Ties keep the order of ``units``. A cycle through direct feedthrough is an algebraic loop.
    """
    names = list(units)
    after: dict[str, set[str]] = {n: set() for n in names}
    for c in connections:
        if c.dst_port in units[c.dst].feedthrough_inputs:
            after[c.dst].add(c.src)
    order: list[str] = []
    pending = list(names)
    while pending:
        ready = [n for n in pending if after[n] <= set(order)]
        if not ready:
            loop = " -> ".join(pending)
            raise SystemDescriptionError(
                f"algebraic loop through direct feedthrough among: {loop} (Gauss-Seidel cannot order it; "
                "use Jacobi coupling, or check the FMUs' <Outputs> dependencies: an output listed without "
                "dependencies depends on every input)"
            )
        order.append(ready[0])
        pending.remove(ready[0])
    return order


@dataclass(frozen=True)
class Route:
    """Copy ``src.out[kind][src_idx]`` into ``dst.inp[kind][dst_idx]``.

    ``early`` is True when the source comes before the destination in the evaluation order, so its
    outputs at the current communication point are already fresh when the destination is evaluated.
    """

    src: str
    kind: str
    dst_idx: np.ndarray
    src_idx: np.ndarray
    early: bool


def routes_into(
    name: str, units: Mapping[str, Stepper], connections: Sequence[Connection], order: Sequence[str]
) -> list[Route]:
    """Bind ``units[name]``'s connected inputs and return the routes that fill them (one per source and kind)."""
    position = {n: i for i, n in enumerate(order)}
    dst = units[name]
    incoming = [c for c in connections if c.dst == name]
    dst.bind([dst.inputs[c.dst_port] for c in incoming])
    slot = {v.name: i for vs in dst.in_vars.values() for i, v in enumerate(vs)}
    routes = []
    for src in dict.fromkeys(c.src for c in incoming):
        out_index = {v.name: i for vs in units[src].out_vars.values() for i, v in enumerate(vs)}
        for kind in dict.fromkeys(dst.inputs[c.dst_port].kind for c in incoming if c.src == src):
            pairs = [
                (slot[c.dst_port], out_index[c.src_port])
                for c in incoming
                if c.src == src and dst.inputs[c.dst_port].kind == kind
            ]
            routes.append(
                Route(
                    src,
                    kind,
                    np.array([d for d, _ in pairs], dtype=int),
                    np.array([s for _, s in pairs], dtype=int),
                    position[src] < position[name],
                )
            )
    return routes
