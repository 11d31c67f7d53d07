"""The kernel as a general FMI 2.0 master: every variable type, fmpy.simulate_fmu's numbers, an FMU's own end,
a shorter last step, and the same failure behaviour on every engine (FMU, in process, floor)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from testfmus import build_stair, build_typed, typed_module

from cosim.bench import floor
from cosim.core.errors import SystemDescriptionError
from cosim.core.fmi import FmiStepper
from cosim.core.grid import TimeGrid
from cosim.core.kernel import Kernel
from cosim.core.master import Master, simulate
from cosim.core.stepper import CallFailed, Stepper
from cosim.core.system import Connection, System
from cosim.loop.inprocess import SlaveStepper


@pytest.fixture(scope="module")
def test_fmus(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("testfmus")
    build_typed(out, out / "src")
    build_stair(out)
    return out


def _typed_class(test_fmus: Path) -> type:
    return typed_module(test_fmus / "src", "slave").Typed


# ------------------------------------------------------------------ a general master
def test_every_output_type_equals_fmpy_simulate_fmu(test_fmus: Path) -> None:
    """Real, Integer, Boolean and Enumeration outputs of one FMU alone, as fmpy records them, exactly.

    The step is a binary fraction: the kernel passes the nominal h to every doStep, fmpy.simulate_fmu the
    difference of its grid points, and for a clock t + h those agree to the bit only where both are exact.
    """
    path = str(test_fmus / "Typed.fmu")
    start = {"k": 3.0, "u": 0.5, "n_in": 7, "b_in": True, "mode": 2}
    ref = simulate_fmu(path, stop_time=2.0, output_interval=0.125, start_values=start)
    ours = simulate(System({"typed": path}, None, {"typed": start}), ".", 2.0, 0.125)
    assert ours.completed and ours.stop.kind == "completed"
    assert len(ours.time) == len(ref["time"])
    np.testing.assert_array_equal(ours.time, ref["time"])
    for name in ref.dtype.names[1:]:
        np.testing.assert_array_equal(ours[f"typed.{name}"], ref[name], err_msg=name)
    assert ours["typed.y"].dtype == np.float64 and ours["typed.count"].dtype == np.int64
    assert ours["typed.even"].dtype == bool and ours["typed.label"][3] == "a:3"
    assert ours.types["typed.mode_out"] == "Enumeration" and set(ours["typed.mode_out"]) == {2}


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_every_type_connects_with_the_documented_delay(test_fmus: Path, coupling: str) -> None:
    """a -> b for each type: Gauss-Seidel passes a's value at t_k, Jacobi a's value at t_k-1 (one step)."""
    path = str(test_fmus / "Typed.fmu")
    links = [("y", "u"), ("n_out", "n_in"), ("b_out", "b_in"), ("label", "s_in"), ("mode_out", "mode_in")]
    system = System(
        {"a": path, "b": path},
        [Connection("a", o, "b", i) for o, i in links],
        {"a": {"u": 1.0, "n_in": 5, "b_in": True, "s_in": "x", "mode_in": "fast"}, "b": {"k": 10.0}},
    )
    r = simulate(system, ".", 1.0, 0.25, coupling=coupling)
    assert r.completed
    delay = 0 if coupling == "gauss-seidel" else 1
    a_y, a_label = r["a.y"], r["a.label"]
    for k in range(delay, len(r.time)):
        src = k - delay
        assert r["b.y"][k] == 10.0 * a_y[src] + r.time[k]
        assert r["b.n_out"][k] == 2 * r["a.n_out"][src] == 20
        assert r["b.b_out"][k] == (not r["a.b_out"][src])
        assert r["b.label"][k] == f"{a_label[src]}:{k}"
        assert r["b.mode_out"][k] == r["a.mode_out"][src] == 3


def test_types_are_checked_and_enumerations_set_by_name(test_fmus: Path) -> None:
    path = str(test_fmus / "Typed.fmu")
    two = {"a": path, "b": path}
    with pytest.raises(SystemDescriptionError, match="type mismatch, Integer output to Real input"):
        Master(System(two, [Connection("a", "count", "b", "u")], {}), ".")
    with pytest.raises(SystemDescriptionError, match="type mismatch, Enumeration output to Integer input"):
        Master(System(two, [Connection("a", "mode_out", "b", "n_in")], {}), ".")
    with pytest.raises(SystemDescriptionError, match=r"typed.mode is an Enumeration: 'turbo' is not one of slow \(1\)"):
        Master(System({"typed": path}, None, {"typed": {"mode": "turbo"}}), ".")
    with pytest.raises(SystemDescriptionError, match="typed.b_in is Boolean: 'maybe' is not one of true, false"):
        Master(System({"typed": path}, None, {"typed": {"b_in": "maybe"}}), ".")
    for value, want in (("medium", 2), (3, 3), ("1", 1)):
        r = simulate(System({"typed": path}, None, {"typed": {"mode": value}}), ".", 0.1, 0.1)
        assert list(r["typed.mode_out"]) == [want, want]


def test_typed_results_round_trip_through_csv(test_fmus: Path, tmp_path: Path) -> None:
    from cosim.core.results import Results

    path = str(test_fmus / "Typed.fmu")
    r = simulate(System({"t": path}, None, {"t": {"s_in": 'he said "a, b"'}}), ".", 0.5, 0.1, stream=tmp_path / "r.csv")
    back = Results.read_csv(tmp_path / "r.csv")
    for name, values in r.columns.items():
        np.testing.assert_array_equal(back[name], values, err_msg=name)
        assert back[name].dtype == values.dtype, name


@pytest.mark.parametrize(("stop_at", "t_end", "counter"), [(9.0, 9.0, 10), (8.75, 8.75, 9)])
def test_an_fmu_that_ends_the_simulation_is_a_normal_end(
    test_fmus: Path, stop_at: float, t_end: float, counter: int
) -> None:
    """Stair ends the simulation at stop_at (fmi2Discard, fmi2Terminated) in the step from 8.5 s: its last row is
    its outputs at its fmi2LastSuccessfulTime, as fmpy.simulate_fmu records them (9 s, counter 10 at the end of the
    step; 8.75 s inside it), and the stop message gives that time, not the step's start."""
    path = str(test_fmus / "Stair.fmu")
    ref = simulate_fmu(path, stop_time=10.0, output_interval=0.5, start_values={"stop_at": stop_at})
    r = simulate(System({"stair": path}, None, {"stair": {"stop_at": stop_at}}), ".", 10.0, 0.5)
    assert r.completed and r.stop.kind == "terminated" and r.stop.component == "stair"
    assert r.stop_reason == f"stair ended the simulation at t = {t_end:g} s (fmi2Terminated)"
    assert r.stop.time == t_end
    assert (r.time[-1], r["stair.counter"][-1], r["stair.x"][-1]) == (t_end, counter, float(counter))
    assert r.time[-2] == 8.5 and r["stair.counter"][-2] == 9
    np.testing.assert_array_equal(r.time, ref["time"])
    np.testing.assert_array_equal(r["stair.counter"], ref["counter"])
    np.testing.assert_array_equal(r["stair.x"], ref["x"])


