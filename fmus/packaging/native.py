"""Compile the models' hot modules ahead of time with Cython (pure-Python mode) and a C compiler.

A hot module is ``<name>.py`` with ``<name>.pxd`` beside it (:mod:`fmus.common.native`). :func:`compile_module`
translates the ``.py`` to C with Cython (the ``.pxd`` gives the types) in a temporary folder, compiles it
with the C compiler for one CPython, and writes ``<name>.<EXT_SUFFIX>`` and its stamp beside the source.
Floating point is compiled without contraction (``-ffp-contract=off``) and without fast-math, so the
extension computes what the ``.py`` computes, to the bit.

One Cython C file compiles for every CPython 3.x whose headers are on the machine (:func:`.pythons.pythons`:
this interpreter, then those on ``PATH`` and under pyenv), each with its own ``EXT_SUFFIX``. Compiled extensions
are kept in a cache (:func:`cache_dir`) under the hash of everything that decides their bytes (the module's
name and sources, Cython's version, the compiler and its flags, the target Python), so a repeated build or
install copies them instead of compiling again.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from ..common.native import source_digest, stamp_path
from .pythons import Target, pythons, this_python

#: C flags of every hot module: IEEE arithmetic as Python's (no FMA contraction, no fast-math).
CFLAGS = ("-O2", "-fPIC", "-ffp-contract=off", "-fno-fast-math", "-fno-strict-aliasing")
#: Environment variable: the extension cache folder (default ``$XDG_CACHE_HOME/tailsitter/native``).
CACHE_ENV = "TAILSITTER_NATIVE_CACHE"


class NativeBuildError(RuntimeError):
    """A hot module could not be compiled."""


def hot_modules(root: Path) -> list[Path]:
    """Every hot module under ``root``: a ``.py`` with a ``.pxd`` beside it, sorted."""
    return sorted(p.with_suffix(".py") for p in Path(root).rglob("*.pxd") if p.with_suffix(".py").is_file())


def compiler() -> list[str]:
    """The C compiler: ``$CC`` when set (an error if it is not there), else this Python's, else ``cc`` or ``gcc``."""
    cc = os.environ.get("CC")
    if cc is not None and cc.strip():
        words = shlex.split(cc)
        if not shutil.which(words[0]):
            raise NativeBuildError(f"the C compiler CC={cc} is not there")
        return words
    for candidate in (sysconfig.get_config_var("CC"), "cc", "gcc"):
        if candidate:
            words = shlex.split(candidate)
            if words and shutil.which(words[0]):
                return words
    raise NativeBuildError("no C compiler found ($CC, cc, gcc)")


@functools.lru_cache(maxsize=8)
def _compiler_identity(cc: tuple[str, ...]) -> str:
    try:
        done = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return " ".join(cc)
    return " ".join(cc) + "\n" + (done.stdout.splitlines() or [""])[0]


def cython_version() -> str:
    """The installed Cython's version; NativeBuildError if there is none."""
    try:
        import Cython
    except ImportError as exc:
        raise NativeBuildError(f"Cython is not installed ({exc})") from None
    return str(Cython.__version__)


def fullname(py: Path, package_root: Path) -> str:
    """The dotted module name of ``py`` under the folder that holds its top-level package."""
    return ".".join(py.relative_to(package_root).with_suffix("").parts)


def cache_dir() -> Path:
    """The folder of cached extensions: ``$TAILSITTER_NATIVE_CACHE``, else ``$XDG_CACHE_HOME/tailsitter/native``."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")
    return Path(base) / "tailsitter" / "native"


def cache_key(name: str, py: Path, target: Target, cc: list[str]) -> str:
    """The hash of everything an extension's bytes depend on (sources, names, Cython, compiler, target Python)."""
    h = hashlib.sha256(b"tailsitter native v1\0")
    for part in (name, source_digest(py), cython_version(), " ".join(CFLAGS), _compiler_identity(tuple(cc))):
        h.update(part.encode() + b"\0")
    h.update(f"{target.version}\0{target.suffix}\0".encode())
    return h.hexdigest()


def _cythonize(py: Path, name: str, work: Path) -> Path:
    from Cython.Build.Dependencies import cythonize
    from setuptools import Extension

    try:
        (ext,) = cythonize(
            [Extension(name, [str(py)])],
            build_dir=str(work),
            compiler_directives={"language_level": 3},
            quiet=True,
            force=True,
        )
    except Exception as exc:  # Cython reports its errors on stderr and raises CompileError
        raise NativeBuildError(f"Cython could not translate {py}: {exc}") from None
    return Path(ext.sources[0])


