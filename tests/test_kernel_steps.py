"""The kernel in named steps (issues #26, #27): the same results to the bit as the kernel before the split, on the
V.A loop's floor units and on toy units of every kind, and the tail-sitter's ground rule handed in by the loop layer.

The kernel before is that of commit :data:`BEFORE` (its ``cosim/core`` read with ``git show`` into a temporary
package); without the repository's history those comparisons skip.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from cosim.bench import floor
from cosim.core import stops
from cosim.core.errors import SystemDescriptionError
from cosim.core.kernel import Kernel
from cosim.core.selection import Recording
from cosim.core.stepper import Stepper
from cosim.core.stops import Ground
from cosim.core.system import Connection
from cosim.core.variables import Interface, Variable

ROOT = Path(__file__).resolve().parents[1]
#: The last commit of the kernel before it was split into named steps and its glue cut.
BEFORE = "318c847"


@pytest.fixture(scope="module")
def before(tmp_path_factory: pytest.TempPathFactory) -> dict[str, ModuleType]:
    """The modules of the kernel of :data:`BEFORE`, imported as the package ``core_before``."""
    folder = tmp_path_factory.mktemp("before")
    listing = subprocess.run(
        ["git", "-C", str(ROOT), "ls-tree", "--name-only", f"{BEFORE}:cosim/core"], capture_output=True, text=True
    )
    if listing.returncode != 0:
        pytest.skip(f"commit {BEFORE} is not in this repository's history: {listing.stderr.strip()}")
    package = folder / "core_before"
    package.mkdir()
    for name in listing.stdout.split():
        text = subprocess.run(
            ["git", "-C", str(ROOT), "show", f"{BEFORE}:cosim/core/{name}"], capture_output=True, check=True
        ).stdout
        (package / name).write_bytes(text)
    sys.path.insert(0, str(folder))
    try:
        return {m: importlib.import_module(f"core_before.{m}") for m in ("kernel", "selection", "stops")}
    finally:
        sys.path.remove(str(folder))


def assert_same(new: object, old: object) -> None:
    """Two Results equal to the bit: times, columns, types, stop cause, and the columns kept at every step."""
    assert list(new.columns) == list(old.columns)  # type: ignore[attr-defined]
    np.testing.assert_array_equal(new.time, old.time)  # type: ignore[attr-defined]
    for c in old.columns:  # type: ignore[attr-defined]
        a, b = new[c], old[c]  # type: ignore[index]
        assert a.dtype == b.dtype, c
        if a.dtype.kind == "f":
            assert a.tobytes() == b.tobytes(), c  # NaN and -0.0 included
        else:
            assert list(a) == list(b), c
    assert new.types == old.types  # type: ignore[attr-defined]
    assert new.stop.as_dict() == old.stop.as_dict()  # type: ignore[attr-defined]
    if old.every_step is None:  # type: ignore[attr-defined]
        assert new.every_step is None  # type: ignore[attr-defined]
    else:
        assert_same(new.every_step, old.every_step)  # type: ignore[attr-defined]


# ------------------------------------------------------------------ the V.A loop's floor units
def _va_system() -> object:
    from cosim import runner

    return runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=0.3, step=0.001).system


def _floor_units(system: object) -> dict[str, Stepper]:
    return dict(floor.floor_kernel(system).units)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("coupling", "sample"), [("gauss-seidel", "after-step"), ("jacobi", "after-step"), ("jacobi", "after-exchange")]
)
def test_the_va_loop_flies_the_same_to_the_bit(before: dict[str, ModuleType], coupling: str, sample: str) -> None:
    system = _va_system()
    args = (system.connections, system.parameters, coupling, "propagate", sample)  # type: ignore[attr-defined]
    with Kernel(_floor_units(system), *args) as new, before["kernel"].Kernel(_floor_units(system), *args) as old:
        r_new, r_old = new.run(0.3, 0.001), old.run(0.3, 0.001)
    assert r_new.completed and len(r_new.time) == 301
    assert_same(r_new, r_old)


def test_a_thinned_streamed_run_and_a_limit_give_the_same_rows_and_file(
    before: dict[str, ModuleType], tmp_path: Path
) -> None:
    """Recording thinned to every 10th row of two patterns, streamed to CSV, stopped by a limit mid-run."""
    system = _va_system()
    patterns = ("plant.*", "controller.e_*")
    runs, limit = {}, None
    for limited in (False, True):
        for name, kernel_module, recording in (
            ("new", sys.modules["cosim.core.kernel"], Recording(0.01, patterns)),
            ("old", before["kernel"], before["selection"].Recording(0.01, patterns)),
        ):
            csv = tmp_path / f"{name}-{limited}.csv"
            with kernel_module.Kernel(_floor_units(system), system.connections, system.parameters) as k:  # type: ignore[attr-defined]
                runs[name, limited] = k.run(0.3, 0.001, max_abs=limit, stream=csv, recording=recording)
        free = runs["new", False]
        growing = next(c for c in free.columns if 4 * abs(free[c][0]) < np.max(np.abs(free[c])))
        limit = {growing: float(np.max(np.abs(free[growing]))) / 2}  # reached mid-run
    for limited in (False, True):
        assert_same(runs["new", limited], runs["old", limited])
        new_csv, old_csv = (tmp_path / f"{n}-{limited}.csv" for n in ("new", "old"))
        assert new_csv.read_bytes() == old_csv.read_bytes()
    assert runs["new", False].completed and len(runs["new", False].time) == 31
    stopped = runs["new", True]
    assert stopped.stop.kind == "limit" and stopped.stop.variable in limit and 0 < stopped.time[-1] < 0.3


# ------------------------------------------------------------------ toy units of every kind
class Toy(Stepper):
    """x' = u - x by explicit Euler, y = 2 x + u (direct feedthrough), an Integer count, a Boolean, a String."""

    def __init__(self, name: str, gain: float = 1.0) -> None:
        names = [
            ("x", "Real", "output"),
            ("y", "Real", "output"),
            ("n", "Integer", "output"),
            ("b", "Boolean", "output"),
        ]
        names += [("s", "String", "output"), ("u", "Real", "input"), ("w", "Real", "input"), ("m", "Integer", "input")]
        names += [("c", "Boolean", "input"), ("t", "String", "input")]
        vs = {n: Variable(n, vr, kind, c) for vr, (n, kind, c) in enumerate(names)}
        self._declare(
            Interface(
                name,
                vs,
                {"x": frozenset(), "y": frozenset({"u"}), "n": frozenset(), "b": frozenset(), "s": frozenset()},
            )
        )
        self.gain = gain

    def bind(self, inputs: list[Variable]) -> None:  # type: ignore[override]
        super().bind(inputs)
        self._slots = {v.name: (v.kind, i) for vs in self.in_vars.values() for i, v in enumerate(vs)}

    def _in(self, name: str, default: object) -> object:
        if name not in self._slots:
            return default
        kind, i = self._slots[name]
        value = self.inp[kind][i]
        return default if value is None else value  # not written yet (a late input at the first propagation)

    def instantiate(self) -> None:
        self.x, self.count, self.time = 0.5 * self.gain, 0, 0.0

    def set_value(self, var: Variable, value: object) -> None:
        pass

    def setup_experiment(self, start_time: float, stop_time: float) -> None:
        self.time = start_time

    def enter_initialization(self) -> None:
        pass

    def exit_initialization(self) -> None:
        pass

    def read_outputs(self) -> None:
        u = float(self._in("u", 1.0)) + 0.25 * float(self._in("w", 0.0))
        self.out["Real"][:] = (self.x, 2.0 * self.x + u)
        self.out["Integer"][:] = [self.count + int(self._in("m", 0))]
        self.out["Boolean"][:] = [self.count % 2 == 0 or bool(self._in("c", False))]
        self.out["String"][:] = [f"{self.name}{self.count}{self._in('t', '')}"[:12]]

    def write_inputs(self) -> None:
        pass

    def do_step(self, t: float, h: float) -> bool:
        u = float(self._in("u", 1.0)) + 0.25 * float(self._in("w", 0.0))
        self.x += h * self.gain * (u - self.x)
        self.count += 1
        self.time = t + h
        return True

    def close(self) -> None:
        pass


