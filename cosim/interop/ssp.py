"""Export a system of FMUs as an SSP 1.0 archive that third-party engines run unchanged.

The archive ``system.ssp`` (a zip file) holds

- ``SystemStructure.ssd``: one ``Component`` per component (``source="resources/<fmu>"``), its
  ``Connectors`` (every connected input and every output, so that engines which record
  connectors, such as fmpy.ssp, record every output), every ``Connection``, and a
  ``DefaultExperiment`` (start, stop and, as the Open Simulation Platform annotation libcosim reads,
  the fixed communication step);
- ``resources/<fmu>``: the FMUs, unchanged;
- ``resources/<component>.ssv``: the parameter values of each component as an SSP parameter set,
  bound to its component by a ``ParameterBinding``. Every set has the same name (``--parameter-set``,
  default :data:`PARAMETER_SET`) because ecos applies parameter sets by name across components;
  libcosim applies each component's first set; fmpy.ssp takes a system-level set as an argument,
  which :mod:`cosim.interop.engines` builds from these files.

Parameter names inside a ``.ssv`` are the FMU's variable names (relative to their component); value
types follow the model description (Real, Integer, Boolean, String, Enumeration by item name).
"""

from __future__ import annotations

import math
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from ..core.errors import SystemDescriptionError
from ..core.fmi import read_interface
from ..core.plan import auto_connections, check_connections
from ..core.system import Connection, System, fmu_path
from ..core.variables import Interface, Variable
from .bundle import pack_trajectories

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
#: Name of the parameter set every component's ``.ssv`` carries (ecos: ``init(parameter_set=...)``).
PARAMETER_SET = "tailsitter"

for _prefix, _uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP)):
    ET.register_namespace(_prefix, _uri)


def read_components(system: System, fmu_dir: Path | str) -> dict[str, Interface]:
    """Read every component's interface from its model description (no binary loaded)."""
    return {name: read_interface(name, fmu_path(fmu, fmu_dir))[0] for name, fmu in system.components.items()}


def resolve_connections(system: System, comps: dict[str, Interface]) -> list[Connection]:
    """The system's connections, with ``"auto"`` resolved as the kernel does, checked as the kernel checks them."""
    connections = auto_connections(comps) if system.connections is None else list(system.connections)
    check_connections(connections, comps, system.parameters)
    return connections


def _value_text(var: Variable, value: float | str | int | bool, where: str) -> str:
    """A parameter value as SSV writes it (an Enumeration by its item's name)."""
    v = var.convert(value, where.partition(".")[0])
    if var.type == "Real":
        if not math.isfinite(v):  # type: ignore[arg-type]
            raise SystemDescriptionError(f"{where} = {value!r} is not finite")
        return repr(v)
    if var.type == "Boolean":
        return "true" if v else "false"
    if var.type == "Enumeration":
        return next((n for n, i in var.items if i == v), str(v))
    return str(v)


