"""The CPythons on this machine that the FMUs' hot modules can be compiled for (:mod:`.native`).

An FMU runs in its host's Python, which need not be the one that built it: the build compiles each hot module
for every CPython 3.10+ whose C headers it finds, each with its own ``EXT_SUFFIX`` (the extension's name
tells the import system which interpreter it is for).
"""

from __future__ import annotations

import functools
import glob
import json
import os
import platform
import shutil
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

#: Environment variable: the interpreters to compile FMU extensions for, separated by ``os.pathsep``
#: (default: every CPython 3.10+ found, :func:`pythons`); empty: this interpreter only.
PYTHONS_ENV = "TAILSITTER_NATIVE_PYTHONS"
#: The oldest CPython the project runs on (pyproject.toml's requires-python).
OLDEST = (3, 10)

_PROBE = (
    "import json, platform, sys, sysconfig; p = sysconfig.get_paths(); print(json.dumps({"
    "'implementation': sys.implementation.name, 'version': platform.python_version(), "
    "'suffix': sysconfig.get_config_var('EXT_SUFFIX'), 'include': p['include'], 'platinclude': p['platinclude']}))"
)


@dataclass(frozen=True)
class Target:
    """A CPython to compile for: its version, its extension suffix and its C headers."""

    version: str
    suffix: str
    include: tuple[str, ...]
    executable: str

    @property
    def tag(self) -> str:
        """``"3.12"``: the version the extension runs on."""
        return ".".join(self.version.split(".")[:2])


def this_python() -> Target:
    """The running interpreter as a target."""
    paths = sysconfig.get_paths()
    include = tuple(dict.fromkeys((paths["include"], paths["platinclude"])))

    return Target(platform.python_version(), sysconfig.get_config_var("EXT_SUFFIX"), include, sys.executable)


def _probe(executable: str) -> Target | None:
    try:
        done = subprocess.run([executable, "-I", "-c", _PROBE], capture_output=True, text=True, timeout=30)
        info = json.loads(done.stdout)
    except (OSError, subprocess.SubprocessError, ValueError):
        return None
    version = tuple(int(v) for v in info["version"].split(".")[:2])
    if info["implementation"] != "cpython" or version < OLDEST or not info["suffix"]:
        return None
    include = tuple(dict.fromkeys((info["include"], info["platinclude"])))
    if not (Path(include[0]) / "Python.h").is_file():
        return None  # no headers: nothing to compile against
    return Target(info["version"], info["suffix"], include, executable)


@functools.lru_cache(maxsize=4)
def _pythons(setting: str | None) -> tuple[Target, ...]:
    here = this_python()
    if setting is not None:
        candidates = [p for p in setting.split(os.pathsep) if p]
    else:
        pyenv = os.environ.get("PYENV_ROOT") or os.path.expanduser("~/.pyenv")
        candidates = sorted(glob.glob(os.path.join(pyenv, "versions", "*", "bin", "python3")))
        for minor in range(OLDEST[1], 20):
            found = shutil.which(f"python3.{minor}")
            if found:
                candidates.append(found)
    found_targets = {here.suffix: here}
    for executable in dict.fromkeys(os.path.realpath(c) for c in candidates):
        target = _probe(executable)
        if target is not None and target.suffix not in found_targets:
            found_targets[target.suffix] = target
    return (here, *sorted((t for t in found_targets.values() if t is not here), key=lambda t: t.version))


def pythons() -> tuple[Target, ...]:
    """The CPythons to compile FMU extensions for: this one first, then every other CPython 3.10+ with headers
    on ``PATH`` or under pyenv (or those ``$TAILSITTER_NATIVE_PYTHONS`` names), one per ``EXT_SUFFIX``."""
    return _pythons(os.environ.get(PYTHONS_ENV))