def test_an_fmu_that_ends_the_simulation_at_a_fine_step_ends_where_fmpy_does(test_fmus: Path, tmp_path: Path) -> None:
    """At 10 ms the step from 8.99 s reaches 9 s: the master's last row is (9.0, 10), as fmpy's, streamed too."""
    from cosim.core.results import Results

    path = str(test_fmus / "Stair.fmu")
    ref = simulate_fmu(path, stop_time=10.0, output_interval=0.01)
    r = simulate(System({"stair": path}, None, {}), ".", 10.0, 0.01, stream=tmp_path / "r.csv")
    assert (ref["time"][-1], ref["counter"][-1]) == (9.0, 10)
    assert (r.time[-1], r["stair.counter"][-1]) == (9.0, 10) and r.time[-2] == pytest.approx(8.99)
    assert r.stop_reason == "stair ended the simulation at t = 9 s (fmi2Terminated)"
    back = Results.read_csv(tmp_path / "r.csv")
    assert (back.time[-1], back["stair.counter"][-1]) == (9.0, 10)


def test_an_fmu_that_ends_without_its_last_time_ends_at_the_step_it_completed(test_fmus: Path) -> None:
    """fmi2GetRealStatus is optional: refused, the run ends at the start of the discarded step, no row added."""
    master = Master(System({"stair": str(test_fmus / "Stair.fmu")}, None, {"stair": {"stop_at": 8.75}}), ".")
    unit = master.units["stair"]
    load = unit._load_functions

    def without_real_status() -> dict:
        functions = load()
        functions["fmi2GetRealStatus"] = lambda *args: 2  # fmi2Discard: not offered
        return functions

    unit._load_functions = without_real_status  # type: ignore[method-assign]
    with master:
        r = master.run(10.0, 0.5)
    assert r.completed and r.stop.kind == "terminated" and r.stop.time == 8.5
    assert r.stop_reason == "stair ended the simulation at t = 8.5 s (fmi2Terminated)"
    assert (r.time[-1], r["stair.counter"][-1]) == (8.5, 9)


