"""Stage an FMU's Python sources under names no other FMU ships.

pythonfmu runs every FMU of a process in one interpreter with one
``sys.modules`` (docs/design.md section 3): two FMUs that ship a module of the same
name break each other. So each FMU ships the model folder and ``fmus/common``
inside a top-level package named after the model *and a hash of the shipped
sources*: ``ts_plant_1a2b3c4d5e``. Two builds of different code can never
collide, the installed project (``fmus``) is never picked up instead of the
FMU's own copy, and the sources keep their relative imports unchanged.

pythonfmu 0.7 finds the slave class by executing the entry module and taking
the class with the deepest ``Fmi2Slave`` ancestry defined in it, then reads it
from the module; the entry module below defines that class as a subclass of
the model's slave class (it must define a function, or the loader's handling
of the module dictionary fails on a second instantiation — measured).
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pythonfmu

from .catalog import FmuSpec

FMUS_ROOT = Path(__file__).resolve().parent.parent
SHARED_PACKAGES = ("common",)
#: The source files an FMU ships (and its build hash covers): a hot module's ``.pxd`` with its ``.py``.
SHIPPED_SUFFIXES = (".py", ".pxd", ".md", ".csv", ".json")
#: The end of an extension's build stamp (fmus.common.native.stamp_path): built, not a source.
STAMP_SUFFIX = ".so.json"

ENTRY_TEMPLATE = '''"""FMU entry module written by `tailsitter build` for {model} (sources hash {digest}).

The model is {package}.{sub}.slave.{model}, shipped beside this file. A package the model needs but the
host's Python lacks (numpy, scipy) is named, with that Python, in the fatal message of fmi2Instantiate.
"""

import sys

try:
    from {package}.{sub}.slave import {model} as _Model
except ImportError as _exc:
    raise ImportError(
        f"{model} needs the Python package {{(_exc.name or str(_exc))!r}}, which the host's Python cannot import "
        f"(Python {{sys.version.split()[0]}} at {{sys.prefix}}, executable {{sys.executable}}): install it into "
        f"that Python (pip install numpy scipy)"
    ) from None


class {model}(_Model):
    """{description}"""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
'''


def source_files(spec: FmuSpec, root: Path = FMUS_ROOT) -> list[tuple[str, Path]]:
    """The source files an FMU ships: (path inside the staged package, source path), sorted.

    ``root`` is the ``fmus`` folder to take them from (the project's by default). Compiled extensions beside
    the sources are not among them: the build compiles its own inside the staged package (:mod:`.native`).
    """
    files: list[tuple[str, Path]] = []
    for sub in (*SHARED_PACKAGES, spec.package):
        folder = Path(root) / sub
        for path in sorted(folder.rglob("*")):
            if (
                path.is_file()
                and path.suffix in SHIPPED_SUFFIXES
                and not path.name.endswith(STAMP_SUFFIX)
                and "__pycache__" not in path.parts
            ):
                files.append((f"{sub}/{path.relative_to(folder).as_posix()}", path))
    return sorted(files)


def sources_digest(spec: FmuSpec, root: Path = FMUS_ROOT, length: int = 10) -> str:
    """Hash of everything the FMU ships (its sources, and the pythonfmu version)."""
    h = hashlib.sha256(f"pythonfmu {pythonfmu.__version__}\n".encode())
    for rel, path in source_files(spec, root):
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:length]


def stage(spec: FmuSpec, workdir: Path, root: Path = FMUS_ROOT) -> tuple[Path, Path]:
    """Copy the FMU's sources (from ``root``) into ``workdir``; return (entry script, staged package folder)."""
    digest = sources_digest(spec, root)
    package = f"ts_{spec.package}_{digest}"
    package_dir = Path(workdir) / package
    if package_dir.exists():
        shutil.rmtree(package_dir)
    package_dir.mkdir(parents=True)
    (package_dir / "__init__.py").write_text(f'"""Sources of the {spec.model_identifier} FMU (hash {digest})."""\n')
    for rel, path in source_files(spec, root):
        dest = package_dir / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(path, dest)
    entry = Path(workdir) / f"{package}_fmu.py"
    entry.write_text(
        ENTRY_TEMPLATE.format(
            model=spec.model_identifier,
            digest=digest,
            package=package,
            sub=spec.package,
            description=spec.description,
        )
    )
    return entry, package_dir
