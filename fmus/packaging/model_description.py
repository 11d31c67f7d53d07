"""Complete the modelDescription.xml that pythonfmu writes.

pythonfmu 0.7 writes no units, no InitialUnknowns and no output dependencies
(docs/design.md section 3), so ``fmpy validate`` fails on it and a host cannot
order direct-feedthrough FMUs. This module adds, from the model's port
declarations (:mod:`fmus.common.ports`):

- ``UnitDefinitions`` and a ``unit`` on every Real variable, with ``min`` and
  ``max`` from the declared valid range, ``displayUnit="deg"`` on angles (a
  ``DisplayUnit`` of ``rad``) and a ``nominal`` where the typical magnitude is
  far from 1 (:meth:`fmus.common.ports.Port.typical`);
- ``Outputs`` with ``dependencies`` that tell the truth (the inputs each
  output depends on directly; ``""`` for none, as for the plant);
- ``InitialUnknowns``: every output (outputs are ``initial="calculated"``),
  depending on its direct inputs and on the parameters;
- every choice (:attr:`fmus.common.ports.Port.choices`, registered as an Integer: pythonfmu 0.7 has no
  Enumeration) as an Enumeration (FMI 2.0 section 2.2.3): a ``SimpleType`` in ``TypeDefinitions`` with one
  ``Item`` per choice (value 1..n, its own description) and ``<Enumeration declaredType=... start=...>``;
- the model description and the default experiment;
- the FMU's identity (FMI 2.0 section 2.2.1): a GUID derived from the build hash (the same sources give the
  same GUID; pythonfmu writes a fresh uuid1, which embeds the build host's MAC address), version, author,
  copyright, license and a generationTool that names this project;
- every Real start value as Python's repr of the double, which C's strtod and Python's float() read back
  to the same double (pythonfmu writes 16 significant digits: +-1.797693134862316e+308 reads as +-inf).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from ..common.ports import INPUT, OUTPUT, PARAMETER, Port, output_dependencies

#: Base-unit exponents (and factor) of every unit the ports may use (FMI 2.0 section 2.2.2). The names are
#: Modelica's notation; the controller's matrix entries have the units their equations give them
#: (:mod:`fmus.controller.specs`: quadratic forms dimensionless, so P and the Lyapunov functions carry s).
UNITS: dict[str, dict[str, float]] = {
    "1": {},
    # signals, states and physical parameters
    "s": {"s": 1},
    "m": {"m": 1},
    "m2": {"m": 2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "rad.s": {"rad": 1, "s": 1},
    "m.s": {"m": 1, "s": 1},
    "1/rad": {"rad": -1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "1/s3": {"s": -3},
    "kg": {"kg": 1},
    "kg/m3": {"kg": 1, "m": -3},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/s": {"kg": 1, "m": 1, "s": -3},
    "N2": {"kg": 2, "m": 2, "s": -4},
    "deg": {"rad": 1, "factor": math.pi / 180.0},
    # weights of dimensionless quadratic forms, 1/([x_i][x_j]): M, Q, Q_transient, Q_LQR, Q_y, M~
    "1/rad2": {"rad": -2},
    "s/rad2": {"s": 1, "rad": -2},
    "s2/rad2": {"s": 2, "rad": -2},
    "1/m2": {"m": -2},
    "s/m2": {"s": 1, "m": -2},
    "s2/m2": {"s": 2, "m": -2},
    "1/(m.rad)": {"m": -1, "rad": -1},
    "s/(m.rad)": {"s": 1, "m": -1, "rad": -1},
    "s2/(m.rad)": {"s": 2, "m": -1, "rad": -1},
    "1/(rad2.s)": {"rad": -2, "s": -1},
    "1/(rad2.s2)": {"rad": -2, "s": -2},
    "1/(m2.s)": {"m": -2, "s": -1},
    "1/(m2.s2)": {"m": -2, "s": -2},
    "1/(m.rad.s)": {"m": -1, "rad": -1, "s": -1},
    "1/(m.rad.s2)": {"m": -1, "rad": -1, "s": -2},
    # weights of u (R of (11)): 1/[u]^2
    "1/(N2.m2)": {"kg": -2, "m": -4, "s": 4},
    "1/N2": {"kg": -2, "m": -2, "s": 4},
    # adaptation rates of (8), (29): [u]^2/([pi_i]^2 s)
    "N2.m2/(rad2.s)": {"kg": 2, "m": 4, "s": -5, "rad": -2},
    "N2.m2.s/rad2": {"kg": 2, "m": 4, "s": -3, "rad": -2},
    "N2.m2.s3/rad2": {"kg": 2, "m": 4, "s": -1, "rad": -2},
    "N2.s3/m4": {"kg": 2, "m": -2, "s": -1},
    "N2.s3/(m4.rad2)": {"kg": 2, "m": -2, "s": -1, "rad": -2},
    "N2/(m2.s)": {"kg": 2, "s": -5},
    "N2.s/m2": {"kg": 2, "s": -3},
    "N2.s3/m2": {"kg": 2, "s": -1},
    # entries of A~_transient, [x_i]/(s [x_j])
    "rad/m": {"rad": 1, "m": -1},
    "rad.s/m": {"rad": 1, "s": 1, "m": -1},
    "rad/(m.s)": {"rad": 1, "m": -1, "s": -1},
    "rad/(m.s2)": {"rad": 1, "m": -1, "s": -2},
    "rad/(m.s3)": {"rad": 1, "m": -1, "s": -3},
    "m/rad": {"m": 1, "rad": -1},
    "m.s/rad": {"m": 1, "s": 1, "rad": -1},
    "m/(rad.s)": {"m": 1, "rad": -1, "s": -1},
    "m/(rad.s2)": {"m": 1, "rad": -1, "s": -2},
    "m/(rad.s3)": {"m": 1, "rad": -1, "s": -3},
    # entries of D_p, [y_i]/[u_j]
    "rad/(N.m)": {"rad": 1, "kg": -1, "m": -2, "s": 2},
    "rad/N": {"rad": 1, "kg": -1, "m": -1, "s": 2},
    "m/N": {"kg": -1, "s": 2},
    "1/N": {"kg": -1, "m": -1, "s": 2},
}

#: Display units (FMI 2.0 section 2.2.2: display value = factor * value): angles are shown in degrees.
DISPLAY_UNITS: dict[str, tuple[str, float]] = {"rad": ("deg", 180.0 / math.pi)}

# Order of the children of fmiModelDescription in the FMI 2.0 schema.
_ORDER = (
    "ModelExchange",
    "CoSimulation",
    "UnitDefinitions",
    "TypeDefinitions",
    "LogCategories",
    "DefaultExperiment",
    "VendorAnnotations",
    "ModelVariables",
    "ModelStructure",
)


def _unit_definitions(units: list[str]) -> ET.Element:
    node = ET.Element("UnitDefinitions")
    for name in units:
        if name not in UNITS:
            raise ValueError(f"unit {name!r} has no definition in fmus.packaging.model_description.UNITS")
        unit = ET.SubElement(node, "Unit", name=name)
        exponents = {k: v for k, v in UNITS[name].items()}
        factor = exponents.pop("factor", None)
        attrs = {k: str(int(v)) for k, v in exponents.items()}
        if factor is not None:
            attrs["factor"] = repr(factor)
        if attrs:
            ET.SubElement(unit, "BaseUnit", attrs)
        if name in DISPLAY_UNITS:
            display, scale = DISPLAY_UNITS[name]
            ET.SubElement(unit, "DisplayUnit", name=display, factor=repr(scale))
    return node


def _type_definitions(ports: tuple[Port, ...]) -> ET.Element | None:
    """``TypeDefinitions`` with one Enumeration ``SimpleType`` per choice (FMI 2.0 section 2.2.3), or None."""
    choices = [p for p in ports if p.choices]
    if not choices:
        return None
    node = ET.Element("TypeDefinitions")
    for port in choices:
        simple = ET.SubElement(node, "SimpleType", name=port.type_name, description=port.description)
        enum = ET.SubElement(simple, "Enumeration")
        for value, (item, text) in enumerate(zip(port.choices, port.items, strict=True), start=1):
            ET.SubElement(enum, "Item", name=item, value=str(value), description=text)
    if len({p.type_name for p in choices}) != len(choices):
        raise ValueError(f"two choices share a type name: {sorted(p.type_name for p in choices)}")
    return node


def _as_enumeration(sv: ET.Element, port: Port) -> None:
    """Turn the Integer pythonfmu wrote for a choice into ``<Enumeration declaredType=... start=...>``."""
    typed = sv[0]
    if typed.tag != "Integer":
        raise ValueError(f"choice {port.name}: pythonfmu wrote a {typed.tag}, not the Integer of its item value")
    start = port.item_value(port.start)
    if typed.get("start") != str(start):
        raise ValueError(f"choice {port.name}: start {typed.get('start')!r} is not its item value {start}")
    sv.remove(typed)
    sv.insert(0, ET.Element("Enumeration", declaredType=port.type_name, start=str(start)))


def complete(
    xml_text: bytes | str,
    ports: tuple[Port, ...],
    description: str,
    stop_time: float,
    step: float,
    identity: dict[str, str] | None = None,
) -> bytes:
    """Return the completed model description for a model declared by ``ports``.

    ``identity`` sets attributes of ``fmiModelDescription`` (guid, version, author, copyright, license,
    generationTool).
    """
    root = ET.fromstring(xml_text)
    root.set("description", description)
    for key, value in (identity or {}).items():
        root.set(key, value)
    variables = root.find("ModelVariables")
    if variables is None:
        raise ValueError("modelDescription.xml has no ModelVariables")
    scalars = list(variables)
    names = [sv.get("name") for sv in scalars]
    if names != [p.name for p in ports]:
        raise ValueError(f"variables of the model description {names} differ from the declared ports")
    index = {p.name: i + 1 for i, p in enumerate(ports)}

    used_units: list[str] = []
    for sv, port in zip(scalars, ports, strict=True):
        if not sv.get("description"):
            sv.set("description", port.description)
        if port.kind == "Real":
            if not port.unit:
                raise ValueError(f"Real port {port.name} has no unit")
            sv[0].set("unit", port.unit)
            if port.unit in DISPLAY_UNITS:
                sv[0].set("displayUnit", DISPLAY_UNITS[port.unit][0])
            nominal = port.typical()
            if nominal is not None:
                if not (math.isfinite(nominal) and nominal > 0.0):
                    raise ValueError(f"Real port {port.name}: nominal = {nominal!r} must be finite and > 0")
                sv[0].set("nominal", repr(float(nominal)))
            if port.causality != OUTPUT:
                sv[0].set("start", repr(float(port.start)))
            for attr, bound in (("min", port.low), ("max", port.high)):
                if bound is not None and math.isfinite(bound):
                    sv[0].set(attr, repr(float(bound)))
            if port.unit not in used_units:
                used_units.append(port.unit)
        if port.choices:
            _as_enumeration(sv, port)
        if port.causality == OUTPUT:
            sv.set("initial", "calculated")

    replaced = ("UnitDefinitions", "TypeDefinitions", "DefaultExperiment", "ModelStructure")
    for old in [e for tag in replaced for e in root.findall(tag)]:
        root.remove(old)
    root.append(_unit_definitions(sorted(used_units)))
    types = _type_definitions(ports)
    if types is not None:
        root.append(types)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=repr(float(stop_time)), stepSize=repr(step))

    structure = ET.SubElement(root, "ModelStructure")
    deps = output_dependencies(ports)
    outputs = [p for p in ports if p.causality == OUTPUT]
    if outputs:
        out_node = ET.SubElement(structure, "Outputs")
        for p in outputs:
            for name in deps[p.name]:
                if name not in index or ports[index[name] - 1].causality != INPUT:
                    raise ValueError(f"output {p.name} depends on {name!r}, which is not an input")
            ET.SubElement(
                out_node,
                "Unknown",
                index=str(index[p.name]),
                dependencies=" ".join(str(index[n]) for n in deps[p.name]),
            )
        # At initialization an output may also depend on any parameter (initial state, gains).
        parameters = [str(index[p.name]) for p in ports if p.causality == PARAMETER]
        init_node = ET.SubElement(structure, "InitialUnknowns")
        for p in outputs:
            known = [str(index[n]) for n in deps[p.name]] + parameters
            ET.SubElement(init_node, "Unknown", index=str(index[p.name]), dependencies=" ".join(known))

    children = sorted(root, key=lambda e: _ORDER.index(e.tag) if e.tag in _ORDER else len(_ORDER))
    for child in list(root):
        root.remove(child)
    root.extend(children)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
