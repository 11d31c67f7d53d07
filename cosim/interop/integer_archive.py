"""A copy of an SSP archive with every FMI Enumeration declared as the Integer it travels as, for libcosim and ecos.

Neither libcosim nor ecos knows an Enumeration variable (FMI 2.0 section 2.2.3): libcosim lists none of an
FMU's variables of that type and aborts the process in its SSP parser on an ``ssv:Enumeration``
("ssp_parser.cpp:69: Internal error"); ecos finds "no int property" of that name and refuses "Unknown XML node
in ssv:Parameter". An Enumeration travels as an Integer (FMI 2.0 section 2.1.7: fmi2SetInteger, fmi2GetInteger
of the item's value), so a copy in which each FMU's modelDescription.xml declares ``<Integer start=...>`` where
it declared ``<Enumeration declaredType=... start=...>``, and each ``.ssv`` gives ``ssv:Integer`` of the item's
value where it named the item, runs the same FMU code with the same values in both. Only the XML changes: the
binaries, resources and GUIDs are the archive's own.
"""

from __future__ import annotations

import io
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from xml.etree import ElementTree as ET

from ..core.errors import TailsitterError
from .ssp import SSD, SSV


def _integer_description(xml: bytes) -> tuple[bytes, dict[str, dict[str, int]]]:
    """A modelDescription.xml with its Enumeration variables as Integers, and each one's items (name -> value)."""
    root = ET.fromstring(xml)
    types = {
        t.get("name"): {i.get("name", ""): int(i.get("value", "0")) for i in t.iter("Item")}
        for t in root.iter("SimpleType")
        if t.find("Enumeration") is not None
    }
    items = {}
    for sv in root.iter("ScalarVariable"):
        typed = sv[0] if len(sv) else None
        if typed is None or typed.tag != "Enumeration":
            continue
        items[sv.get("name", "")] = types.get(typed.get("declaredType"), {})
        attrs = {k: v for k, v in typed.attrib.items() if k in ("start", "min", "max")}
        sv.remove(typed)
        sv.insert(0, ET.Element("Integer", attrs))
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True), items


def _integer_fmu(data: bytes) -> tuple[bytes, dict[str, dict[str, int]]]:
    """An FMU (zip bytes) whose modelDescription.xml declares its Enumerations as Integers, and their items."""
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        description, items = _integer_description(src.read("modelDescription.xml"))
        for member in src.infolist():
            dst.writestr(member, description if member.filename == "modelDescription.xml" else src.read(member))
    return out.getvalue(), items


def _integer_ssv(data: bytes, items: dict[str, dict[str, int]], where: str) -> bytes:
    """A ``.ssv`` document with each ``ssv:Enumeration`` as the ``ssv:Integer`` of its item's value."""
    root = ET.fromstring(data)
    for p in root.iter(f"{{{SSV}}}Parameter"):
        typed = next(iter(p), None)
        if typed is None or typed.tag != f"{{{SSV}}}Enumeration":
            continue
        name, item = p.get("name", ""), typed.get("value", "")
        known = items.get(name, {})
        if item not in known:
            raise TailsitterError(f"{where}: {name} = {item!r} is not an item of its Enumeration ({', '.join(known)})")
        p.remove(typed)
        ET.SubElement(p, f"{{{SSV}}}Integer", value=str(known[item]))
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


@contextmanager
def integer_archive(path: Path | str) -> Iterator[Path]:
    """The archive ``path`` as libcosim and ecos can run it (module docstring), in a temporary folder for the
    duration of the ``with``: the archive itself when it declares no Enumeration."""
    with zipfile.ZipFile(path) as src:
        root = ET.fromstring(src.read("SystemStructure.ssd"))
        ns = {"ssd": SSD}
        components = root.findall("ssd:System/ssd:Elements/ssd:Component", ns)
        fmus = {c.get("source", ""): c for c in components}
        members = {m.filename: src.read(m) for m in src.infolist()}
    if not any(b"<Enumeration" in _description(members[f]) for f in fmus if f in members):
        yield Path(path)
        return
    items: dict[str, dict[str, dict[str, int]]] = {}  # component -> variable -> item -> value
    for source, comp in fmus.items():
        members[source], items[comp.get("name", "")] = _integer_fmu(members[source])
    for comp in components:
        for binding in comp.findall("ssd:ParameterBindings/ssd:ParameterBinding", ns):
            ssv = binding.get("source", "")
            members[ssv] = _integer_ssv(members[ssv], items[comp.get("name", "")], f"{Path(path).name}: {ssv}")
    with tempfile.TemporaryDirectory(prefix="tailsitter_ssp_") as tmp:
        copy = Path(tmp) / Path(path).name
        with zipfile.ZipFile(copy, "w", zipfile.ZIP_DEFLATED) as dst:
            for name, data in members.items():
                dst.writestr(name, data)
        yield copy


def _description(fmu: bytes) -> bytes:
    with zipfile.ZipFile(io.BytesIO(fmu)) as z:
        return z.read("modelDescription.xml")