def test_a_stop_time_off_the_grid_ends_with_a_shorter_last_step(test_fmus: Path) -> None:
    r = simulate(System({"t": str(test_fmus / "Typed.fmu")}, None, {}), ".", 1.1, 0.25)
    assert r.completed
    np.testing.assert_array_equal(r.time, [0.0, 0.25, 0.5, 0.75, 1.0, 1.1])
    assert r["t.clock"][-1] == 1.0 + (1.1 - 1.0)  # the FMU stepped t + h with h = 1.1 - 1.0


def test_the_engines_clocks_are_their_arithmetic_to_the_bit() -> None:
    """libcosim's clock (cosim/time.hpp): integer nanoseconds, t_k = k h_ns / 1e9 rounded once, h_k = t_k+1 - t_k,
    so t_k + h_k = t_k+1 exactly; fmpy.ssp's and ecos's: t += h in floating point."""
    ns = TimeGrid(0.0, 2.5, 0.01, "nanoseconds")
    assert ns.n == 250
    for k in range(ns.n):
        assert ns.times[k] == (k * 10_000_000) / 1e9
        assert ns.times[k] + ns.step(k) == ns.times[k + 1]
    assert len({ns.step(k) for k in range(ns.n)}) > 1  # the steps differ by ulps: what a model is handed
    # 2.01 s is 2009999999.9999998 ns as a double: the grid still ends on libcosim's 201st tick, not 1 ns short
    assert TimeGrid(0.0, 2.01, 0.01, "nanoseconds").times[-1] == 2_010_000_000 / 1e9
    added = TimeGrid(0.0, 2.5, 0.01, "sum")
    t = 0.0
    for k in range(added.n):
        assert added.times[k] == t and added.step(k) == 0.01
        t += 0.01
    assert added.times[-1] == t == 2.4999999999999907  # 250 additions of 0.01 end short of 2.5
    np.testing.assert_array_equal(TimeGrid(0.0, 2.5, 0.01).times, 0.01 * np.arange(251))
    with pytest.raises(SystemDescriptionError, match="clock = 'wall'"):
        TimeGrid(0.0, 1.0, 0.1, "wall")


# ------------------------------------------------------------ failures, every engine
class Spy:
    """Every call the kernel makes on a unit, and (FMUs) every FMI function, with what happened."""

    def __init__(self, unit: Stepper) -> None:
        self.calls: list[str] = []
        self.failed_at: int | None = None
        for method in ("read_outputs", "write_inputs", "do_step", "close", "set_value", "exit_initialization"):
            self._wrap(unit, method)
        if isinstance(unit, FmiStepper):
            load = unit._load_functions

            def wrapped_load() -> dict:
                return {name: self._fmi(name, fn) for name, fn in load().items()}

            unit._load_functions = wrapped_load  # type: ignore[method-assign]

    def _wrap(self, unit: Stepper, method: str) -> None:
        original = getattr(unit, method)

        def call(*args: object) -> object:
            self.calls.append(method)
            try:
                return original(*args)
            except CallFailed:
                self.failed_at = len(self.calls) if self.failed_at is None else self.failed_at
                raise

        setattr(unit, method, call)

    def _fmi(self, name: str, fn):  # noqa: ANN001, ANN202
        def call(*args: object) -> int:
            self.calls.append(name)
            return fn(*args)

        return call

    def after_failure(self) -> list[str]:
        assert self.failed_at is not None, self.calls
        return self.calls[self.failed_at :]


def _typed_system(test_fmus: Path, fail: str, fail_at: float = 0.5) -> System:
    path = str(test_fmus / "Typed.fmu")
    params = {"a": {"u": 1.0}, "b": {"fail": fail, "fail_at": fail_at}}
    return System({"a": path, "b": path}, [Connection("a", "y", "b", "u")], params)


