"""What made a result: the project's version and commit, the FMUs' build hashes, the package versions.

Every results folder (``simulate``, ``compare``, ``campaign``) records :func:`record`, so that a number can be
traced to the code and the numerical stack that computed it. :func:`code_digest` is the hash a campaign
worker reports on first contact: two processes with the same digest run the same model and master code.
"""

from __future__ import annotations

import functools
import hashlib
import platform
import re
import subprocess
import sys
import zipfile
from collections.abc import Iterable, Mapping
from importlib import metadata
from pathlib import Path

#: The project's checkout (or install) root: the folder that holds ``cosim/`` and ``fmus/``.
ROOT = Path(__file__).resolve().parent.parent

#: The packages whose versions can change a number, in the order they are reported.
PACKAGES = ("numpy", "scipy", "fmpy", "pythonfmu", "cvxpy", "clarabel", "dask", "distributed", "pandas", "pyarrow")

#: Files that make up the code: what :func:`code_digest` hashes under ``cosim/`` and ``fmus/`` (a hot module's
#: ``.pxd`` with its ``.py``; not a compiled extension's build stamp ``*.so.json``, which is built, not code).
CODE_SUFFIXES = (".py", ".pxd", ".json", ".csv", ".c", ".h")

_BUILD = re.compile(r"\(tailsitter-mrac build ([0-9a-f]+)\)")


def package_versions(names: Iterable[str] = PACKAGES) -> dict[str, str | None]:
    """Installed version of each package (None where it is not installed), plus Python's."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def project_version() -> str:
    """The installed project's version (``tailsitter-mrac``), or ``"unknown"`` when it is not installed."""
    try:
        return metadata.version("tailsitter-mrac")
    except metadata.PackageNotFoundError:
        return "unknown"


def git_state(root: Path = ROOT) -> dict[str, object]:
    """``{"commit": sha or None, "dirty": bool or None}`` of the checkout at ``root`` (None outside git)."""

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return {"commit": None, "dirty": None}
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit.strip(), "dirty": None if status is None else bool(status.strip())}


def _files(root: Path) -> list[tuple[str, Path]]:
    files = []
    for top in ("cosim", "fmus"):
        for path in sorted((root / top).rglob("*")):
            if path.is_file() and path.suffix in CODE_SUFFIXES and "__pycache__" not in path.parts:
                if path.name.endswith(".so.json"):
                    continue
                files.append((path.relative_to(root).as_posix(), path))
    return sorted(files)


@functools.lru_cache(maxsize=4)
def code_digest(root: Path = ROOT) -> str:
    """SHA-256 (16 hex digits) of every code file under ``root``'s ``cosim/`` and ``fmus/`` (path and bytes)."""
    h = hashlib.sha256()
    for rel, path in _files(Path(root)):
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def source_hashes() -> dict[str, str]:
    """Build hash of each catalogued FMU from the installed sources (what ``tailsitter build`` would write)."""
    from fmus.packaging.catalog import CATALOG
    from fmus.packaging.stage import sources_digest

    return {spec.model_identifier: sources_digest(spec) for spec in CATALOG}


