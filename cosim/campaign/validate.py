"""Check a spec against the FMUs' port declarations (fmus/*/ports.py) before anything runs.

Every sampled or fixed name must be a parameter (or an unconnected input) that the FMU of its component
declares in the loop of every compared law; a continuous distribution needs a Real, ``seed`` an Integer; the
values a distribution can give must lie in the port's valid range. The nominal value of each parameter (the
scenario's value, or the port's start value) is returned for the relative distributions.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from fmus.common.ports import INPUT, PARAMETER, Port
from fmus.packaging.catalog import find

from .imports import PRESETS, System, TailsitterError, TimeGrid, runner, scenarios, split_name
from .spec import CampaignSpec, SpecError, key_path
from .tasks import prepare_run

PortsOf = Callable[[str], tuple[Port, ...]]


def catalog_ports(fmu: str) -> tuple[Port, ...]:
    """The ports an FMU file name of this project declares (``QuadBiplane.fmu`` -> fmus/plant/ports.py)."""
    return find(fmu.rsplit("/", 1)[-1].removesuffix(".fmu")).ports()


def _port(system: System, name: str, ports_of: PortsOf) -> Port:
    """The settable port ``component.variable`` of the system; a TailsitterError says why not."""
    comp, var = split_name(name)
    if comp not in system.components:
        raise TailsitterError(f"no component {comp!r} in the loop (components: {', '.join(system.components)})")
    fmu = system.components[comp]
    try:
        ports = {p.name: p for p in ports_of(fmu)}
    except KeyError as exc:
        raise TailsitterError(str(exc).strip("'\"")) from None
    if var not in ports:
        near = [p for p in ports if p.lower() == var.lower()]
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise TailsitterError(f"{fmu} declares no variable {var!r}{hint}")
    port = ports[var]
    connected = any(c.dst == comp and c.dst_port == var for c in system.connections or ())
    if port.causality not in (PARAMETER, INPUT) or (port.causality == INPUT and connected):
        what = "a connected input" if port.causality == INPUT else _a(port.causality)
        raise TailsitterError(f"{fmu}'s {var} is {what}, not a parameter or an unconnected input")
    return port


def _a(word: str) -> str:
    """``word`` with its indefinite article: "an Integer", "a Real", "a local", "an output"."""
    return f"{'an' if word[:1].lower() in 'aeiou' else 'a'} {word}"


def _nominal(system: System, name: str, port: Port) -> object:
    comp, var = split_name(name)
    return system.parameters.get(comp, {}).get(var, port.start)


def _check_range(port: Port, lo: float, hi: float) -> str | None:
    plo = -math.inf if port.low is None else port.low
    phi = math.inf if port.high is None else port.high
    if plo <= lo and hi <= phi:
        return None
    return f"can give values in [{lo:g}, {hi:g}], outside {port.name}'s valid range [{plo:g}, {phi:g}]"


def validate_spec(spec: CampaignSpec, ports_of: PortsOf = catalog_ports) -> dict[str, float | int]:
    """Check the spec's scenario, laws and names; return the nominal value of every sampled parameter.

    Raises :class:`~.spec.SpecError` naming the key of the first mistake.
    """

    def error(path: tuple[str | int, ...], message: str) -> SpecError:
        return SpecError(f"{spec.source}: {key_path(*path)}: {message}")

    try:
        scenarios.get(spec.scenario)
    except TailsitterError as exc:
        raise error(("campaign", "scenario"), str(exc)) from None
    if spec.preset not in PRESETS:
        raise error(("campaign", "preset"), f"{spec.preset!r} is not one of {', '.join(PRESETS)}")
    systems: list[System] = []
    for i, law in enumerate(spec.laws):
        try:
            run = prepare_run(
                spec.scenario, spec.preset, law, {}, spec.stop_time, spec.step, tuple(spec.disturbances.items())
            )
        except TailsitterError as exc:
            raise error(("campaign", "laws", i), str(exc)) from None
        systems.append(run.system)
    try:
        TimeGrid(0.0, run.stop_time, run.step)
    except TailsitterError as exc:
        raise error(("campaign", "stop_time" if spec.stop_time is not None else "step"), str(exc)) from None
    for name, text in spec.sets.items():
        for law, system in zip(spec.laws, systems, strict=True):
            try:
                port = _port(system, name, ports_of)
            except TailsitterError as exc:
                raise error(("sets", name), f"{exc} (law {law})") from None
            value = runner.coerce(text) if port.kind != "String" else text
            reason = (
                port.check(value)
                if not isinstance(value, str) or port.kind == "String"
                else f"{text!r} is not a number"
            )
            if reason is not None:
                raise error(("sets", name), reason)
    nominal: dict[str, float | int] = {}
    for ps in spec.parameters:
        path = ("parameters", ps.name)
        d = ps.distribution
        values = []
        for law, system in zip(spec.laws, systems, strict=True):
            try:
                port = _port(system, ps.name, ports_of)
            except TailsitterError as exc:
                raise error(path, f"{exc} (law {law})") from None
            want = "Real" if d.continuous else "Integer"
            if port.kind != want:
                raise error((*path, "distribution"), f"{d.kind} needs {_a(want)} variable; {ps.name} is {port.kind}")
            values.append(_nominal(system, ps.name, port))
        if any(v != values[0] for v in values):
            per_law = ", ".join(f"{law}: {v}" for law, v in zip(spec.laws, values, strict=True))
            raise error(path, f"has a different nominal value per law ({per_law}): sample it absolutely or fix it")
        nominal[ps.name] = values[0]  # type: ignore[assignment]
        if not d.continuous:
            continue
        if d.scale == "relative" and float(values[0]) == 0.0:  # type: ignore[arg-type]
            raise error((*path, "scale"), f"relative to a nominal value of 0: give an absolute range for {ps.name}")
        lo, hi = d.support(float(values[0]))  # type: ignore[arg-type]
        reason = _check_range(port, lo, hi)
        if reason is not None:
            fix = "; use truncnormal" if d.kind == "normal" else ""
            raise error(path, f"{d.kind} {reason}{fix}")
    return nominal