def _kernel(engine: str, system: System, test_fmus: Path, tmp_path: Path) -> Kernel:
    if engine == "fmu":
        units = {n: FmiStepper(n, f, tmp_path) for n, f in system.components.items()}
    else:
        units = {n: SlaveStepper(n, _typed_class(test_fmus)) for n in system.components}
    return Kernel(units, system.connections, system.parameters)


CASES = [
    ("doStep", "refused", "fmi2DoStep", "Typed: doStep fails at t = 0.5 s", 0.5),
    ("getReal", "call-failed", "fmi2GetReal", "Typed: getReal fails at t = 0.5 s", 0.25),
    ("setReal", "call-failed", "fmi2SetReal", "Typed: setReal fails at t = 0.5 s", 0.25),
    ("nan", "non-finite", None, "non-finite value of b.y at t = 0.5 s", 0.5),
]


@pytest.mark.parametrize("engine", ["fmu", "inprocess"])
@pytest.mark.parametrize(("fail", "kind", "call", "message", "t_last"), CASES, ids=[c[0] for c in CASES])
def test_a_failure_stops_the_run_with_its_cause_and_keeps_the_results(
    test_fmus: Path, tmp_path: Path, engine: str, fail: str, kind: str, call: str | None, message: str, t_last: float
) -> None:
    kernel = _kernel(engine, _typed_system(test_fmus, fail), test_fmus, tmp_path)
    spies = {n: Spy(u) for n, u in kernel.units.items()}
    with kernel:
        r = kernel.run(2.0, 0.25, stream=tmp_path / "r.csv")
    assert not r.completed and r.stop.kind == kind
    assert message in r.stop_reason, r.stop_reason
    assert r.stop.call == call
    assert r.time[-1] == t_last  # every row up to the last consistent point is kept...
    np.testing.assert_array_equal(r["a.clock"], np.arange(len(r.time)) * 0.25)
    from cosim.core.results import Results

    assert list(Results.read_csv(tmp_path / "r.csv").time) == list(r.time)  # ... and streamed
    if kind != "non-finite":
        assert r.stop.component == "b" and kernel.units["b"].failed == "error"
        # after its failure, the instance is only freed (fmi2Error allows nothing else)
        allowed = {"close", "fmi2FreeInstance"}
        assert set(spies["b"].after_failure()) <= allowed, spies["b"].after_failure()
        assert spies["b"].after_failure()[:1] == ["close"]
    # the healthy instance is terminated normally
    if engine == "fmu":
        assert spies["a"].calls[-2:] == ["fmi2Terminate", "fmi2FreeInstance"]


def test_the_floor_fails_as_the_fmus_do(monkeypatch: pytest.MonkeyPatch) -> None:
    """A plant step that fails and an allocator whose outputs cannot be computed, on the floor's kernel."""
    from cosim import runner

    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=1.0)
    original_advance, original_evaluate = floor.PlantUnit.advance, floor.AllocatorUnit.evaluate

    def advance(self, t: float, h: float) -> None:  # noqa: ANN001
        if t >= 0.5:
            raise ValueError("math domain error")
        original_advance(self, t, h)

    monkeypatch.setattr(floor.PlantUnit, "advance", advance)
    r = floor.run_floor(run.system, run.stop_time, run.step)
    assert r.stop.kind == "refused" and r.stop.component == "plant" and r.time[-1] == 0.5
    assert (
        r.stop_reason
        == "plant refused the step at t = 0.5 s: QuadBiplane: the step from t = 0.5 s failed: math domain error"
    )
    monkeypatch.setattr(floor.PlantUnit, "advance", original_advance)

    def evaluate(self) -> None:  # noqa: ANN001 - the 41st evaluation overflows
        self.calls = getattr(self, "calls", 0) + 1
        if self.calls > 40:
            raise ArithmeticError("overflow")
        original_evaluate(self)

    monkeypatch.setattr(floor.AllocatorUnit, "evaluate", evaluate)
    r = floor.run_floor(run.system, run.stop_time, run.step)
    assert r.stop.kind == "call-failed" and r.stop.call == "fmi2GetReal" and r.stop.component == "allocator"
    assert "ThrustAllocator: the outputs cannot be computed: overflow" in r.stop_reason
    assert len(r.time) > 30  # kept up to the last consistent point


