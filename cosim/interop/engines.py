"""Run an SSP archive in third-party engines and return :class:`~cosim.core.results.Results` to compare.

Three engines run the archive of :mod:`cosim.interop.ssp` unchanged:

- ``fmpy``: ``fmpy.ssp.simulate_ssp`` (fixed-step Jacobi). It reads no parameter binding of the
  SSD, so the component ``.ssv`` files are passed as its ``parameter_set`` argument (names prefixed
  with the component), an Enumeration by its item's value (the ``.ssv`` names the item; fmpy sets the
  Integer it travels as). Its ``set_value`` knows no String variable (fmpy 0.3.32 raises "Unsupported
  type: String"); the one String parameter of the project's FMUs, the Reference's ``trajectory_file``
  (every choice is an Enumeration), is set through ``fmi2SetString`` for the duration of the call.
- ``libcosim``: ``libcosimpy.CosimExecution.from_ssp_file`` with the step in integer nanoseconds.
  libcosim only warns when it cannot apply a parameter, so every parameter is read back and
  checked after the run.
- ``ecos``: ``ecospy.EcosSimulation`` with the parameter set applied by name at ``init``; also
  read back and checked. ecos does not report a step an FMU refused (fmi2Error or fmi2Discard from
  fmi2DoStep is ignored: measured), so its run stops only at a non-finite output.

Neither libcosim nor ecos knows an Enumeration variable (FMI 2.0 section 2.2.3) nor reads an
``ssv:Enumeration`` (libcosim aborts the process): both run the archive's copy of
:func:`~cosim.interop.integer_archive.integer_archive`, whose XML declares each Enumeration as the Integer it
travels as and gives its item's value, and read it back as that Integer.

Each engine records outputs at the communication points t_1 .. t_n (not at t_0: fmpy.ssp does not
record it, libcosim initializes inside its first step). Each couples the FMUs by Jacobi and
initializes in its own way; :data:`MASTER_OPTIONS` gives the options of :class:`cosim.core.master.Master`
that reproduce each protocol exactly (see the master's module docstring).
"""

from __future__ import annotations

import io
import math
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
from fmpy import read_model_description

from ..core.errors import TailsitterError
from ..core.results import Results
from .integer_archive import integer_archive
from .ssp import OSP, SSD, SSV

ENGINES = ("fmpy", "libcosim", "ecos")

#: Options of :class:`cosim.core.master.Master` that follow each engine's protocol exactly.
MASTER_OPTIONS: dict[str, dict[str, str]] = {
    "fmpy": {"coupling": "jacobi", "initialization": "zero-inputs", "jacobi_sample": "after-step", "clock": "sum"},
    "libcosim": {
        "coupling": "jacobi",
        "initialization": "propagate",
        "jacobi_sample": "after-step",
        "clock": "nanoseconds",
    },
    "ecos": {"coupling": "jacobi", "initialization": "propagate", "jacobi_sample": "after-exchange", "clock": "sum"},
}

Value = float | str | int | bool


class EngineError(TailsitterError):
    """An engine could not load or run the archive, or did not apply its parameters."""


@dataclass
class SspInfo:
    """What an archive declares: components, their Real outputs, parameters and default experiment."""

    components: dict[str, list[str]]
    units: dict[str, str]
    descriptions: dict[str, str]
    parameters: dict[str, dict[str, tuple[str, str]]] = field(default_factory=dict)
    #: Component -> Enumeration variable -> item name -> value, from the FMU's model description.
    items: dict[str, dict[str, dict[str, int]]] = field(default_factory=dict)
    parameter_set: str | None = None
    start_time: float = 0.0
    stop_time: float | None = None
    step: float | None = None

    @property
    def columns(self) -> list[str]:
        return [f"{c}.{o}" for c, outs in self.components.items() for o in outs]


def read_ssp(path: Path | str) -> SspInfo:
    """Read the SSD, the ``.ssv`` files and the model descriptions of the FMUs inside an archive."""
    ns = {"ssd": SSD, "ssv": SSV, "osp": OSP}
    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
        info = SspInfo({}, {}, {})
        for comp in root.findall("ssd:System/ssd:Elements/ssd:Component", ns):
            name = comp.get("name", "")
            md = read_model_description(io.BytesIO(zf.read(comp.get("source", ""))))
            enums = [v for v in md.modelVariables if v.type == "Enumeration" and v.declaredType is not None]
            info.items[name] = {v.name: {i.name: int(i.value) for i in v.declaredType.items} for v in enums}
            outs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
            info.components[name] = [v.name for v in outs]
            for v in outs:
                unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
                info.units[f"{name}.{v.name}"] = unit
                info.descriptions[f"{name}.{v.name}"] = v.description or ""
            for binding in comp.findall("ssd:ParameterBindings/ssd:ParameterBinding", ns):
                pset = ET.fromstring(zf.read(binding.get("source", "")))
                if info.parameter_set not in (None, pset.get("name")):
                    raise EngineError(f"{path}: parameter sets of different names; ecos applies one name")
                info.parameter_set = pset.get("name")
                values = info.parameters.setdefault(name, {})
                for p in pset.findall("ssv:Parameters/ssv:Parameter", ns):
                    typed = next(iter(p))
                    values[p.get("name", "")] = (typed.tag.split("}")[-1], typed.get("value", ""))
        exp = root.find("ssd:DefaultExperiment", ns)
        if exp is not None:
            info.start_time = float(exp.get("startTime", "0"))
            info.stop_time = float(exp.get("stopTime")) if exp.get("stopTime") else None
            fixed = exp.find(".//osp:FixedStepAlgorithm", ns)
            info.step = float(fixed.get("baseStepSize")) if fixed is not None else None
    return info


