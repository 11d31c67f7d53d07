"""Small FMUs of our own for the kernel's tests: ``Typed`` (pythonfmu, every variable type, failures on
demand, built through the project's build with its status shim) and ``Stair`` (C, ends the simulation
itself). Built in seconds into a folder; ``Typed``'s slave class is also importable, to run it in process.
"""

from __future__ import annotations

import importlib
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy

from fmus.packaging.build import build_fmu
from fmus.packaging.catalog import FmuSpec

HERE = Path(__file__).resolve().parent / "fmus"
PROJECT_COMMON = Path(__file__).resolve().parents[1] / "fmus" / "common"
#: Name of the importable package the test models are staged into (beside a copy of fmus/common).
PACKAGE = "tailsitter_testfmus"


def stage_models(root: Path) -> Path:
    """``root/<PACKAGE>/`` holding fmus/common and the test models, importable once ``root`` is on sys.path."""
    pkg = Path(root) / PACKAGE
    if not pkg.exists():
        pkg.mkdir(parents=True)
        (pkg / "__init__.py").write_text('"""Test models."""\n')
        shutil.copytree(PROJECT_COMMON, pkg / "common", ignore=shutil.ignore_patterns("__pycache__"))
        shutil.copytree(HERE / "typed", pkg / "typed", ignore=shutil.ignore_patterns("__pycache__"))
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    return pkg


def typed_module(root: Path, name: str):  # noqa: ANN201 - a module
    """``ports`` or ``slave`` of the staged Typed model."""
    stage_models(root)
    return importlib.import_module(f"{PACKAGE}.typed.{name}")


def build_typed(out_dir: Path, root: Path) -> Path:
    """``out_dir/Typed.fmu``, its ``mode*`` variables declared as the Enumeration ``Mode``."""
    pkg = stage_models(root)
    ports = typed_module(root, "ports")
    path = build_fmu(FmuSpec("Typed", "typed", "every FMI 2.0 type; failures on demand"), out_dir, pkg, ports.PORTS)
    _declare_enumerations(path, ports.ENUMERATIONS, ports.MODES)
    return path


def _declare_enumerations(path: Path, names: tuple[str, ...], items: tuple[str, ...]) -> None:
    """Rewrite the Integer variables ``names`` as Enumerations of type ``Mode`` (values 1..n) in the FMU."""
    with zipfile.ZipFile(path) as z:
        files = {i.filename: z.read(i.filename) for i in z.infolist()}
    xml = files["modelDescription.xml"].decode()
    for name in names:
        pattern = rf'(<ScalarVariable name="{re.escape(name)}"[^>]*>\s*)<Integer'
        xml, n = re.subn(pattern, r'\1<Enumeration declaredType="Mode"', xml)
        assert n == 1, name
    items_xml = "".join(f'<Item name="{n}" value="{i + 1}"/>' for i, n in enumerate(items))
    enum = f'<SimpleType name="Mode"><Enumeration>{items_xml}</Enumeration></SimpleType>'
    types = f"<TypeDefinitions>{enum}</TypeDefinitions>"
    anchor = "<LogCategories" if "<LogCategories" in xml else "<DefaultExperiment"
    xml = xml.replace(anchor, types + anchor, 1)
    files["modelDescription.xml"] = xml.encode()
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)


def build_stair(out_dir: Path) -> Path:
    """``out_dir/Stair.fmu`` compiled from tests/fmus/stair/stair.c with the C compiler."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    work = out_dir / "stair_build"
    binary = work / "binaries" / "linux64" / "Stair.so"
    binary.parent.mkdir(parents=True, exist_ok=True)
    headers = Path(fmpy.__file__).parent / "c-code"
    cmd = ["gcc", "-shared", "-fPIC", "-O1", f"-I{headers}", str(HERE / "stair" / "stair.c"), "-o", str(binary), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True)
    path = out_dir / "Stair.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(HERE / "stair" / "modelDescription.xml", "modelDescription.xml")
        z.write(binary, "binaries/linux64/Stair.so")
    shutil.rmtree(work)
    return path