def parameter_set_xml(name: str, values: dict[str, float | str | int | bool], comp: Interface) -> bytes:
    """An ``.ssv`` document: the values of one component's parameters, typed by its model description."""
    root = ET.Element(f"{{{SSV}}}ParameterSet", version="1.0", name=name)
    params = ET.SubElement(root, f"{{{SSV}}}Parameters")
    for var, value in values.items():
        info = comp.variable(var)
        if info.causality not in ("parameter", "input"):
            raise SystemDescriptionError(f"parameter {comp.name}.{var} is an {info.causality}, not a parameter/input")
        p = ET.SubElement(params, f"{{{SSV}}}Parameter", name=var)
        ET.SubElement(p, f"{{{SSV}}}{info.type}", value=_value_text(info, value, f"{comp.name}.{var}"))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def system_structure_xml(
    system: System,
    comps: dict[str, Interface],
    connections: list[Connection],
    start_time: float,
    stop_time: float,
    step: float,
    sources: dict[str, str],
    bindings: dict[str, str],
) -> bytes:
    """The ``SystemStructure.ssd`` document."""
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription", version="1.0", name=system.name)
    root.set("generationTool", "tailsitter-mrac (cosim.interop.ssp)")
    sys_el = ET.SubElement(root, f"{{{SSD}}}System", name=system.name)
    elements = ET.SubElement(sys_el, f"{{{SSD}}}Elements")
    connected_inputs = {(c.dst, c.dst_port) for c in connections}
    for name, comp in comps.items():
        el = ET.SubElement(
            elements, f"{{{SSD}}}Component", name=name, type="application/x-fmu-sharedlibrary", source=sources[name]
        )
        connectors = ET.SubElement(el, f"{{{SSD}}}Connectors")
        ports = [v for v in comp.inputs.values() if (name, v.name) in connected_inputs] + list(comp.outputs)
        for v in ports:
            conn = ET.SubElement(connectors, f"{{{SSD}}}Connector", name=v.name, kind=v.causality)
            typed = ET.SubElement(conn, f"{{{SSC}}}{v.type}")
            if v.type == "Enumeration" and v.declared_type:
                typed.set("name", v.declared_type)
        if name in bindings:
            pb = ET.SubElement(el, f"{{{SSD}}}ParameterBindings")
            ET.SubElement(pb, f"{{{SSD}}}ParameterBinding", source=bindings[name])
    conns = ET.SubElement(sys_el, f"{{{SSD}}}Connections")
    for c in connections:
        ET.SubElement(
            conns,
            f"{{{SSD}}}Connection",
            startElement=c.src,
            startConnector=c.src_port,
            endElement=c.dst,
            endConnector=c.dst_port,
        )
    exp = ET.SubElement(root, f"{{{SSD}}}DefaultExperiment", startTime=repr(float(start_time)))
    exp.set("stopTime", repr(float(stop_time)))
    notes = ET.SubElement(exp, f"{{{SSD}}}Annotations")
    note = ET.SubElement(notes, f"{{{SSC}}}Annotation", type="com.opensimulationplatform")
    algorithm = ET.SubElement(note, f"{{{OSP}}}Algorithm")
    ET.SubElement(algorithm, f"{{{OSP}}}FixedStepAlgorithm", baseStepSize=repr(float(step)))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_ssp(
    system: System,
    fmu_dir: Path | str,
    out: Path | str,
    stop_time: float,
    step: float,
    start_time: float = 0.0,
    parameter_set: str = PARAMETER_SET,
) -> Path:
    """Write ``system`` (FMUs from ``fmu_dir``) as the SSP 1.0 archive ``out``; return its path.

    A Reference FMU's CSV trajectory is packed into the archive's copy of that FMU (:mod:`.bundle`).
    """
    with tempfile.TemporaryDirectory(prefix="tailsitter_ssp_") as tmp:
        system, _ = pack_trajectories(system, fmu_dir, Path(tmp))
        return _export(system, fmu_dir, Path(out), stop_time, step, start_time, parameter_set)


def _export(
    system: System, fmu_dir: Path | str, out: Path, stop_time: float, step: float, start_time: float, parameter_set: str
) -> Path:
    if not (step > 0 and math.isfinite(step)):
        raise SystemDescriptionError(f"step = {step!r} must be a positive number of seconds")
    if not stop_time > start_time:
        raise SystemDescriptionError(f"stop time {stop_time!r} must be after the start time {start_time!r}")
    comps = read_components(system, fmu_dir)
    connections = resolve_connections(system, comps)
    sources: dict[str, str] = {}
    files: dict[str, Path] = {}
    for name in comps:
        path = fmu_path(system.components[name], fmu_dir)
        arcname = f"resources/{path.name}"
        if arcname in files and files[arcname].resolve() != path.resolve():
            raise SystemDescriptionError(f"two different FMUs are named {path.name}")
        files[arcname] = path
        sources[name] = arcname
    documents: dict[str, bytes] = {}
    bindings: dict[str, str] = {}
    for name, values in system.parameters.items():
        if values:
            bindings[name] = f"resources/{name}.ssv"
            documents[bindings[name]] = parameter_set_xml(parameter_set, values, comps[name])
    ssd = system_structure_xml(system, comps, connections, start_time, stop_time, step, sources, bindings)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        for arcname, data in documents.items():
            zf.writestr(arcname, data)
        for arcname, path in files.items():
            zf.write(path, arcname)
    tmp.replace(out)
    return out
