"""The built-in systems of the tail-sitter loop (docs/design.md sections 1 and 10), by name, and system files.

``closed-loop`` is reference -> controller -> allocator -> plant -> back; ``closed-loop-ideal`` the labelled
diagnostic without the allocator; ``open-loop`` the plant alone. :func:`load` takes one of these names or a
JSON system file (:mod:`cosim.core.system`), which may name a built-in and the optional components of
docs/design.md section 10 (:mod:`cosim.loop.disturbances`) that :func:`insert` wires in around the plant.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from fmus.allocator.ports import PORTS as ALLOCATOR
from fmus.common.ports import INPUT, OUTPUT, Port
from fmus.controller.ports import PORTS as CONTROLLER
from fmus.motors.ports import PORTS as MOTOR_PORTS
from fmus.motors.ports import SOURCES as MOTOR_SOURCES
from fmus.plant.ports import PORTS as PLANT
from fmus.reference.ports import PORTS as REFERENCE
from fmus.sensors.ports import PORTS as SENSOR_PORTS
from fmus.sensors.ports import SOURCES as SENSOR_SOURCES
from fmus.wind.ports import PORTS as WIND_PORTS

from ..core.errors import SystemDescriptionError
from ..core.stops import Ground
from ..core.system import Connection, System, parse, read_json, split_name
from .disturbances import COMPONENTS, MOTORS, SENSORS, WIND, Disturbances

#: Name of the plant component the optional components are wired around.
PLANT_NAME = "plant"
#: The tail-sitter's altitude column (Z down, docs/design.md section 1).
ALTITUDE_COLUMN = f"{PLANT_NAME}.z"
#: Altitude -z [m] at or above which the vehicle counts as airborne: the ground rule's and the metrics' take-off.
TAKEOFF_ALTITUDE = 0.1
#: The ground rule of the tail-sitter's systems (``--stop-on-ground``), handed to the kernel with each system.
GROUND = Ground(ALTITUDE_COLUMN, TAKEOFF_ALTITUDE)

#: The disturbance-free loop: all optional components off.
NO_DISTURBANCES = Disturbances()


def links(
    src: str,
    src_ports: tuple[Port, ...],
    dst: str,
    dst_ports: tuple[Port, ...],
    sources: Mapping[str, str] | None = None,
) -> list[Connection]:
    """Connect every input of ``dst`` to the output of ``src`` of the same name (in ``dst``'s input order).

    ``sources`` maps an input of ``dst`` to the output of ``src`` it reads where the names differ, as the model
    declares it (``fmus.sensors.ports.SOURCES``: ``x_true`` reads ``x``; ``fmus.motors.ports.SOURCES``:
    ``T_upper_cmd`` reads ``T_upper``).
    """
    read = dict(sources or {})
    outputs = {p.name for p in src_ports if p.causality == OUTPUT}
    return [
        Connection(src, read.get(p.name, p.name), dst, p.name)
        for p in dst_ports
        if p.causality == INPUT and read.get(p.name, p.name) in outputs
    ]


def closed_loop(disturbances: Disturbances = NO_DISTURBANCES) -> System:
    """The default loop of docs/design.md section 1: reference -> controller -> allocator -> plant -> back.

    Every link joins ports of the same name, as the models declare them (``fmus/*/ports.py``). With
    ``disturbances`` on, their components are wired in (:func:`with_disturbances`, docs/design.md section 10).
    """
    connections = [
        *links("reference", REFERENCE, "controller", CONTROLLER),
        *links("plant", PLANT, "controller", CONTROLLER),
        *links("controller", CONTROLLER, "allocator", ALLOCATOR),
        *links("plant", PLANT, "allocator", ALLOCATOR),
        *links("allocator", ALLOCATOR, "plant", PLANT),
    ]
    components = {
        "reference": "Reference.fmu",
        "controller": "MRACController.fmu",
        "allocator": "ThrustAllocator.fmu",
        "plant": "QuadBiplane.fmu",
    }
    return with_disturbances(System(components, connections, {}, "closed-loop", GROUND), disturbances)


def closed_loop_ideal() -> System:
    """Diagnostic (not a vehicle): the controller's F_X, F_Z, M_y applied to the plant as forces, no allocator.

    The plant must run with ``actuation = "direct-forces"`` (the ``ideal-actuation`` diagnostic sets it).
    """
    connections = [
        *links("reference", REFERENCE, "controller", CONTROLLER),
        *links("plant", PLANT, "controller", CONTROLLER),
        *links("controller", CONTROLLER, "plant", PLANT),
    ]
    components = {"reference": "Reference.fmu", "controller": "MRACController.fmu", "plant": "QuadBiplane.fmu"}
    return System(components, connections, {}, "closed-loop-ideal", GROUND)


def open_loop() -> System:
    """The plant alone; its thrust inputs keep their start values (hover) unless set."""
    return System({"plant": "QuadBiplane.fmu"}, [], {}, "open-loop", GROUND)


BUILTIN = {"closed-loop": closed_loop, "closed-loop-ideal": closed_loop_ideal, "open-loop": open_loop}


# ------------------------------------------------------------------ optional components (docs/design.md section 10)
def insert(system: System, disturbances: Disturbances) -> System:
    """``system`` with the components of ``disturbances`` wired in around its plant, at their FMUs' defaults.

    docs/design.md section 10's loop: wind -> plant -> sensors -> controller -> allocator -> motors -> plant.

    - wind: ``wind.w_x, w_z -> plant.w_x, w_z``;
    - sensors: every link from a measured output of the plant (``x ... q``, to the controller and the
      allocator's ``theta``) comes from the sensors' output of the same name, and the sensors read the plant
      (``plant.x -> sensors.x_true``, ...);
    - motors: every link into the plant's thrusts goes to the motors' command instead
      (``allocator.T_upper -> motors.T_upper_cmd``), and the motors feed the plant (``motors.T_upper -> plant``).

    The names across the renamed links are those the models declare (``SOURCES`` of fmus/sensors, fmus/motors).
    """
    names = disturbances.components
    if not names:
        return system
    where = f"system {system.name!r}"
    if system.connections is None:
        raise SystemDescriptionError(f'{where}: {", ".join(names)} need the connections listed, not "auto"')
    if PLANT_NAME not in system.components:
        raise SystemDescriptionError(f"{where} has no component {PLANT_NAME!r} to wire {', '.join(names)} around")
    clash = [n for n in names if n in system.components]
    if clash:
        raise SystemDescriptionError(f"{where} already has a component {', '.join(repr(n) for n in clash)}")
    connections = list(system.connections)
    if WIND in names:
        new = links(WIND, WIND_PORTS, PLANT_NAME, PLANT)
        _free(connections, new, where)
        connections += new
    if SENSORS in names:
        measured = set(SENSOR_SOURCES.values())
        connections = [
            Connection(SENSORS, c.src_port, c.dst, c.dst_port) if c.src == PLANT_NAME and c.src_port in measured else c
            for c in connections
        ]
        connections += links(PLANT_NAME, PLANT, SENSORS, SENSOR_PORTS, SENSOR_SOURCES)
    if MOTORS in names:
        command_of = {out: inp for inp, out in MOTOR_SOURCES.items()}  # T_upper -> T_upper_cmd
        fed = [c for c in connections if c.dst == PLANT_NAME and c.dst_port in command_of]
        if sorted(c.dst_port for c in fed) != sorted(command_of):
            needed = ", ".join(f"{PLANT_NAME}.{p}" for p in command_of)
            raise SystemDescriptionError(f"{where}: motors need a connection into each of {needed}")
        connections = [
            Connection(c.src, c.src_port, MOTORS, command_of[c.dst_port]) if c in fed else c for c in connections
        ]
        connections += links(MOTORS, MOTOR_PORTS, PLANT_NAME, PLANT)
    components = {**system.components, **{n: COMPONENTS[n] for n in names}}
    parameters = {c: dict(v) for c, v in system.parameters.items()}
    return System(components, connections, parameters, system.name, system.ground)


def _free(connections: list[Connection], new: list[Connection], where: str) -> None:
    """Refuse to connect an input twice."""
    taken = {(c.dst, c.dst_port) for c in connections}
    for c in new:
        if (c.dst, c.dst_port) in taken:
            raise SystemDescriptionError(f"{where}: {c.dst}.{c.dst_port} is already connected")


def with_disturbances(system: System, disturbances: Disturbances) -> System:
    """:func:`insert`, then the presets of the components (:data:`cosim.loop.disturbances.PRESETS`)."""
    return insert(system, disturbances).with_parameters(disturbances.parameters())


# ------------------------------------------------------------------ system files
def load(source: str | Path) -> System:
    """A built-in system by name (``closed-loop``, ``open-loop``) or a JSON system file.

    A system file may carry ``"disturbances"`` (:meth:`Disturbances.from_json`) and, instead of
    ``"components"`` and ``"connections"``, name a built-in system: ``{"system": "closed-loop",
    "disturbances": {"wind": "dryden"}, "parameters": {"wind.W20": 15.43}}``.
    """
    if str(source) in BUILTIN:
        return BUILTIN[str(source)]()
    if not Path(source).exists():
        raise SystemDescriptionError(f"system {str(source)!r} is neither a built-in ({', '.join(BUILTIN)}) nor a file")
    data = read_json(source)
    name = Path(source).stem
    if not isinstance(data, dict) or not ({"system", "disturbances"} & set(data)):
        return _tail_sitter(parse(data, name))
    where = str(source)
    disturbances = Disturbances.from_json(data.get("disturbances", {}), where)
    params = data.get("parameters", {})
    if not isinstance(params, dict):
        raise SystemDescriptionError(f"{where}: 'parameters' must be an object of component.variable -> value")
    # parameters of the optional components are set once they are in
    later = {k: v for k, v in params.items() if str(k).partition(".")[0] in disturbances.components}
    rest = {k: v for k, v in params.items() if k not in later}
    if "system" in data:
        base = _builtin(data, where)
        for key in rest:
            if split_name(key)[0] not in base.components:
                raise SystemDescriptionError(f"{where}: parameter {key}: no component {split_name(key)[0]!r}")
        system = System(base.components, base.connections, base.parameters, name, base.ground).with_parameters(rest)
    else:
        system = _tail_sitter(parse({**data, "parameters": rest}, name))
    return with_disturbances(system, disturbances).with_parameters(later)


def _tail_sitter(system: System) -> System:
    """A system file's system with the tail-sitter's ground rule (it applies only if asked, to a plant it records)."""
    return System(system.components, system.connections, system.parameters, system.name, GROUND)


def _builtin(data: dict, where: str) -> System:
    """The built-in system a file names with ``"system"`` (then it lists no components or connections)."""
    given = [k for k in ("components", "connections") if k in data]
    if given:
        raise SystemDescriptionError(f'{where}: "system" names a built-in; drop {" and ".join(repr(k) for k in given)}')
    builtin = data["system"]
    if not isinstance(builtin, str) or builtin not in BUILTIN:
        raise SystemDescriptionError(f'{where}: "system" = {builtin!r} is not one of {", ".join(BUILTIN)}')
    return BUILTIN[builtin]()