def _toys() -> dict[str, Stepper]:
    return {"a": Toy("a"), "b": Toy("b", 3.0), "c": Toy("c", 0.5)}


#: a feeds b (y into w: a slot out of order, so the route is a fancy copy), b feeds c, c feeds a back through x
#: (no feedthrough: a late route), and every other kind.
TOY_LINKS = [
    Connection("a", "y", "b", "w"),
    Connection("a", "x", "b", "u"),
    Connection("a", "n", "b", "m"),
    Connection("a", "b", "b", "c"),
    Connection("a", "s", "b", "t"),
    Connection("b", "y", "c", "u"),
    Connection("b", "s", "c", "t"),
    Connection("c", "x", "a", "w"),
    Connection("c", "n", "a", "m"),
]


@pytest.mark.parametrize(
    ("coupling", "sample", "clock", "stop"),
    [
        ("gauss-seidel", "after-step", "float", 2.0),
        ("gauss-seidel", "after-step", "nanoseconds", 2.05),
        ("gauss-seidel", "after-step", "sum", 2.0),
        ("jacobi", "after-step", "float", 2.05),
        ("jacobi", "after-exchange", "nanoseconds", 2.0),
    ],
)
def test_toys_of_every_kind_run_the_same_to_the_bit(
    before: dict[str, ModuleType], coupling: str, sample: str, clock: str, stop: float
) -> None:
    args = (TOY_LINKS, None, coupling, "propagate", sample)
    with Kernel(_toys(), *args) as new, before["kernel"].Kernel(_toys(), *args) as old:
        a, b = new.run(stop, 0.1, clock=clock), old.run(stop, 0.1, clock=clock)
    assert a.completed and a["b.s"].dtype == object and a["a.n"].dtype == np.int64
    assert_same(a, b)
    assert {r.src: _kind_of_copy(r) for r in new.routes["b"] if r.kind == "Real"} == {"a": "fancy"}


