"""The hot modules' compiled path in an FMU (issue #26), on a toy model with one hot module.

The toy (a damped pendulum, ``toy/core.py`` + ``core.pxd`` beside a copy of fmus/common) is built by the
project's build: its hot module compiled inside the staged package for every CPython found, from the
extension cache (``fmus.packaging.native.cache_dir``), so a repeated run compiles nothing. Each FMU run
is through fmpy, and each instance's log says how its hot module ran.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
import venv
import zipfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from fmpy import extract

from fmus.packaging import validate
from fmus.packaging.native import shipped
from fmus.packaging.pythons import pythons

PROJECT_COMMON = Path(__file__).resolve().parents[1] / "fmus" / "common"
#: The importable package the toy is staged into (``root`` on sys.path).
PACKAGE = "tailsitter_toyfmus"

CORE_PY = '''"""A damped pendulum stepped by explicit Euler in ten substeps: the tests' hot module."""

try:
    import cython
except ModuleNotFoundError:  # a host without Cython: the module runs as Python
    from ..common import pure_python as cython

if not cython.compiled:
    from math import cos, sin, sqrt


def energy(a: float, w: float) -> float:
    """0.5 w^2 + 1 - cos a, and its square root."""
    e = 0.5 * w * w + 1.0 - cos(a)
    return sqrt(e) if e > 0.0 else 0.0


class ToyCore:
    """The pendulum's state (a, w), advanced in place."""

    def __init__(self, a: float, w: float) -> None:
        self.a = a
        self.w = w

    def advance(self, damping: float, h: float) -> None:
        """Ten Euler substeps of a'' = -sin a - damping a' over h."""
        n = 10
        dt = h / n
        for i in range(n):
            acc = -sin(self.a) - damping * self.w
            self.a = self.a + dt * self.w
            self.w = self.w + dt * acc
'''

CORE_PXD = """cimport cython
from libc.math cimport cos, sin, sqrt

@cython.locals(e=double)
cpdef double energy(double a, double w)

cdef class ToyCore:
    cdef public double a
    cdef public double w
    @cython.locals(i=int, n=int, dt=double, acc=double)
    cpdef void advance(self, double damping, double h)
"""

PORTS_PY = '''"""Ports of the toy pendulum."""

from ..common.ports import real_input, real_output, real_parameter

PORTS = (
    real_input("damping", "1/s", "damping of the pendulum", 0.1),
    real_output("a", "rad", "angle", ()),
    real_output("w", "rad/s", "rate", ()),
    real_output("E", "1", "square root of the energy", ()),
    real_parameter("a0", "rad", "initial angle", 1.0),
    real_parameter("w0", "rad/s", "initial rate", 0.0),
)
'''

SLAVE_PY = '''"""pythonfmu adapter of the toy pendulum: its hot module through fmus.common.native.load."""

from ..common import native
from ..common.slave import PortSlave
from .ports import PORTS

core = native.load(__package__, "core")


class Toy(PortSlave):
    """A damped pendulum."""

    description = "A damped pendulum (a test model with a hot module)"
    PORTS = PORTS

    def setup(self):
        self.core = core.ToyCore(float(self.values["a0"]), float(self.values["w0"]))

    def model_state(self):
        return [self.core.a, self.core.w]

    def set_model_state(self, state):
        self.core.a, self.core.w = state

    def evaluate(self):
        v = self.values
        v["a"], v["w"] = self.core.a, self.core.w
        v["E"] = core.energy(self.core.a, self.core.w)

    def advance(self, t, h):
        self.core.advance(float(self.values["damping"]), h)
