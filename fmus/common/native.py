"""Load a model's hot module compiled ahead of time, or the same source as Python.

A hot module is a leaf module ``<name>.py`` with a ``<name>.pxd`` beside it that gives Cython the C types of
its functions and classes (Cython's pure-Python mode): the ``.py`` file is the definition, Cython compiles it
unchanged into an extension module ``<name>.<EXT_SUFFIX>`` at install and at ``tailsitter build``
(:mod:`fmus.packaging.native`), and a stamp ``<name>.<EXT_SUFFIX>.json`` beside the extension records the
digest of the ``.py`` and ``.pxd`` it was built from.

:func:`load` imports the extension when one for this interpreter is there, was built from the sources beside
it and loads; otherwise it runs the ``.py`` file and logs why, once per module and process (logger
``tailsitter.native``). ``TAILSITTER_NATIVE=0`` in the environment runs every hot module as Python (the tests
run both ways and compare them to the bit). Import hot modules only through :func:`load`: a plain ``import``
would take an extension built from other sources.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import logging
import os
import re
import sys
from pathlib import Path
from types import ModuleType

#: Environment variable: "0" runs every hot module as Python.
ENV = "TAILSITTER_NATIVE"
LOG = logging.getLogger("tailsitter.native")

#: How each loaded hot module runs: "compiled", or why it runs as Python.
STATUS: dict[str, str] = {}
_LOADING: set[Path] = set()  # the hot modules being loaded (a cycle of cimports ends there)


_CIMPORT = re.compile(r"^[ \t]*from[ \t]+([\w.]+)[ \t]+cimport[ \t]+([\w, \t]+)", re.MULTILINE)


def cimported(pxd: Path) -> list[Path]:
    """The ``.pxd`` files of the project's modules that ``pxd`` cimports (``from .core cimport T``, ``from . cimport
    core``, or by the absolute name of a package it lies in), which the extension's C code depends on too."""
    found = []
    for module, names in _CIMPORT.findall(Path(pxd).read_text()):
        if module.startswith("."):
            base = pxd.parent
            for _ in range(len(module) - len(module.lstrip(".")) - 1):
                base = base.parent
            parts = module.lstrip(".").split(".") if module.strip(".") else []
            candidates = [base.joinpath(*parts).with_suffix(".pxd")] if parts else []
            candidates += [base.joinpath(*parts, n.strip()).with_suffix(".pxd") for n in names.split(",") if n.strip()]
        else:
            top, *rest = module.split(".")
            roots = [d for d in pxd.parents if d.name == top]
            candidates = [roots[0].joinpath(*rest).with_suffix(".pxd")] if roots and rest else []
        found += [c for c in candidates if c.is_file() and c != pxd]
    return sorted(set(found))


def source_digest(py: Path) -> str:
    """sha256 of a hot module's ``.py`` and ``.pxd``, and of the project's ``.pxd`` files that one cimports (what its
    extension must have been built from)."""
    h = hashlib.sha256()
    pxd = py.with_suffix(".pxd")
    for path in (py, pxd, *cimported(pxd)):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def extension_path(py: Path) -> Path | None:
    """The extension module of this interpreter beside ``py`` (None if there is none)."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        candidate = py.with_name(py.stem + suffix)
        if candidate.is_file():
            return candidate
    return None


def stamp_path(extension: Path) -> Path:
    """The stamp beside an extension module: the digest of the sources it was built from."""
    return extension.with_name(extension.name + ".json")


def _exec(fullname: str, path: Path, loader: type | None = None) -> ModuleType:
    if loader is None:
        spec = importlib.util.spec_from_file_location(fullname, path)
    else:
        spec = importlib.util.spec_from_file_location(fullname, path, loader=loader(fullname, str(path)))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[fullname] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[fullname]
        raise
    return module


def _compiled(fullname: str, py: Path) -> tuple[ModuleType | None, str]:
    """The extension of ``py`` if it may run, else (None, why not)."""
    if os.environ.get(ENV, "1").strip() == "0":
        return None, f"{ENV}=0"
    extension = extension_path(py)
    if extension is None:
        tag = importlib.machinery.EXTENSION_SUFFIXES[0]
        return None, f"no compiled module for this interpreter ({tag}) beside {py.name}"
    try:
        stamp = json.loads(stamp_path(extension).read_text())
        built_from = stamp["source_sha256"]
    except (OSError, ValueError, KeyError, TypeError):
        return None, f"{extension.name} has no readable build stamp"
    try:
        digest = source_digest(py)
    except OSError:
        return None, f"{py.stem}.pxd is not beside {py.name}, so {extension.name} cannot be checked"
    if built_from != digest:
        return None, f"{extension.name} was built from other sources than {py.name} and {py.stem}.pxd"
    # The hot modules it cimports first, through load (a plain import by its initialization would take their
    # extensions unchecked); it runs compiled only beside theirs, whose C types it reads.
    root = py.parents[fullname.count(".")]
    for dep in cimported(py.with_suffix(".pxd")):
        if root not in dep.parents or dep.with_suffix(".py") in _LOADING:
            continue
        dep_package, _, dep_name = ".".join(dep.relative_to(root).with_suffix("").parts).rpartition(".")
        if not compiled(load(dep_package, dep_name)):
            return None, f"it cimports {dep_package}.{dep_name}, which runs as Python"
    try:
        return _exec(fullname, extension, importlib.machinery.ExtensionFileLoader), "compiled"
    except ImportError as exc:
        return None, f"{extension.name} did not load: {exc}"
    except Exception as exc:  # noqa: BLE001 - its initialization failed (e.g. a cimported type's size changed)
        return None, f"{extension.name} did not load: {type(exc).__name__}: {exc}"


def load(package: str, name: str) -> ModuleType:
    """The hot module ``package.name``: compiled if it may run (see the module's docstring), else as Python.

    Parameters
    ----------
    package:
        The importing module's ``__package__``.
    name:
        The module's name in that package, e.g. ``"core"``.
    """
    fullname = f"{package}.{name}"
    module = sys.modules.get(fullname)
    if module is not None:
        return module
    folder = Path(importlib.import_module(package).__file__ or "").parent
    py = folder / f"{name}.py"
    _LOADING.add(py)
    try:
        module, status = _compiled(fullname, py)
    finally:
        _LOADING.discard(py)
    if module is None:
        module = _exec(fullname, py)
        (LOG.info if status.startswith(ENV) else LOG.warning)("%s runs as Python: %s", fullname, status)
    STATUS[fullname] = status
    return module


def load_python(package: str, name: str) -> ModuleType:
    """A fresh copy of ``package.name`` run as Python, whatever is compiled (for tests comparing the two)."""
    folder = Path(importlib.import_module(package).__file__ or "").parent
    fullname = f"{package}.{name}__python"
    sys.modules.pop(fullname, None)
    return _exec(fullname, folder / f"{name}.py")


def compiled(module: ModuleType) -> bool:
    """True if ``module`` is an extension module (the compiled path)."""
    return isinstance(getattr(module, "__loader__", None), importlib.machinery.ExtensionFileLoader)
