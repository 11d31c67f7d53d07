"""Build the project's FMUs with pythonfmu and complete their model descriptions."""

from __future__ import annotations

import shutil
import sys
import tempfile
import uuid
import zipfile
from importlib import metadata
from pathlib import Path

import pythonfmu
from pythonfmu import FmuBuilder

from ..common.ports import Port
from . import model_description
from .catalog import CATALOG, FmuSpec
from .documentation import index_html
from .native import PackageBuild, compile_package
from .shim import INNER_SUFFIX, ShimError, compile_shim
from .stage import FMUS_ROOT, sources_digest, stage


class BuildError(RuntimeError):
    """An FMU could not be built or does not validate."""


#: Namespace of the GUIDs: uuid5(GUID_NAMESPACE, "<model identifier>/<build hash>").
GUID_NAMESPACE = uuid.UUID("5b0e7a52-6d1c-4b7e-9a43-2f6f0f7c2d11")
LICENSE = FMUS_ROOT.parent / "LICENSE"


def project_version() -> str:
    """The installed project's version, for the FMUs' ``version`` and ``generationTool``."""
    try:
        return metadata.version("tailsitter-mrac")
    except metadata.PackageNotFoundError:
        return "0+unknown"


def identity(spec: FmuSpec, digest: str) -> dict[str, str]:
    """The identity attributes of an FMU built from sources of hash ``digest`` (FMI 2.0 section 2.2.1)."""
    version = project_version()
    return {
        "guid": "{" + str(uuid.uuid5(GUID_NAMESPACE, f"{spec.model_identifier}/{digest}")) + "}",
        "version": version,
        "author": "the tailsitter-mrac developers",
        "copyright": "Copyright (c) 2026 the tailsitter-mrac developers",
        "license": "MIT License (documentation/licenses/LICENSE.txt)",
        "generationTool": f"tailsitter-mrac {version} (PythonFMU {pythonfmu.__version__})",
    }


def _documentation(
    spec: FmuSpec, folder: Path, root: Path, ports: tuple[Port, ...], digest: str, hot: PackageBuild
) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    readme = root / spec.package / "README.md"
    text = readme.read_text() if readme.exists() else spec.description
    (folder / "README.md").write_text(text)
    (folder / "index.html").write_text(index_html(spec, ports, text, digest, hot))
    if LICENSE.exists():
        (folder / "licenses").mkdir(exist_ok=True)
        shutil.copy2(LICENSE, folder / "licenses" / "LICENSE.txt")
    return folder


def build_fmu(
    spec: FmuSpec,
    out_dir: Path,
    root: Path = FMUS_ROOT,
    ports: tuple[Port, ...] | None = None,
    status_shim: bool = True,
) -> Path:
    """Build ``<out_dir>/<ModelIdentifier>.fmu`` from ``<root>/<package>/`` and return its path.

    ``root`` is the ``fmus`` source folder (the project's by default); the port declarations are the
    project's (``spec.ports()``) unless ``ports`` gives them (a model of another folder, e.g. a test's).
    Every hot module is compiled inside the staged package for each CPython found
    (:func:`.native.compile_package`, cached); one that cannot be compiled ships as Python, said on stderr
    and in ``documentation/index.html``.
    Without ``status_shim`` the linux64 binary is pythonfmu's alone (see :data:`.shim.WITHOUT_SHIM`); with
    it, a shim that cannot be compiled is a BuildError.
    """
    ports = spec.ports() if ports is None else ports
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{spec.model_identifier}.fmu"
    with tempfile.TemporaryDirectory(prefix=f"tailsitter_{spec.package}_") as tmp:
        tmp_path = Path(tmp)
        try:  # first: a build that cannot have its shim fails before pythonfmu runs
            shim = compile_shim(tmp_path / "shim.so") if status_shim else None
        except ShimError as exc:
            raise BuildError(str(exc)) from None
        entry, package_root = stage(spec, tmp_path / "src", root)
        hot = compile_package(package_root)  # each hot module's extensions, named inside the staged package
        for problem in hot.problems:
            print(f"tailsitter build: {spec.model_identifier}: {' '.join(problem.split())[:400]}", file=sys.stderr)
        if hot.python_only():
            print(
                f"tailsitter build: {spec.model_identifier} ships {', '.join(hot.python_only())} as Python only",
                file=sys.stderr,
            )
        doc = _documentation(spec, tmp_path / "doc", root, ports, sources_digest(spec, root), hot)
        raw = FmuBuilder.build_FMU(
            entry,
            dest=tmp_path / "raw",
            project_files=[package_root],
            documentation_folder=doc,
            needsExecutionTool="false",
            canGetAndSetFMUstate="true",
            canSerializeFMUstate="true",
            canHandleVariableCommunicationStepSize="true" if spec.variable_step else "false",
        )
        digest = sources_digest(spec, root)
        with zipfile.ZipFile(raw) as src:
            xml = model_description.complete(
                src.read("modelDescription.xml"),
                ports,
                f"{spec.description} (tailsitter-mrac build {digest})",
                spec.stop_time,
                spec.step_size,
                identity(spec, digest),
            )
            linux = f"binaries/linux64/{spec.model_identifier}.so"
            partial = tmp_path / "completed.fmu"
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
                for item in src.infolist():
                    data = xml if item.filename == "modelDescription.xml" else src.read(item.filename)
                    if item.filename == linux and shim is not None:
                        # the shim is the FMU's binary; pythonfmu's binary sits beside it
                        dst.writestr(linux.removesuffix(".so") + INNER_SUFFIX, data)
                        data = shim.read_bytes()
                    dst.writestr(item.filename, data)
        shutil.move(str(partial), target)
    return target


def validate(path: Path) -> list[str]:
    """Problems fmpy finds in an FMU (an empty list means "No problems found")."""
    from fmpy.validation import validate_fmu

    return list(validate_fmu(str(path)))


def build_all(out_dir: Path, names: list[str] | None = None, status_shim: bool = True) -> list[Path]:
    """Build every FMU of the catalog (or those named) into ``out_dir`` and validate each."""
    built = []
    for spec in CATALOG:
        if names and spec.model_identifier not in names:
            continue
        path = build_fmu(spec, out_dir, status_shim=status_shim)
        problems = validate(path)
        if problems:
            raise BuildError(f"{path.name} does not validate: " + "; ".join(problems))
        built.append(path)
    return built
