"""The built-in systems of the tail-sitter loop (DESIGN.md section 1), by name, and system files.

``closed-loop`` is reference -> controller -> allocator -> plant -> back; ``closed-loop-ideal`` the labelled
diagnostic without the allocator; ``open-loop`` the plant alone. :func:`load` takes one of these names or a
JSON system file (:mod:`cosim.core.system`).
"""

from __future__ import annotations

from pathlib import Path

from fmus.allocator.ports import PORTS as ALLOCATOR
from fmus.common.ports import INPUT, OUTPUT, Port
from fmus.controller.ports import PORTS as CONTROLLER
from fmus.plant.ports import PORTS as PLANT
from fmus.reference.ports import PORTS as REFERENCE

from ..core.errors import SystemDescriptionError
from ..core.system import Connection, System, read


def links(src: str, src_ports: tuple[Port, ...], dst: str, dst_ports: tuple[Port, ...]) -> list[Connection]:
    """Connect every input of ``dst`` to the output of ``src`` of the same name (in ``dst``'s input order)."""
    outputs = {p.name for p in src_ports if p.causality == OUTPUT}
    return [Connection(src, p.name, dst, p.name) for p in dst_ports if p.causality == INPUT and p.name in outputs]


def closed_loop() -> System:
    """The default loop of DESIGN.md section 1: reference -> controller -> allocator -> plant -> back.

    Every link joins ports of the same name, as the models declare them (``fmus/*/ports.py``).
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
    return System(components, connections, {}, "closed-loop")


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
    return System(components, connections, {}, "closed-loop-ideal")


def open_loop() -> System:
    """The plant alone; its thrust inputs keep their start values (hover) unless set."""
    return System({"plant": "QuadBiplane.fmu"}, [], {}, "open-loop")


BUILTIN = {"closed-loop": closed_loop, "closed-loop-ideal": closed_loop_ideal, "open-loop": open_loop}


def load(source: str | Path) -> System:
    """A built-in system by name (``closed-loop``, ``open-loop``) or a JSON system file."""
    if str(source) in BUILTIN:
        return BUILTIN[str(source)]()
    if not Path(source).exists():
        raise SystemDescriptionError(f"system {str(source)!r} is neither a built-in ({', '.join(BUILTIN)}) nor a file")
    return read(source)