def _compile_c(c_file: Path, out: Path, target: Target, cc: list[str]) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    includes = [f"-I{d}" for d in target.include]
    cmd = [*cc, *CFLAGS, "-shared", *includes, str(c_file), "-o", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        said = done.stderr.strip()[-2000:]
        raise NativeBuildError(f"{cc[0]} could not compile {c_file.stem} for Python {target.tag}: {said}")


def _store(source: Path, dest: Path) -> None:
    """Copy ``source`` to ``dest`` atomically (a reader never sees half a file)."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=".tmp_")
    os.close(fd)
    try:
        shutil.copyfile(source, tmp)
        os.chmod(tmp, 0o755)
        os.replace(tmp, dest)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@dataclass
class Compiled:
    """What :func:`compile_for` did for one hot module: the extensions written, what failed, cache hits."""

    extensions: dict[str, Path]
    failed: dict[str, str]
    cached: int = 0


def compile_for(py: Path, package_root: Path, targets: tuple[Target, ...], cache: bool = True) -> Compiled:
    """Compile the hot module ``py`` for each of ``targets``, writing each extension and its stamp beside ``py``.

    One Cython translation, then one C compile per target not in the cache, as many at once as there are CPUs.
    Raises NativeBuildError when nothing can compile (no Cython, no C compiler, Cython refuses the source, or
    the one target fails); a target whose compile fails among several is in ``failed`` (target tag -> why).
    """
    py, package_root = Path(py).resolve(), Path(package_root).resolve()
    name = fullname(py, package_root)
    cython_version()
    cc = compiler()
    stamp = json.dumps({"module": name, "source_sha256": source_digest(py)}, indent=1) + "\n"
    done = Compiled({}, {})
    cached = {t: cache_dir() / cache_key(name, py, t, cc) / (py.stem + t.suffix) for t in targets}
    with tempfile.TemporaryDirectory(prefix="tailsitter_native_") as tmp:
        work = Path(tmp)
        sources = {t: cached[t] for t in targets if cache and cached[t].is_file()}
        done.cached = len(sources)
        todo = [t for t in targets if t not in sources]
        if todo:
            c_file = _cythonize(py, name, work)
            with ThreadPoolExecutor(max_workers=min(len(todo), os.cpu_count() or 1)) as pool:
                futures = {t: pool.submit(_compile_c, c_file, work / t.tag / (py.stem + t.suffix), t, cc) for t in todo}
            for t, future in futures.items():
                try:
                    future.result()
                except NativeBuildError as exc:
                    if len(targets) == 1:
                        raise
                    done.failed[t.tag] = str(exc)
                    continue
                sources[t] = work / t.tag / (py.stem + t.suffix)
                if cache:
                    try:
                        _store(sources[t], cached[t])
                    except OSError:  # a read-only cache: compile again next time
                        pass
        for t in targets:
            if t in sources:
                dest = py.with_name(py.stem + t.suffix)
                _store(sources[t], dest)
                stamp_path(dest).write_text(stamp)
                done.extensions[t.tag] = dest
    return done


def compile_module(py: Path, package_root: Path, cache: bool = True) -> Path:
    """Compile the hot module ``py`` (inside the packages under ``package_root``) for this interpreter.

    Returns the extension module written beside ``py`` (with its stamp); raises NativeBuildError.
    """
    done = compile_for(py, package_root, (this_python(),), cache=cache)
    return next(iter(done.extensions.values()))


#: The file a staged FMU package carries: its hot modules, the Pythons each was compiled for, and why not.
BUILD_RECORD = "native_build.json"


@dataclass(frozen=True)
class PackageBuild:
    """The hot modules of a staged package (names inside it, e.g. ``plant.core``) and the CPython versions
    each has an extension for; ``problems``: why a module or a Python has none."""

    modules: dict[str, tuple[str, ...]]
    problems: tuple[str, ...] = ()
    cached: int = 0
    compiled: int = 0

    def as_json(self) -> dict[str, object]:
        """The record written as :data:`BUILD_RECORD`."""
        return {"modules": {k: list(v) for k, v in self.modules.items()}, "problems": list(self.problems)}

    def python_only(self) -> list[str]:
        """The hot modules that ship with no extension (they run as Python everywhere)."""
        return [m for m, tags in self.modules.items() if not tags]


#: What a hot module's .pxd may cimport by an absolute name: C-level libraries and Cython itself.
C_LEVEL = frozenset({"cython", "libc", "libcpp", "cpython", "posix", "openmp", "numpy"})
_CIMPORT = re.compile(r"^\s*(?:from\s+([\w.]+)\s+cimport\b|cimport\s+([\w.]+))", re.MULTILINE)


def foreign_cimports(pxd: Path, package: str) -> list[str]:
    """The modules a .pxd cimports by an absolute name outside ``package`` and :data:`C_LEVEL` (relative
    cimports, ``from .other cimport T``, resolve inside the package the module is compiled in)."""
    names = [a or b for a, b in _CIMPORT.findall(Path(pxd).read_text())]
    return [n for n in names if not n.startswith(".") and n.split(".")[0] not in C_LEVEL | {package}]


def compile_package(package_dir: Path, targets: tuple[Target, ...] | None = None) -> PackageBuild:
    """Compile every hot module of a staged package in place for ``targets`` (default :func:`pythons`), the
    extension named inside the package (``ts_plant_<hash>.plant.core``); write :data:`BUILD_RECORD` there.

    Never raises for a hot module that cannot compile: it ships as Python and ``problems`` says why.
    """
    package_dir = Path(package_dir)
    found = hot_modules(package_dir)
    modules: dict[str, tuple[str, ...]] = {}
    problems: list[str] = []
    cached = compiled = 0
    for py in found:
        inner = fullname(py, package_dir)
        foreign = foreign_cimports(py.with_suffix(".pxd"), package_dir.name)
        if foreign:
            modules[inner] = ()
            problems.append(
                f"{inner}: its .pxd cimports {', '.join(foreign)} by an absolute name, another package than the FMU's "
                "own: cimport it relatively"
            )
            continue
        try:
            done = compile_for(py, package_dir.parent, pythons() if targets is None else targets)
        except NativeBuildError as exc:
            modules[inner] = ()
            problems.append(f"{inner}: {exc}")
            continue
        modules[inner] = tuple(sorted(done.extensions, key=lambda t: tuple(map(int, t.split(".")))))
        problems += [f"{inner} for Python {tag}: {why}" for tag, why in done.failed.items()]
        cached += done.cached
        compiled += len(done.extensions) - done.cached
    build = PackageBuild(modules, tuple(problems), cached, compiled)
    if found:
        (package_dir / BUILD_RECORD).write_text(json.dumps(build.as_json(), indent=1) + "\n")
    return build


def shipped(fmu: Path) -> PackageBuild | None:
    """The :data:`BUILD_RECORD` of a built FMU, the extensions it holds checked against it (None: no hot module)."""
    import zipfile

    try:
        with zipfile.ZipFile(fmu) as z:
            names = z.namelist()
            (record,) = [n for n in names if n.startswith("resources/") and n.endswith("/" + BUILD_RECORD)] or [None]
            if record is None:
                return None
            data = json.loads(z.read(record))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile):
        return None
    folder = record.removesuffix(BUILD_RECORD)
    modules = {}
    for module, tags in data["modules"].items():
        base = folder + module.replace(".", "/")
        present = {n.removeprefix(base) for n in names if n.startswith(base + ".") and n.endswith(".so")}
        modules[module] = tuple(t for t in tags if any(f"cpython-{t.replace('.', '')}" in s for s in present))
    return PackageBuild(modules, tuple(data.get("problems", ())))


def _short(text: str, width: int = 160) -> str:
    text = " ".join(text.split())
    return text if len(text) <= width else text[: width - 3] + "..."


def describe(build: PackageBuild | None) -> str:
    """One phrase for ``tailsitter build``'s line of an FMU: its hot modules and the CPythons compiled for, or
    those that ship as Python only and why (empty for an FMU without hot modules)."""
    if build is None or not build.modules:
        return ""
    by_tags: dict[tuple[str, ...], list[str]] = {}
    for module, tags in build.modules.items():
        by_tags.setdefault(tuple(sorted(tags, key=lambda t: tuple(map(int, t.split("."))))), []).append(module)
    parts = [f"{', '.join(m)} compiled for CPython {', '.join(tags)}" for tags, m in by_tags.items() if tags]
    if () in by_tags:
        why = "; ".join(_short(p) for p in build.problems) or "no extension"
        parts.append(f"{', '.join(by_tags[()])} as Python only ({why})")
    return "hot modules: " + "; ".join(parts)


def check(root: Path) -> list[str]:
    """One line per hot module under ``root`` (a package folder): ``NAME: compiled`` or ``NAME runs as Python: why``
    (what :func:`fmus.common.native.load` would decide, without importing the module)."""
    from ..common.native import extension_path

    lines = []
    for py in hot_modules(root):
        name = fullname(py, Path(root).resolve().parent)
        extension = extension_path(py)
        if extension is None:
            lines.append(f"{name} runs as Python: no compiled module for this interpreter beside {py.name}")
            continue
        try:
            stamp = json.loads(stamp_path(extension).read_text())["source_sha256"]
        except (OSError, ValueError, KeyError, TypeError):
            stamp = None
        fresh = stamp == source_digest(py)
        lines.append(f"{name}: compiled" if fresh else f"{name} runs as Python: {extension.name} is stale")
    return lines


def main(argv: list[str] | None = None) -> int:
    """``python -m fmus.packaging.native [--check] [root]``: compile every hot module under ``root`` (default: the
    ``fmus`` folder) in place, each extension's path on stdout; a failure on stderr (exit status 1). With
    ``--check``, compile nothing: say how each would run (a module that would run as Python on stderr)."""
    args = list(sys.argv[1:] if argv is None else argv)
    only_check = "--check" in args
    args = [a for a in args if a != "--check"]
    root = Path(args[0]).resolve() if args else Path(__file__).resolve().parent.parent
    status = 0
    if only_check:
        for line in check(root):
            print(line, file=sys.stdout if line.endswith(": compiled") else sys.stderr)
        return status
    for py in hot_modules(root):
        try:
            print(compile_module(py, root.parent))
        except NativeBuildError as exc:
            print(f"{fullname(py, root.parent)} runs as Python: {exc}", file=sys.stderr)
            status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
