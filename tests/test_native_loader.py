"""fmus.common.native's loader and the install's compile step (setup.py) on a toy hot module (issue #26).

The loader takes a compiled extension only when its stamp names the sources beside it; every other case runs
the same ``.py`` and says why. setup.py compiles every hot module in place and compiles again after a change.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from test_native_build import CORE_PXD, CORE_PY, stage_toy

from fmus.common import native
from fmus.packaging.native import compile_module
from fmus.packaging.pythons import this_python

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "tailsitter_toyloader"


@pytest.fixture()
def toy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The toy's folder, its hot module compiled in place, importable as ``tailsitter_toyloader.toy``."""
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv(native.ENV, raising=False)
    folder = stage_toy(tmp_path, PACKAGE) / "toy"
    compile_module(folder / "core.py", tmp_path)
    yield folder
    for name in [m for m in sys.modules if m.startswith(PACKAGE)]:
        del sys.modules[name]
    native.STATUS.pop(f"{PACKAGE}.toy.core", None)


def load() -> object:
    """A fresh load of the toy's hot module (what a new process would get)."""
    sys.modules.pop(f"{PACKAGE}.toy.core", None)
    return native.load(f"{PACKAGE}.toy", "core")


def trajectory(core: object, steps: int = 2000) -> list[float]:
    """The pendulum's (a, w, energy) at every step, h = 0.01."""
    state = core.ToyCore(1.0, 0.5)  # type: ignore[attr-defined]
    out = []
    for k in range(steps):
        state.advance(0.1 + 1e-4 * k, 0.01)
        out += [state.a, state.w, core.energy(state.a, state.w)]  # type: ignore[attr-defined]
    return out


def test_the_extension_is_taken_when_its_stamp_names_the_sources_and_gives_the_python_bits(toy: Path) -> None:
    module = load()
    assert native.compiled(module) and native.STATUS[f"{PACKAGE}.toy.core"] == "compiled"
    python = native.load_python(f"{PACKAGE}.toy", "core")
    assert not native.compiled(python)
    assert trajectory(module) == trajectory(python)  # float equality at every step: the same bits


@pytest.mark.parametrize(
    ("spoil", "why"),
    [
        ("edit", "core{suffix} was built from other sources than core.py and core.pxd"),
        ("edit pxd", "core{suffix} was built from other sources than core.py and core.pxd"),
        ("stamp", "core{suffix} was built from other sources than core.py and core.pxd"),
        ("no stamp", "core{suffix} has no readable build stamp"),
        ("no extension", "no compiled module for this interpreter ({suffix}) beside core.py"),
        ("not an extension", "core{suffix} did not load: "),
        ("env", "TAILSITTER_NATIVE=0"),
    ],
)
def test_a_stale_missing_or_refused_extension_is_never_used_and_the_log_says_why(
    toy: Path, spoil: str, why: str, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    suffix = this_python().suffix
    extension = toy / f"core{suffix}"
    if spoil == "edit":  # the .py changed after the compile: a stale extension
        (toy / "core.py").write_text(CORE_PY + "\n# changed\n")
    elif spoil == "edit pxd":
        (toy / "core.pxd").write_text(CORE_PXD + "\n# changed\n")
    elif spoil == "stamp":
        native.stamp_path(extension).write_text(json.dumps({"module": "x", "source_sha256": "0" * 64}))
    elif spoil == "no stamp":
        native.stamp_path(extension).unlink()
    elif spoil == "no extension":
        extension.unlink()
    elif spoil == "not an extension":
        extension.write_bytes(b"not a shared object")
    else:
        monkeypatch.setenv(native.ENV, "0")
    with caplog.at_level(logging.INFO, logger="tailsitter.native"):
        module = load()
    status = native.STATUS[f"{PACKAGE}.toy.core"]
    assert not native.compiled(module) and status.startswith(why.format(suffix=suffix))
    (record,) = [r for r in caplog.records if r.name == "tailsitter.native"]
    assert record.getMessage() == f"{PACKAGE}.toy.core runs as Python: {status}"
    assert record.levelno == (logging.INFO if spoil == "env" else logging.WARNING)  # asked for, or a fault
    assert trajectory(module, 50) == trajectory(native.load_python(f"{PACKAGE}.toy", "core"), 50)


def _project(tmp_path: Path) -> Path:
    """A project of setup.py and a fmus tree holding the toy and the compiler (fmus/packaging/native.py)."""
    project = tmp_path / "project"
    fmus = project / "fmus"
    (fmus / "packaging").mkdir(parents=True)
    shutil.copy2(ROOT / "setup.py", project / "setup.py")
    (project / "pyproject.toml").write_text(
        '[project]\nname = "toyproject"\nversion = "0"\n[tool.setuptools.packages.find]\ninclude = ["fmus*"]\n'
        '[tool.setuptools.package-data]\n"*" = ["*.pxd"]\n'
    )
    (fmus / "__init__.py").write_text("")
    for name in ("__init__.py", "native.py", "pythons.py"):
        shutil.copy2(ROOT / "fmus" / "packaging" / name, fmus / "packaging" / name)
    toy = stage_toy(tmp_path / "stage", "fmus") / "toy"
    shutil.copytree(toy.parent / "common", fmus / "common")
    shutil.copytree(toy, fmus / "toy")
    return project


def _run(project: Path, *args: str, **env: str) -> subprocess.CompletedProcess:
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "CC")}
    return subprocess.run(
        [sys.executable, *args], cwd=project, capture_output=True, text=True, env={**environ, **env}, timeout=300
    )