def _typed(kind: str, text: str, items: dict[str, int] | None = None, where: str = "the parameter") -> Value:
    """A ``.ssv`` value as its FMI value; an Enumeration's item name as the item's value (``items``)."""
    if kind == "Real":
        return float(text)
    if kind == "Integer":
        return int(text)
    if kind == "Enumeration":
        if items and text in items:
            return items[text]
        raise EngineError(f"{where} = {text!r} is not an item of its Enumeration ({', '.join(items or {})})")
    if kind == "Boolean":
        return text.strip().lower() in ("1", "true")
    return text


def _same(kind: str, expected: str, actual: Value, items: dict[str, int] | None = None) -> bool:
    want = _typed(kind, expected, items)
    if kind == "Real":
        return float(actual) == want  # type: ignore[arg-type]
    return actual == want


#: How libcosim and ecos read a parameter of each ``.ssv`` type back: an Enumeration as its Integer.
_AS_INTEGER = {"Enumeration": "Integer"}


class _Recorder:
    """Rows t_1 .. t_n, stopping at a non-finite value."""

    def __init__(self, info: SspInfo, start: float, step: float, n: int) -> None:
        self.info, self.start, self.step, self.n = info, start, step, n
        self.rows: list[np.ndarray] = []
        self.reason: str | None = None

    def add(self, row: list[float]) -> bool:
        values = np.asarray(row, dtype=float)
        self.rows.append(values)
        if not np.all(np.isfinite(values)):
            bad = self.info.columns[int(np.flatnonzero(~np.isfinite(values))[0])]
            self.reason = f"non-finite value of {bad} at t = {self.start + len(self.rows) * self.step:.6g} s"
            return False
        return True

    def results(self, engine: str) -> Results:
        k = len(self.rows)
        data = np.vstack(self.rows) if self.rows else np.empty((0, len(self.info.columns)))
        time = self.start + self.step * np.arange(1, k + 1)
        cols = {c: data[:, i].copy() for i, c in enumerate(self.info.columns)}
        completed = self.reason is None and k == self.n
        reason = "completed" if completed else (self.reason or f"stopped after {k} of {self.n} steps")
        return Results(time, cols, dict(self.info.units), dict(self.info.descriptions), completed, reason)


def _steps(info: SspInfo, stop_time: float | None, step: float | None) -> tuple[float, float, int]:
    stop = info.stop_time if stop_time is None else stop_time
    h = info.step if step is None else step
    if stop is None or h is None or not h > 0:
        raise EngineError("give a stop time and a step (the archive's DefaultExperiment has none)")
    n = int(round((stop - info.start_time) / h))
    if n < 1 or abs(info.start_time + n * h - stop) > 1e-9 * max(1.0, abs(stop)):
        raise EngineError(f"stop time {stop} is not a whole number of steps of {h} after {info.start_time}")
    return stop, h, n


@contextmanager
def _fmpy_strings() -> Iterator[None]:
    """Let fmpy.ssp set String variables (its set_value raises for them in fmpy 0.3.32): the Reference's
    ``trajectory_file``, the one String parameter of the project's FMUs."""
    from fmpy.ssp import simulation

    original = simulation.set_value

    def set_value(component, name, value):  # noqa: ANN001, ANN202 - fmpy's signature
        variable = component.variables[name]
        if variable.type == "String":
            component.fmu.setString([variable.valueReference], [str(value)])
        else:
            original(component, name, value)

    simulation.set_value = set_value
    try:
        yield
    finally:
        simulation.set_value = original


