"""Run the FMUs in hosts that are not Python: the environment they need, or FMUs that carry it.

A pythonfmu binary embeds a Python interpreter but is not linked to libpython (docs/design.md section 3):

1. a C or C++ host fails to load it (``undefined symbol: _Py_NoneStruct``) unless libpython is
   already loaded into the process *globally* (LD_PRELOAD): even a libpython loaded as a
   dependency of the FMU (``dlopen(RTLD_LOCAL)``) is not enough, because numpy's and scipy's
   extension modules are not linked to libpython either and must find its symbols globally
   (measured: ``undefined symbol: PyObject_SelfIter`` from numpy's ``_multiarray_umath``);
2. the embedded interpreter finds its home by searching PATH for ``python3`` (which may be another
   Python) unless PYTHONHOME is set;
3. the FMUs import numpy and scipy, which must be on the interpreter's path (PYTHONPATH);
4. pythonfmu 0.7.0's binary released its interpreter owner twice at process exit (a C++ static
   destructor, then its library destructor: a decrement inside a freed heap block, valgrind), so a
   host that had run an FMU often aborted at exit after its results were written
   (``free(): corrupted unsorted chunks``), whatever OPENBLAS_NUM_THREADS. Fixed in the FMUs' status
   shim (fmus/packaging/python_lifetime.c), which also starts the interpreter itself in a host
   without Python and never finalizes it; OPENBLAS_NUM_THREADS=1 below only keeps scipy's thread
   pool small.

Two ways, both tested with a C host (``tests/test_c_host.py``):

- :func:`host_environment` / ``tailsitter host-env``: the variables to start any tool with
  (LD_PRELOAD, PYTHONHOME, PYTHONPATH, OPENBLAS_NUM_THREADS), or ``tailsitter host-env -- TOOL ARGS``
  to run it so;
- :func:`embed_python` / ``tailsitter build --embed-python``: the FMU's Linux binary gets two more
  NEEDED libraries, libpython and a small helper (``libtailsitter_pyhost.so``, compiled here with
  ``cc`` and shipped beside the binary) whose constructor, unless a Python interpreter already runs in
  the process (a Python host: then it does nothing), makes libpython global and sets
  PYTHONHOME and PYTHONPATH to this machine's interpreter and packages, and OPENBLAS_NUM_THREADS=1
  (each only where the host has not set it); RUNPATH finds both. The paths are also written to
  ``resources/python-host.json``.
  Such an FMU runs in a C host with no environment at all, on this machine (or one with the same
  interpreter at the same place). Do not load it into a Python process of *another* interpreter.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

from ..core.errors import TailsitterError

#: File name of the helper library shipped beside an embedded FMU's binary.
HELPER = "libtailsitter_pyhost.so"
#: Where an embedded FMU records the interpreter it was embedded with.
RECORD = "resources/python-host.json"

HELPER_SOURCE = r"""
/* Loaded as a NEEDED library of a pythonfmu binary: make libpython global and point the embedded
   interpreter at its home and packages, unless the host has set them (tailsitter build --embed-python). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

__attribute__((constructor)) static void tailsitter_pyhost(void) {
    /* In a Python host the interpreter runs already: change nothing (not even its environment). */
    int (*initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (initialized && initialized()) return;
    if (!dlopen(TS_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD) && !dlopen(TS_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)) {
        const char *why = dlerror(); /* the paths are arguments of a constant format, never formats */
        fprintf(stderr, "tailsitter_pyhost: cannot load %s: %s\n", TS_LIBPYTHON, why ? why : "(no reason given)");
    }
    setenv("PYTHONHOME", TS_PYTHONHOME, 0);
    setenv("PYTHONPATH", TS_PYTHONPATH, 0);
    setenv("OPENBLAS_NUM_THREADS", "1", 0);
}
"""


class HostEnvError(TailsitterError):
    """The interpreter cannot be described, or an FMU cannot be embedded."""


@dataclass(frozen=True)
class PythonRuntime:
    """The interpreter the FMUs run in, and where its library, home and packages are."""

    version: str
    executable: str
    libpython: str
    soname: str
    libdir: str
    home: str
    paths: tuple[str, ...]


def _package_dirs(names: tuple[str, ...]) -> tuple[str, ...]:
    import importlib.util

    dirs: list[str] = []
    for name in names:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            raise HostEnvError(f"{name} is not installed in {sys.executable}; the FMUs need it")
        parent = str(Path(next(iter(spec.submodule_search_locations))).parent)
        if parent not in dirs:
            dirs.append(parent)
    return tuple(dirs)


def runtime(packages: tuple[str, ...] = ("numpy", "scipy")) -> PythonRuntime:
    """Describe the running interpreter (the one that builds and tests the FMUs)."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    soname = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    lib = Path(libdir) / soname
    if not soname.endswith(".so") and ".so." not in soname or not lib.exists():
        raise HostEnvError(
            f"{sys.executable} has no shared libpython ({lib} not found): a C host cannot load pythonfmu FMUs "
            "with it; use a Python built with --enable-shared"
        )
    version = f"{sys.version_info.major}.{sys.version_info.minor}.{sys.version_info.micro}"
    return PythonRuntime(version, sys.executable, str(lib), soname, libdir, sys.base_prefix, _package_dirs(packages))