def _kind_of_copy(route: object) -> str:
    from cosim.core.exchange import _span

    return "views" if _span(route.dst_idx) and _span(route.src_idx) else "fancy"  # type: ignore[attr-defined]


def test_the_zero_start_and_a_non_finite_stop_are_the_same(before: dict[str, ModuleType]) -> None:
    class Blows(Toy):
        def read_outputs(self) -> None:
            super().read_outputs()
            if self.count >= 7:
                self.out["Real"][1] = np.inf

    for initialization in ("zero-inputs", "propagate"):
        args = (TOY_LINKS, None, "gauss-seidel", initialization)
        units_new, units_old = _toys(), _toys()
        units_new["c"], units_old["c"] = Blows("c", 0.5), Blows("c", 0.5)
        with Kernel(units_new, *args) as new, before["kernel"].Kernel(units_old, *args) as old:
            a, b = new.run(2.0, 0.1), old.run(2.0, 0.1)
        assert a.stop.kind == "non-finite" and a.stop.variable == "c.y" and a.time[-1] == pytest.approx(0.7)
        assert_same(a, b)


# ------------------------------------------------------------------ the ground rule comes from the loop layer
class Drop(Toy):
    """z = t^2 - 2 t (Z down): up to 1 at t = 1, back through the ground at t = 2."""

    def read_outputs(self) -> None:
        super().read_outputs()
        self.out["Real"][0] = self.time * self.time - 2.0 * self.time


def test_the_ground_rule_is_the_one_handed_in(before: dict[str, ModuleType]) -> None:
    """A toy without the tail-sitter's altitude column: no rule by default, and the column and take-off altitude of
    the Ground it is handed; the old kernel's ``stop_on_ground="drop.x"`` (its own 0.1 m) stops at the same row."""
    with Kernel({"drop": Drop("drop")}, []) as k:
        free = k.run(3.0, 0.125)
        assert free.completed and free["drop.x"][-1] == 3.0  # nothing stops it: the kernel has no ground of its own
        with pytest.raises(SystemDescriptionError, match="gives no ground rule"):
            k.run(3.0, 0.125, stop_on_ground=True)
        low = k.run(3.0, 0.125, stop_on_ground=Ground("drop.x", 0.5))
        assert low.stop.kind == "ground" and low.time[-1] == 2.125 and low.stop.value == 2.125**2 - 4.25
        assert k.run(3.0, 0.125, stop_on_ground=Ground("drop.x", 1.5)).completed  # never that high: never airborne
        with pytest.raises(SystemDescriptionError, match="needs a recorded plant.z"):
            k.run(3.0, 0.125, stop_on_ground=Ground("plant.z", 0.1))
    handed = Kernel({"drop": Drop("drop")}, [], ground=Ground("drop.x", 0.1))
    with handed, before["kernel"].Kernel({"drop": Drop("drop")}, []) as old:
        assert_same(handed.run(3.0, 0.125, stop_on_ground=True), old.run(3.0, 0.125, stop_on_ground="drop.x"))