def test_run_twice_gives_the_same_results_and_frees_every_instance(test_fmus: Path, tmp_path: Path) -> None:
    system = _typed_system(test_fmus, "none")
    with Master(system, ".") as master:
        spies = {n: Spy(u) for n, u in master.units.items()}
        first = master.run(1.0, 0.25)
        second = master.run(1.0, 0.25)
    for name, values in first.columns.items():
        np.testing.assert_array_equal(second[name], values)
    for spy in spies.values():
        assert spy.calls.count("fmi2FreeInstance") == 2 and spy.calls.count("fmi2Terminate") == 2


def test_two_masters_keep_their_logs_apart(test_fmus: Path) -> None:
    """Same instance names in two live masters: one's error lands in its own log only."""
    with Master(_typed_system(test_fmus, "doStep"), ".") as bad, Master(_typed_system(test_fmus, "none"), ".") as good:
        r_bad = bad.run(1.0, 0.25)
        r_good = good.run(1.0, 0.25)
        assert "doStep fails" in r_bad.stop_reason and r_good.completed
        assert any("doStep fails" in text for _, text in bad.units["b"].log)
        assert not any("fails" in text for _, text in good.units["b"].log)


def test_an_fmu_without_outputs_section_depends_on_every_input(test_fmus: Path, tmp_path: Path) -> None:
    import re
    import zipfile

    src = test_fmus / "Typed.fmu"
    dst = tmp_path / "NoOutputs.fmu"
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for item in z.infolist():
            data = z.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb"<Outputs>.*?</Outputs>", b"", data, flags=re.S)
                data = re.sub(rb"<InitialUnknowns>.*?</InitialUnknowns>", b"", data, flags=re.S)
            out.writestr(item, data)
    unit = FmiStepper("x", dst, tmp_path)
    assert unit.interface.depends["clock"] == frozenset(unit.inputs)  # declared () in the complete FMU
    # so a Gauss-Seidel system orders it after what feeds it, whatever the declaration order
    system = System({"b": str(dst), "a": str(src)}, [Connection("a", "y", "b", "u")], {})
    with Master(system, ".") as m:
        assert m.order == ["a", "b"]


def test_a_diverging_plant_step_names_the_variables_that_drove_it() -> None:
    """Classical MRAC under the reproduction preset diverges at 0.42 s (docs/state-tracking.md); the plant's
    refusal says why, not only when: the thrust input of about 1e9 N that overflowed its step."""
    from cosim import runner

    run = runner.prepare(scenario="state-tracking", law="mrac", stop_time=1.0)
    r = runner.simulate(run, Path("."), engine="inprocess")
    assert r.stop.kind == "refused" and r.stop.component == "plant"
    reason = r.stop_reason
    assert "QuadBiplane: the step from t = 0.42 s failed: math domain error (at t_k: " in reason
    named = reason.split("(at t_k: ")[1].rstrip(")").split(", ")
    for item in named:  # each named value is one the plant held, in its unit, and beyond LARGE
        name, value = item.split(" = ")
        number, unit = value.split(" ")
        assert abs(float(number)) > 1e6 and unit == "N" and name in ("T_upper", "T_lower")


@pytest.mark.parametrize("engine", ["inprocess", "fmu"])
def test_a_diverging_run_stops_with_its_reason_and_no_numpy_warnings(engine: str, fmu_dir: Path) -> None:
    """Classical MRAC at 1 ms diverges at 3.708 s (docs/state-tracking.md): the plant's state goes non-finite and
    the run stops on it, with the time and the column. Before that stop the controller's outputs met inf in a
    matrix product, and numpy used to print "RuntimeWarning: invalid value encountered in matmul" from inside
    the model on the host's stderr; the adapter now keeps numpy's arithmetic warnings of its own package quiet
    (fmus.common.slave.quiet_arithmetic), on both engines, and leaves every other warning alone."""
    import warnings

    from cosim import runner

    run = runner.prepare(scenario="state-tracking", law="mrac", stop_time=4.0, step=0.001)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        r = runner.simulate(run, fmu_dir, engine=engine)
        warnings.warn("invalid value encountered in the host's own code", RuntimeWarning, stacklevel=1)
    assert not r.completed and r.stop_reason == "non-finite value of plant.x at t = 3.708 s"
    messages = [str(w.message) for w in seen]
    assert messages == ["invalid value encountered in the host's own code"], messages