def fmu_build_hash(path: Path | str) -> str | None:
    """The build hash an FMU built by this project carries in its modelDescription, or None (another FMU's)."""
    try:
        with zipfile.ZipFile(path) as z:
            head = z.read("modelDescription.xml")[:4096].decode("utf-8", "replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return None
    m = _BUILD.search(head)
    return m.group(1) if m else None


def stale_components(files: Mapping[str, Path]) -> list[dict[str, str]]:
    """The project FMUs among ``files`` (component -> FMU file) built from other sources than the installed ones.

    One entry per such component: ``component``, ``fmu`` (the file), ``model``, ``built`` (the build hash its
    modelDescription carries) and ``sources`` (the installed sources' hash). A file that does not exist, whose
    name is not a catalogued model, or that carries no build hash (not this project's FMU) is not listed.
    """
    from fmus.packaging.catalog import CATALOG
    from fmus.packaging.stage import sources_digest

    specs = {s.model_identifier: s for s in CATALOG}
    out = []
    for component, path in files.items():
        model = Path(path).name.removesuffix(".fmu")
        if model not in specs or not Path(path).is_file():
            continue
        built = fmu_build_hash(path)
        sources = sources_digest(specs[model])
        if built is not None and built != sources:
            out.append({"component": component, "fmu": str(path), "model": model, "built": built, "sources": sources})
    return out


def builds_needed(
    fmu_dir: Path | str, filenames: Iterable[str], force: bool = False, allow_stale: bool = False
) -> tuple[list[str], list[str]]:
    """(missing, stale): the catalogued models among ``filenames`` (``QuadBiplane.fmu``, ...) to build into
    ``fmu_dir``: those without a file there (every one if ``force``), and those whose file's build hash is not the
    installed sources' (none if ``allow_stale``), with one line on stderr each. A file without a build hash is
    not this project's FMU and is left as it is."""
    from fmus.packaging.catalog import CATALOG

    known = {f"{s.model_identifier}.fmu": s.model_identifier for s in CATALOG}
    named = [known[f] for f in dict.fromkeys(filenames) if f in known]
    missing = [m for m in named if force or not (Path(fmu_dir) / f"{m}.fmu").exists()]
    stale: list[str] = []
    if not allow_stale:
        sources = source_hashes()
        for model in (m for m in named if m not in missing):
            path = Path(fmu_dir) / f"{model}.fmu"
            built = fmu_build_hash(path)
            if built is not None and built != sources[model]:
                print(
                    f"rebuilding stale {path}: built from sources {built}, the installed sources are {sources[model]}",
                    file=sys.stderr,
                )
                stale.append(model)
    if missing:
        print(f"building {', '.join(missing)} into {fmu_dir}", file=sys.stderr)
    return missing, stale


def hot_modules_in_process(root: Path = ROOT) -> dict[str, str]:
    """How each hot module of the installed ``fmus`` runs in this process: ``"compiled"``, or why it runs as
    Python (:data:`fmus.common.native.STATUS`; a module not loaded yet is loaded here, as its model would)."""
    from fmus.common import native as loader
    from fmus.packaging.native import hot_modules

    out = {}
    for py in hot_modules(Path(root) / "fmus"):
        package = ".".join(py.relative_to(root).parent.parts)
        name = f"{package}.{py.stem}"
        module = loader.load(package, py.stem)
        out[name] = loader.STATUS.get(name) or ("compiled" if loader.compiled(module) else "Python (imported directly)")
    return out


def fmu_hot_modules(files: Mapping[str, Path]) -> dict[str, dict[str, list[str]]]:
    """For each FMU file (name -> path) that has hot modules: each module and the CPython versions the FMU has an
    extension for (none: it runs as Python everywhere)."""
    from fmus.packaging.native import shipped

    out = {}
    for name, path in files.items():
        build = shipped(Path(path))
        if build is not None and build.modules:
            out[name] = {module: list(tags) for module, tags in build.modules.items()}
    return out


def record(fmus: Mapping[str, Path] | None = None, *, stale_allowed: bool = False) -> dict[str, object]:
    """The provenance of a result: project version, commit, code digest, package versions, FMU build hashes.

    ``fmus`` maps a component or model name to the FMU file it ran (None for a run on the installed classes,
    whose build hashes are those of :func:`source_hashes`). ``stale_allowed`` labels a run that was asked to
    use FMUs whose build hash does not match the sources. ``hot_modules``: for FMU files, the CPythons each
    FMU's hot modules have extensions for (:func:`fmu_hot_modules`); for the installed classes, how each hot
    module runs in this process (:func:`hot_modules_in_process`).
    """
    built = {name: fmu_build_hash(p) for name, p in (fmus or {}).items()}
    return {
        "project": "tailsitter-mrac",
        "version": project_version(),
        **git_state(),
        "code_digest": code_digest(),
        "fmu_build_hashes": built or source_hashes(),
        "fmus_from": "files" if fmus else "installed sources",
        "stale_fmus_allowed": bool(stale_allowed),
        "hot_modules": fmu_hot_modules(fmus) if fmus else hot_modules_in_process(),
        "packages": package_versions(),
        "platform": f"{platform.system()}-{platform.machine()}",
        "argv": list(sys.argv),
    }


def run_record(files: Mapping[str, Path], engine: str, *, stale_allowed: bool = False) -> dict[str, object]:
    """:func:`record` of one run of a system on an engine, with each component's FMU file and the stale ones.

    ``files`` maps each component to the FMU file its system names. With ``engine = "fmu"`` the build hashes
    are those of these files (what runs); on the in-process engine they are the installed sources' (what
    runs there: :mod:`cosim.loop.inprocess` refuses a named file that is not their build). ``stale_fmus``
    lists the project FMUs among the files built from other sources (:func:`stale_components`).
    """
    out = record(files if engine == "fmu" else None, stale_allowed=stale_allowed)
    out["engine"] = engine
    out["components"] = {name: str(path) for name, path in files.items()}
    out["stale_fmus"] = stale_components(files)
    return out


__all__ = [
    "PACKAGES",
    "builds_needed",
    "code_digest",
    "fmu_build_hash",
    "fmu_hot_modules",
    "git_state",
    "hot_modules_in_process",
    "package_versions",
    "project_version",
    "record",
    "run_record",
    "source_hashes",
    "stale_components",
]