def run_fmpy(path: Path | str, stop_time: float | None = None, step: float | None = None) -> Results:
    """Run the archive in fmpy.ssp.simulate_ssp."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    info = read_ssp(path)
    stop, h, n = _steps(info, stop_time, step)
    pset = ParameterSet(name=info.parameter_set or "parameters")
    for comp, values in info.parameters.items():
        for name, (kind, text) in values.items():
            p = Parameter(name=f"{comp}.{name}")
            items = info.items[comp].get(name)
            value = _typed(kind, text, items, f"{comp}.{name}") if kind == "Enumeration" else text
            p.type, p.value = kind, str(value)  # fmpy.ssp sets an Enumeration by int(value)
            pset.parameters.append(p)
    rec = _Recorder(info, info.start_time, h, n)
    try:
        with _fmpy_strings():
            # fmpy.ssp steps while time < stop; stop half a step early so that float accumulation adds no step
            rows = simulate_ssp(str(path), info.start_time, stop - h / 2, h, parameter_set=pset)
    except Exception as exc:  # noqa: BLE001 - fmpy raises FMICallException and others
        rec.reason = f"the run failed: {exc}"
        return rec.results("fmpy")
    for row in rows[:n]:
        if not rec.add([float(row[c]) for c in info.columns]):
            break
    return rec.results("fmpy")


def run_libcosim(path: Path | str, stop_time: float | None = None, step: float | None = None) -> Results:
    """Run the archive in libcosim (libcosimpy), with the step as integer nanoseconds."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    info = read_ssp(path)
    stop, h, n = _steps(info, stop_time, step)
    log_output_level(CosimLogLevel.ERROR)
    with integer_archive(path) as archive:
        try:
            execution = CosimExecution.from_ssp_file(str(archive.resolve()), step_size=int(round(h * 1e9)))
        except AssertionError as exc:
            raise EngineError(f"libcosim cannot load {path}: {exc}") from None
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        index = {s.name.decode(): s.index for s in execution.slave_infos()}
        refs = {c: {v.name.decode(): v.reference for v in execution.slave_variables(index[c])} for c in info.components}
        out_refs = {c: [refs[c][o] for o in outs] for c, outs in info.components.items()}
        rec = _Recorder(info, info.start_time, h, n)
        for _ in range(n):
            if not execution.step():
                rec.reason = f"a step failed at t = {info.start_time + len(rec.rows) * h:.6g} s (see libcosim's log)"
                break
            row = [v for c in info.components for v in observer.last_real_values(index[c], out_refs[c])]
            if not rec.add(row):
                break
        readers = {
            "Real": lambda i, r: observer.last_real_values(i, [r])[0],
            "Integer": lambda i, r: observer.last_integer_values(i, [r])[0],
            "Boolean": lambda i, r: observer.last_boolean_values(i, [r])[0],
            "String": lambda i, r: observer.last_string_values(i, [r])[0].decode(),
        }
        for comp, values in info.parameters.items():
            for name, (kind, text) in values.items():
                actual = readers[_AS_INTEGER.get(kind, kind)](index[comp], refs[comp][name])
                if not _same(kind, text, actual, info.items[comp].get(name)):
                    raise EngineError(f"libcosim did not apply {comp}.{name} = {text} (it has {actual!r})")
    return rec.results("libcosim")


def run_ecos(path: Path | str, stop_time: float | None = None, step: float | None = None) -> Results:
    """Run the archive in ecos (ecospy), applying its parameter set by name."""
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.lib import EcosLib

    info = read_ssp(path)
    stop, h, n = _steps(info, stop_time, step)
    EcosLib.set_log_level("warn")
    rec = _Recorder(info, info.start_time, h, n)
    with integer_archive(path) as archive:
        try:
            sim = EcosSimulation(step_size=h, ssp_path=str(archive.resolve()))
        except Exception as exc:  # noqa: BLE001 - ecospy raises Exception with ecos's message
            raise EngineError(f"ecos cannot load {path}: {exc}") from None
        try:
            if not sim.init(info.start_time, info.parameter_set):
                raise EngineError("ecos failed to initialize the simulation")
            getters = {
                "Real": sim.get_real,
                "Integer": sim.get_integer,
                "Boolean": sim.get_bool,
                "String": sim.get_string,
            }
            for comp, values in info.parameters.items():
                for name, (kind, text) in values.items():
                    actual = getters[_AS_INTEGER.get(kind, kind)](f"{comp}::{name}")
                    if not _same(kind, text, actual, info.items[comp].get(name)):
                        raise EngineError(f"ecos did not apply {comp}.{name} = {text} (it has {actual!r})")
            ids = [f"{c}::{o}" for c, outs in info.components.items() for o in outs]
            for _ in range(n):
                sim.step()
                if not rec.add([sim.get_real(i) for i in ids]):
                    break
            sim.terminate()
        finally:
            sim.free()
    return rec.results("ecos")


RUNNERS = {"fmpy": run_fmpy, "libcosim": run_libcosim, "ecos": run_ecos}


def run(engine: str, path: Path | str, stop_time: float | None = None, step: float | None = None) -> Results:
    """Run an SSP archive in one of :data:`ENGINES`."""
    if engine not in RUNNERS:
        raise EngineError(f"engine {engine!r} is not one of {', '.join(ENGINES)}")
    return RUNNERS[engine](path, stop_time, step)


def max_relative_differences(a: Results, b: Results, floor: float = 1e-9) -> dict[str, float]:
    """Per common column: max |a - b| over the common times, divided by the column's peak |value|.

    The peak is floored at ``floor`` (in the column's unit), so that a column that stays near zero
    is compared absolutely. Times are matched to 1e-9 s.
    """
    ta, tb = np.round(a.time, 9), np.round(b.time, 9)
    common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    out: dict[str, float] = {}
    for name in a.columns:
        if name not in b.columns or common.size == 0:
            continue
        x, y = a[name][ia], b[name][ib]
        scale = max(float(np.max(np.abs(x))), float(np.max(np.abs(y))), floor)
        diff = float(np.max(np.abs(x - y)))
        out[name] = diff / scale if math.isfinite(diff) else math.inf
    return out