def test_setup_py_compiles_every_hot_module_in_place_and_again_after_it_changed(tmp_path: Path) -> None:
    project = _project(tmp_path)
    cache = {"TAILSITTER_NATIVE_CACHE": str(tmp_path / "cache")}
    extension = project / "fmus" / "toy" / f"core{this_python().suffix}"
    check = ("-m", "fmus.packaging.native", "--check")

    done = _run(project, "setup.py", "-q", "build_ext", "--inplace", **cache)
    assert done.returncode == 0, done.stderr[-2000:]
    assert f"setup.py: compiled fmus/toy/{extension.name}" in done.stderr
    assert _run(project, *check).stdout == "fmus.toy.core: compiled\n"
    first = json.loads(native.stamp_path(extension).read_text())
    assert first == {"module": "fmus.toy.core", "source_sha256": native.source_digest(project / "fmus/toy/core.py")}

    core = project / "fmus" / "toy" / "core.py"
    core.write_text(CORE_PY.replace("n = 10", "n = 20"))  # a hot module changed: the extension is stale
    stale = _run(project, *check)
    assert stale.stdout == "" and stale.stderr == f"fmus.toy.core runs as Python: {extension.name} is stale\n"
    done = _run(project, "setup.py", "-q", "build_ext", "--inplace", **cache)  # the re-install compiles it again
    assert done.returncode == 0, done.stderr[-2000:]
    assert _run(project, *check).stdout == "fmus.toy.core: compiled\n"
    assert json.loads(native.stamp_path(extension).read_text())["source_sha256"] == native.source_digest(core)
    assert first["source_sha256"] != native.source_digest(core)

    wheel = tmp_path / "wheel"
    done = _run(project, "setup.py", "-q", "build", "--build-lib", str(wheel), **cache)  # a wheel's: beside its copy
    assert done.returncode == 0, done.stderr[-2000:]
    built = wheel / "fmus" / "toy" / extension.name
    assert json.loads(native.stamp_path(built).read_text())["source_sha256"] == native.source_digest(core)

    core.write_text(CORE_PY)  # without a C compiler: the install goes on, says so, and leaves no fresh extension
    done = _run(project, "setup.py", "-q", "build_ext", "--inplace", CC="/nonexistent", **cache)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "setup.py: fmus.toy.core will run as Python: the C compiler CC=/nonexistent is not there" in done.stderr
    assert _run(project, *check).stderr == f"fmus.toy.core runs as Python: {extension.name} is stale\n"


@pytest.mark.parametrize(
    "line", ["from .other cimport Thing", "from . cimport other", "from pkg.toy.other cimport Thing"]
)
def test_a_hot_module_is_stale_when_a_pxd_it_cimports_changed(tmp_path: Path, line: str) -> None:
    """Its C code holds the cimported type's layout: the stamp covers that .pxd too."""
    folder = tmp_path / "pkg" / "toy"
    folder.mkdir(parents=True)
    (folder / "core.py").write_text(CORE_PY)
    (folder / "core.pxd").write_text(f"{line}\n{CORE_PXD}")
    other = folder / "other.pxd"
    other.write_text("cdef class Thing:\n    cdef double x\n")
    assert native.cimported(folder / "core.pxd") == [other]
    before = native.source_digest(folder / "core.py")
    other.write_text("cdef class Thing:\n    cdef double y, x\n")
    assert native.source_digest(folder / "core.py") != before


HELD_PY = "class Thing:\n    def __init__(self, x):\n        self.x = x\n"
HELD_PXD = "cdef class Thing:\n    cdef public double x\n"
USER_PY = "def twice(t):\n    return t.x * 2.0\n"
USER_PXD = "from .held cimport Thing\n\ncpdef double twice(Thing t)\n"


def test_a_hot_module_runs_compiled_only_beside_the_compiled_hot_modules_it_cimports(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Its initialization would import them with a plain import, which takes an extension unchecked: the loader
    loads them first, and a dependency that runs as Python makes the dependent run as Python too."""
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv(native.ENV, raising=False)
    folder = tmp_path / "tailsitter_pair" / "sub"
    folder.mkdir(parents=True)
    for path in (folder.parent / "__init__.py", folder / "__init__.py"):
        path.write_text("")
    for name, text in {"held.py": HELD_PY, "held.pxd": HELD_PXD, "user.py": USER_PY, "user.pxd": USER_PXD}.items():
        (folder / name).write_text(text)
    for name in ("held", "user"):
        compile_module(folder / f"{name}.py", tmp_path)

    def fresh() -> tuple[object, object]:
        for name in [m for m in sys.modules if m.startswith("tailsitter_pair.sub.")]:
            del sys.modules[name]
        user = native.load("tailsitter_pair.sub", "user")  # first: it loads held through load
        return user, sys.modules["tailsitter_pair.sub.held"]

    try:
        user, held = fresh()
        assert native.compiled(user) and native.compiled(held) and user.twice(held.Thing(1.5)) == 3.0
        (folder / "held.py").write_text(HELD_PY + "# changed\n")  # held's extension is stale now
        user, held = fresh()
        assert not native.compiled(held) and not native.compiled(user)
        assert native.STATUS["tailsitter_pair.sub.user"] == "it cimports tailsitter_pair.sub.held, which runs as Python"
        assert user.twice(held.Thing(1.5)) == 3.0
    finally:
        for name in [m for m in sys.modules if m.startswith("tailsitter_pair")]:
            del sys.modules[name]