def host_environment(preload: bool = True, rt: PythonRuntime | None = None) -> dict[str, str]:
    """The variables a non-Python host needs to run the FMUs (LD_PRELOAD only with ``preload``)."""
    rt = rt or runtime()
    env = {"PYTHONHOME": rt.home, "PYTHONPATH": os.pathsep.join(rt.paths), "OPENBLAS_NUM_THREADS": "1"}
    if preload:
        env["LD_PRELOAD"] = rt.libpython
    return env


def shell_lines(env: dict[str, str]) -> list[str]:
    """``export NAME='value'`` lines for a POSIX shell."""
    return [f"export {k}='{v}'" for k, v in env.items()]


def _compile_helper(rt: PythonRuntime, out: Path, cc: str) -> None:
    compiler = shutil.which(cc)
    if compiler is None:
        raise HostEnvError(f"--embed-python compiles a small helper library and needs a C compiler ({cc!r} not found)")

    def c_string(text: str) -> str:
        return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'

    with tempfile.TemporaryDirectory(prefix="tailsitter_pyhost_") as tmp:
        src = Path(tmp) / "pyhost.c"
        src.write_text(HELPER_SOURCE)
        defines = {
            "TS_LIBPYTHON": rt.libpython,
            "TS_PYTHONHOME": rt.home,
            "TS_PYTHONPATH": os.pathsep.join(rt.paths),
        }
        cmd = [compiler, "-shared", "-fPIC", "-O2", "-o", str(out), str(src), "-ldl"]
        cmd[1:1] = [f"-D{k}={c_string(v)}" for k, v in defines.items()]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise HostEnvError(f"compiling the helper failed: {proc.stderr.strip()[-2000:]}")


def _patchelf() -> str:
    exe = Path(sys.executable).parent / "patchelf"
    found = str(exe) if exe.exists() else shutil.which("patchelf")
    if not found:
        raise HostEnvError("--embed-python needs patchelf (pip install patchelf)")
    return found


def embed_python(fmu: Path | str, cc: str = "cc", rt: PythonRuntime | None = None) -> Path:
    """Rewrite ``fmu`` so that its Linux binary loads libpython, its home and packages by itself.

    The binary patched is every ``binaries/linux64/*.so`` that refers to Python (``_Py_NoneStruct``):
    the pythonfmu binary, whether it is the FMU's binary itself or a library a shim in front of it loads.
    """
    fmu = Path(fmu)
    rt = rt or runtime()
    with zipfile.ZipFile(fmu) as zf:
        items = [(item, zf.read(item.filename)) for item in zf.infolist()]
    data = dict((i.filename, d) for i, d in items)
    helper_name = f"binaries/linux64/{HELPER}"
    targets = [
        n
        for n in data
        if n.startswith("binaries/linux64/") and n.endswith(".so") and n != helper_name and b"_Py_NoneStruct" in data[n]
    ]
    if not targets:
        raise HostEnvError(f"{fmu.name}: no linux64 binary refers to Python: is it a pythonfmu FMU?")
    with tempfile.TemporaryDirectory(prefix="tailsitter_embed_") as tmp:
        tmp_path = Path(tmp)
        helper = tmp_path / HELPER
        _compile_helper(rt, helper, cc)
        patched: dict[str, Path] = {}
        for i, name in enumerate(targets):
            lib = tmp_path / f"{i}.so"
            lib.write_bytes(data[name])
            if HELPER.encode() not in data[name]:  # not embedded yet
                cmd = [_patchelf(), "--add-needed", rt.soname, "--add-needed", HELPER]
                cmd += ["--add-rpath", f"$ORIGIN:{rt.libdir}", str(lib)]
                proc = subprocess.run(cmd, capture_output=True, text=True)
                if proc.returncode != 0:
                    raise HostEnvError(f"patchelf failed on {fmu.name}: {proc.stderr.strip()}")
            patched[name] = lib
        record = json.dumps({"embedded_by": "tailsitter build --embed-python", **asdict(rt)}, indent=2)
        out = tmp_path / "out.fmu"
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
            for item, blob in items:
                if item.filename not in (*patched, helper_name, RECORD):
                    dst.writestr(item, blob)
            for name, lib in patched.items():
                dst.write(lib, name)
            dst.write(helper, helper_name)
            dst.writestr(RECORD, record + "\n")
        shutil.move(str(out), fmu)
    return fmu


def embedded_runtime(fmu: Path | str) -> dict | None:
    """The interpreter an FMU was embedded with (``resources/python-host.json``), or None."""
    with zipfile.ZipFile(fmu) as zf:
        if RECORD not in zf.namelist():
            return None
        return json.loads(zf.read(RECORD))
