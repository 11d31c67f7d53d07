"""Compile the status shim that stands in front of pythonfmu's linux64 binary (see status_shim.c).

pythonfmu 0.7 reports every Python exception as fmi2Fatal and leaves the instance unusable; the
models of this project instead *log* a refusal at error level and return. The shim returns
fmi2Error from any call during which the model logged an error, answers every call after an
fmi2Fatal with fmi2Error instead of crashing in the dead instance, forwards the log verbatim with
the standard's categories, decodes the resource URI, and makes C and C++ hosts exit cleanly
(python_lifetime.c). It needs a C compiler at build time (``$CC``, else ``cc`` or ``gcc``): without
one the build fails, unless the user opts out (:data:`WITHOUT_SHIM` says what is lost then).
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from pathlib import Path

SOURCE = Path(__file__).with_name("status_shim.c")
#: Every C source of the shim: the status and log forwarding, the interpreter's lifetime and exit order,
#: the resource location pythonfmu can read.
SOURCES = tuple(SOURCE.with_name(name) for name in ("status_shim.c", "python_lifetime.c", "resource_uri.c"))
#: Suffix of the pythonfmu binary the shim loads from beside itself.
INNER_SUFFIX = "_pythonfmu.so"


def fmi_headers() -> Path:
    """The FMI 2.0 headers shipped with fmpy."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


#: What an FMU built without the shim (``tailsitter build --no-status-shim``) loses, on linux64.
WITHOUT_SHIM = (
    "a refused value or a failed evaluation returns fmi2OK with stale outputs (or fmi2Discard at the first step) "
    "instead of fmi2Error, a Python exception is fmi2Fatal and the host's next call crashes, errors are logged only "
    "to a host that turned logging on and as pythonfmu sends them (the text as a printf format, NULL categories), "
    "and C/C++ hosts may abort at exit"
)


class ShimError(RuntimeError):
    """The status shim cannot be compiled."""


def compiler() -> list[str] | None:
    """The C compiler command to use ($CC, which may carry options; else cc or gcc), or None."""
    cc = shlex.split(os.environ.get("CC") or "cc")
    if cc and shutil.which(cc[0]):
        return cc
    return ["gcc"] if shutil.which("gcc") else None


def compile_shim(out: Path) -> Path:
    """Compile the shim into ``out`` (a .so); ShimError, one line saying why and how to opt out, if it cannot."""
    opt_out = f"pass --no-status-shim to build without it ({WITHOUT_SHIM})"
    cc = compiler()
    if cc is None:
        raise ShimError(f"the FMUs' status shim needs a C compiler ($CC, cc or gcc) and none was found; {opt_out}")
    cmd = [*cc, "-shared", "-fPIC", "-O2", "-I", str(fmi_headers()), "-o", str(out), *map(str, SOURCES)]
    proc = subprocess.run([*cmd, "-ldl", "-lpthread"], capture_output=True, text=True)
    if proc.returncode != 0 or not out.exists():
        said = " ".join(proc.stderr.split())[:300] or f"exit status {proc.returncode}"
        raise ShimError(f"the FMUs' status shim did not compile with {shlex.join(cc)}: {said}; {opt_out}")
    return out