def test_the_tail_sitters_ground_rule_lives_in_the_loop_layer_and_reaches_the_kernel(tmp_path: Path) -> None:
    from cosim.loop import systems
    from cosim.paper import metrics

    assert systems.GROUND == Ground("plant.z", 0.1) and systems.ALTITUDE_COLUMN == "plant.z"
    assert metrics.TAKEOFF_ALTITUDE is systems.TAKEOFF_ALTITUDE  # one definition, the metrics' take-off too
    assert not hasattr(stops, "TAKEOFF_ALTITUDE") and not hasattr(stops, "ALTITUDE_COLUMN")
    for source in (ROOT / "cosim" / "core").glob("*.py"):
        text = source.read_text()
        assert "plant.z" not in text and "TAKEOFF" not in text, source.name
    file = tmp_path / "s.json"
    file.write_text('{"components": {"plant": "QuadBiplane.fmu"}, "connections": []}')
    based = tmp_path / "b.json"
    based.write_text('{"system": "open-loop", "parameters": {"plant.z0": -1.0}}')
    for system in (
        systems.closed_loop(),
        systems.closed_loop_ideal(),
        systems.open_loop().with_parameters({"plant.m": 2.0}).with_component("plant", "Q.fmu"),
        systems.load("closed-loop"),
        systems.load(file),
        systems.load(based),
        systems.insert(systems.closed_loop(), systems.Disturbances(wind="dryden")),
    ):
        assert system.ground is systems.GROUND, system.name
    # a kernel built from a system (Master, InProcessMaster) applies that system's rule when asked for True
    kernel = Kernel({"plant": Drop("plant")}, [])
    kernel.system = systems.open_loop()
    with pytest.raises(SystemDescriptionError, match="needs a recorded plant.z"):  # the rule of the system, resolved
        kernel.stop_rules(None, True)
    assert kernel.stop_rules(None, False).ground is None


# ------------------------------------------------------------------ the rest of #27
def test_a_unit_names_its_interface_attributes_and_delegates_nothing_else() -> None:
    toy = Toy("a")
    assert "__getattr__" not in vars(Stepper)
    assert toy.outputs is toy.interface.outputs and toy.inputs is toy.interface.inputs
    assert toy.feedthrough_inputs == frozenset({"u"}) and toy.variable("y").type == "Real"
    with pytest.raises(AttributeError):
        toy.label  # noqa: B018 - the interface's, not the unit's: a unit says it with describe()


def test_the_campaigns_take_cosim_through_a_module_not_named_after_the_kernel() -> None:
    assert importlib.util.find_spec("cosim.campaign.kernel") is None
    imports = importlib.import_module("cosim.campaign.imports")
    assert not any(isinstance(v, type) and issubclass(v, Kernel) for v in vars(imports).values())


def _imports_of(path: Path, module: str, modules: set[str]) -> set[str]:
    """The modules ``module`` imports: ``from P import m`` of a submodule m is P.m alone (P's own names: P)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            target = ".".join([*base, node.module] if node.module else base) if node.level else node.module or ""
            subs = {f"{target}.{a.name}" for a in node.names} & modules
            found |= subs if len(subs) == len(node.names) else {*subs, target}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
    return found


def test_no_import_cycle_in_cosim_or_fmus() -> None:
    """Every import, lazy ones included, of every module of cosim/ and fmus/: the graph has no cycle."""
    modules = {}
    for top in ("cosim", "fmus"):
        for path in (ROOT / top).rglob("*.py"):
            name = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
            modules[name] = path
    graph = {m: {t for t in _imports_of(p, m, set(modules)) if t in modules and t != m} for m, p in modules.items()}
    state: dict[str, int] = {}

    def visit(m: str, trail: list[str]) -> None:
        state[m] = 1
        for t in sorted(graph[m]):
            assert state.get(t) != 1, " -> ".join([*trail[trail.index(t) :], t]) if t in trail else t
            if t not in state:
                visit(t, [*trail, t])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