'''


def stage_toy(root: Path, package: str = PACKAGE) -> Path:
    """``root/<package>/`` holding a copy of fmus/common and the toy model ``toy``; returns it."""
    pkg = Path(root) / package
    if not pkg.exists():
        pkg.mkdir(parents=True)
        (pkg / "__init__.py").write_text('"""Toy models."""\n')
        shutil.copytree(PROJECT_COMMON, pkg / "common", ignore=shutil.ignore_patterns("__pycache__", "*.so*"))
        toy = pkg / "toy"
        toy.mkdir()
        files = {
            "__init__.py": "",
            "core.py": CORE_PY,
            "core.pxd": CORE_PXD,
            "ports.py": PORTS_PY,
            "slave.py": SLAVE_PY,
        }
        for name, text in files.items():
            (toy / name).write_text(text)
    return pkg


def toy_ports(root: Path, package: str = PACKAGE):  # noqa: ANN201 - a tuple of Port
    """The toy's port declarations (``root`` is put on sys.path)."""
    stage_toy(root, package)
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    return importlib.import_module(f"{package}.toy.ports").PORTS


def build_toy(out_dir: Path, root: Path) -> Path:
    """``out_dir/Toy.fmu`` built by the project's build from the toy staged under ``root``."""
    from fmus.packaging.build import build_fmu
    from fmus.packaging.catalog import FmuSpec

    pkg = stage_toy(root)
    spec = FmuSpec("Toy", "toy", "A damped pendulum (a test model with a hot module)", 1.0, 0.01)
    return build_fmu(spec, out_dir, pkg, toy_ports(root))


#: Simulates each FMU (file or extracted folder) given with fmpy; prints, per path, the log and a hash of the outputs.
SIM = textwrap.dedent(
    """
    import hashlib, importlib.util, json, sys
    from fmpy import simulate_fmu
    out = {"cython_importable": importlib.util.find_spec("Cython") is not None}
    for path in sys.argv[1:]:
        log = []
        def logger(env, name, status, category, message):
            log.append([int(status), message.decode() if isinstance(message, bytes) else str(message)])
        r = simulate_fmu(path, stop_time=1.0, step_size=0.01, output_interval=0.01, logger=logger, debug_logging=True)
        out[path] = {"log": log, "outputs": hashlib.sha256(r.tobytes()).hexdigest(), "steps": len(r)}
    print(json.dumps(out))
    """
)


def simulate(python: str | Path, paths: list[Path], **env: str) -> dict:
    """:data:`SIM` run by ``python`` on ``paths`` in a fresh process (``env`` added to its environment)."""
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "TAILSITTER_NATIVE")}
    proc = subprocess.run(
        [str(python), "-c", SIM, *map(str, paths)],
        capture_output=True,
        text=True,
        env={**environ, **env},
        cwd=Path(paths[0]).parent,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def hot_log(run: dict) -> list[list]:
    """The messages of a run about hot modules ([status, text])."""
    return [m for m in run["log"] if "hot modules" in m[1]]


@pytest.fixture(scope="module", autouse=True)
def every_python() -> Iterator[None]:
    """This module builds for every CPython found, as `tailsitter build` does (tests/conftest.py sets one)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("TAILSITTER_NATIVE_PYTHONS", raising=False)
        yield


@pytest.fixture(scope="module")
def toy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("toy")
    return build_toy(root / "dist", root / "src")


def test_the_toy_fmu_validates_and_ships_its_hot_module_compiled_for_every_python_found(toy: Path) -> None:
    from fmus.packaging.native import describe

    assert validate(toy) == []
    targets = sorted(pythons(), key=lambda t: tuple(map(int, t.tag.split("."))))
    tags = ", ".join(t.tag for t in targets)
    assert len(targets) >= 1 and shipped(toy).modules == {"toy.core": tuple(t.tag for t in targets)}
    with zipfile.ZipFile(toy) as z:
        names = set(z.namelist())
        html = z.read("documentation/index.html").decode()
    (folder,) = {n.rsplit("/", 1)[0] + "/" for n in names if n.endswith("/toy/core.py")}
    assert {folder + "core.py", folder + "core.pxd"} <= names  # the Python source beside the extensions
    for t in targets:
        assert {folder + "core" + t.suffix, folder + "core" + t.suffix + ".json"} <= names
    assert f"<code>toy.core</code>: compiled for CPython {tags}" in html
    assert describe(shipped(toy)) == f"hot modules: toy.core compiled for CPython {tags}"


def test_an_instance_logs_its_hot_module_compiled_and_as_python_when_asked_with_the_same_outputs(toy: Path) -> None:
    compiled = simulate(sys.executable, [toy])[str(toy)]
    python = simulate(sys.executable, [toy], TAILSITTER_NATIVE="0")[str(toy)]
    assert hot_log(compiled) == [[0, "Toy: hot modules: compiled: toy.core"]]
    assert hot_log(python) == [[0, "Toy: hot modules: toy.core runs as Python: TAILSITTER_NATIVE=0"]]  # info: asked
    assert compiled["steps"] == 101 and compiled["outputs"] == python["outputs"]  # the same bits


def _locked(name: str) -> str:
    lock = (PROJECT_COMMON.parents[1] / "requirements.lock").read_text()
    match = re.search(rf"^{re.escape(name)}==(\S+)", lock, re.MULTILINE)
    assert match, f"{name} is not in requirements.lock"
    return match.group(1)


#: What pip prints when it cannot reach an index (offline machine), as opposed to a real install failure.
OFFLINE = re.compile(
    r"Failed to establish a new connection|Network is unreachable|Temporary failure in name resolution|"
    r"No matching distribution found|Could not find a version that satisfies"
)


@pytest.mark.slow
def test_in_a_bare_venv_the_hot_module_loads_compiled_and_falls_back_on_a_missing_or_stale_extension(
    toy: Path, tmp_path: Path
) -> None:
    """A venv with only fmpy, pythonfmu, numpy and scipy (no Cython, no project): the toy runs compiled; with its
    extension deleted from the extracted FMU, or its stamp naming other sources, it runs as Python, says why in
    a warning, and gives the same outputs to the bit."""
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / "bin" / "python"
    locked = [f"{n}=={_locked(n)}" for n in ("fmpy", "pythonfmu", "numpy", "scipy")]
    pip = subprocess.run([str(python), "-m", "pip", "install", "-q", *locked], capture_output=True, text=True)
    if pip.returncode and OFFLINE.search(pip.stderr):
        pytest.skip(f"the package index is unreachable (this test installs {' '.join(locked)}): {pip.stderr[-300:]}")
    assert pip.returncode == 0, pip.stderr[-2000:]
    suffix = subprocess.check_output(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_config_var('EXT_SUFFIX'))"], text=True
    ).strip()
    missing, stale = (
        Path(extract(str(toy), str(tmp_path / "missing"))),
        Path(extract(str(toy), str(tmp_path / "stale"))),
    )
    (extension,) = missing.glob(f"resources/*/toy/core{suffix}")
    extension.unlink()
    (stamp,) = stale.glob(f"resources/*/toy/core{suffix}.json")
    stamp.write_text(json.dumps({"module": "x", "source_sha256": "0" * 64}))
    # one process each: the three share one build hash, so one process would import the first one's modules
    runs = [simulate(python, [p]) for p in (toy, missing, stale)]
    assert [run.pop("cython_importable") for run in runs] == [False] * 3
    compiled, no_extension, wrong_stamp = (run[str(p)] for run, p in zip(runs, (toy, missing, stale), strict=True))
    assert hot_log(compiled) == [[0, "Toy: hot modules: compiled: toy.core"]]
    why = f"no compiled module for this interpreter ({suffix}) beside core.py"
    assert hot_log(no_extension) == [[1, f"Toy: hot modules: toy.core runs as Python: {why}"]]  # 1: fmi2Warning
    why = f"core{suffix} was built from other sources than core.py and core.pxd"
    assert hot_log(wrong_stamp) == [[1, f"Toy: hot modules: toy.core runs as Python: {why}"]]
    assert compiled["steps"] == 101
    assert compiled["outputs"] == no_extension["outputs"] == wrong_stamp["outputs"]
    assert compiled["outputs"] == simulate(sys.executable, [toy])[str(toy)]["outputs"]  # as in the build's Python
    from fmus.packaging import build_fmu, find

    plant = build_fmu(find("QuadBiplane"), tmp_path / "dist")  # a project FMU: its hot module compiled there too
    assert hot_log(simulate(python, [plant])[str(plant)]) == [[0, "QuadBiplane: hot modules: compiled: plant.core"]]


def test_a_build_without_a_c_compiler_ships_the_python_path_and_says_so(
    toy: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]
) -> None:
    from fmus.packaging.native import describe

    monkeypatch.setenv("CC", "/nonexistent")
    path = build_toy(tmp_path / "dist", tmp_path / "src")
    err = capfd.readouterr().err
    assert "tailsitter build: Toy: toy.core: the C compiler CC=/nonexistent is not there" in err
    assert "tailsitter build: Toy ships toy.core as Python only" in err
    assert validate(path) == []
    assert shipped(path).modules == {"toy.core": ()}
    with zipfile.ZipFile(path) as z:
        assert not [n for n in z.namelist() if n.endswith((".so", ".so.json")) and "/toy/" in n]
        html = z.read("documentation/index.html").decode()
    assert "<code>toy.core</code>: Python only in this build" in html and "CC=/nonexistent is not there" in html
    assert (
        describe(shipped(path))
        == "hot modules: toy.core as Python only (toy.core: the C compiler CC=/nonexistent is not there)"
    )
    monkeypatch.delenv("CC")
    run = simulate(sys.executable, [path])[str(path)]
    suffix = pythons()[0].suffix
    why = f"no compiled module for this interpreter ({suffix}) beside core.py"
    assert hot_log(run) == [[1, f"Toy: hot modules: toy.core runs as Python: {why}"]]
    assert run["outputs"] == simulate(sys.executable, [toy])[str(toy)]["outputs"]


#: Loads the toy's hot module from an extracted FMU's resources with the staged package's own loader.
LOAD = textwrap.dedent(
    """
    import importlib, json, sys
    sys.path.insert(0, sys.argv[1])
    native = importlib.import_module(sys.argv[2] + ".common.native")
    core = native.load(sys.argv[2] + ".toy", "core")
    state = core.ToyCore(1.0, 0.5)
    for k in range(1000):
        state.advance(0.1, 0.01)
    print(json.dumps({"compiled": native.compiled(core), "status": list(native.STATUS.values()),
                      "bits": [state.a.hex(), state.w.hex(), core.energy(state.a, state.w).hex()]}))
    """
)


def test_every_python_the_fmu_was_built_for_loads_its_extension_with_the_same_bits(toy: Path, tmp_path: Path) -> None:
    """One Cython C file compiled against each CPython's headers: each interpreter takes its own extension."""
    folder = Path(extract(str(toy), str(tmp_path / "x")))
    (package,) = {p.parent.parent.name for p in folder.glob("resources/*/toy/core.py")}
    runs = {}
    for target in pythons():
        done = subprocess.run(
            [target.executable, "-I", "-c", LOAD, str(folder / "resources"), package],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        runs[target.tag] = json.loads(done.stdout)
    assert all(run["compiled"] and run["status"] == ["compiled"] for run in runs.values()), runs
    assert len({json.dumps(run["bits"]) for run in runs.values()}) == 1  # every Python, the same bits


def test_provenance_records_the_pythons_an_fmu_has_extensions_for_and_how_hot_modules_run_here(toy: Path) -> None:
    from cosim.provenance import ROOT, fmu_hot_modules, hot_modules_in_process
    from fmus.common import native
    from fmus.packaging.native import hot_modules

    tags = sorted((t.tag for t in pythons()), key=lambda t: tuple(map(int, t.split("."))))
    assert fmu_hot_modules({"toy": toy, "none": toy.with_name("missing.fmu")}) == {"toy": {"toy.core": tags}}
    names = {".".join(py.relative_to(ROOT).with_suffix("").parts) for py in hot_modules(ROOT / "fmus")}
    here = hot_modules_in_process()
    assert set(here) == names and all(here[name] == native.STATUS[name] for name in names)
    script = "import json; from cosim.provenance import record; print(json.dumps(record()['hot_modules']))"
    env = {**os.environ, native.ENV: "0"}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout) == dict.fromkeys(names, "TAILSITTER_NATIVE=0")  # a run as Python, recorded so
