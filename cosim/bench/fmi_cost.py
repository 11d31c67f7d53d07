"""What pythonfmu itself costs per FMI call at the loop's own port counts, and the master's FMI calls per step.

:func:`loop_ports` reads, from the master's own kernel on the built FMUs, what it exchanges with each FMU at
every step: the connected Real inputs it writes, the Real outputs it reads, and its calls (Gauss-Seidel: one
fmi2Set<Kind> per kind of connected input, none to an FMU without any; one fmi2DoStep; one fmi2Get<Kind> per
kind of output). :func:`build` makes, for those port counts, FMUs whose models do nothing:

- ``pythonfmu``: a plain ``pythonfmu.Fmi2Slave`` with its own ``get_real``/``set_real`` (a Python getter or
  setter per variable) and a ``do_step`` that returns True: pythonfmu's floor as a pythonfmu user meets it;
- ``bare``: the same, with ``get_real`` returning a list kept ready and ``set_real`` doing nothing: the C++
  round trip of pythonfmu 0.7.0 (GIL, a Python list of value references built per call, a method looked up by
  name, the log buffer read after every call) with the least Python behind it;
- ``adapter``: :class:`fmus.common.slave.PortSlave` with the model's ports and empty hooks, behind the status
  shim the project's FMUs ship (fmus/packaging/shim.py): the adapter's own cost.

:func:`time_calls` times them through ctypes as :mod:`cosim.core.fmi` calls them (fmi2SetReal of the inputs,
fmi2DoStep, fmi2GetReal of the outputs); :func:`fmi_floor` sums, per step of the loop, the cost of the calls
the master makes: what any master pays pythonfmu per step, the yardstick of the master's own FMI overhead
(``tailsitter bench``: master-gs minus floor, per step). ``bench/pythonfmu_floor.py`` prints all three kinds.
"""

from __future__ import annotations

import ctypes
import shutil
import statistics
import textwrap
import time
import zipfile
from pathlib import Path

from fmus import common

from ..core.master import Master
from ..core.system import System

#: The FMI calls a step makes to each FMU, besides fmi2DoStep: the kinds it sets, the kinds it gets.
KINDS = ("Real", "Integer", "Boolean", "String")
#: fmus/common, which the ``adapter`` kind ships (as every FMU of the project does).
COMMON = Path(common.__file__).resolve().parent


def loop_ports(system: System, fmu_dir: Path) -> dict[str, dict]:
    """Per component: its FMU's model identifier, the Real inputs the master writes (connected), the Real
    outputs it reads, and its FMI calls per step (one set per kind of connected input, one fmi2DoStep, one
    get per kind of output)."""
    out = {}
    with Master(system, fmu_dir) as master:
        for name, unit in master.components.items():
            sets = sum(1 for k in KINDS if unit.in_vars[k])
            gets = sum(1 for k in KINDS if unit.out_vars[k])
            out[name] = {
                "fmu": unit.model_description.coSimulation.modelIdentifier,
                "inputs": [v.name for v in unit.in_vars["Real"]],
                "outputs": [v.name for v in unit.out_vars["Real"]],
                "calls": sets + 1 + gets,
            }
    return out


PLAIN = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real

INPUTS = {inputs!r}
OUTPUTS = {outputs!r}


class {name}(Fmi2Slave):
    """{kind}: {n_in} Real inputs, {n_out} Real outputs, a step that does nothing."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for n in INPUTS:
            setattr(self, n, 0.0)
            self.register_variable(Real(n, causality=Fmi2Causality.input, start=0.0))
        for n in OUTPUTS:
            setattr(self, n, 0.0)
            self.register_variable(Real(n, causality=Fmi2Causality.output))
        self._ready = [0.0] * len(OUTPUTS)

    def do_step(self, current_time, step_size):
        return True
{bare}'''

BARE = """
    def get_real(self, vrs):
        return self._ready if len(vrs) == len(self._ready) else [0.0] * len(vrs)

    def set_real(self, vrs, values):
        pass
"""

ADAPTER = '''
from {package}.common.ports import real_input, real_output
from {package}.common.slave import PortSlave


class {name}(PortSlave):
    """The project's adapter with {n_in} Real inputs and {n_out} Real outputs, and a model that does nothing."""

    PORTS = tuple(real_input(n, "1", "input") for n in {inputs!r}) + tuple(
        real_output(n, "1", "output") for n in {outputs!r}
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
'''


def build(kind: str, identifier: str, inputs: tuple[str, ...], outputs: tuple[str, ...], work: Path) -> Path:
    """Build one floor FMU (see the module docstring) into ``work``; return its path."""
    from pythonfmu import FmuBuilder

    from fmus.packaging.shim import INNER_SUFFIX, compile_shim

    name = f"Floor{kind.capitalize()}{identifier}"
    src = work / f"src_{name}"
    src.mkdir(parents=True)
    fmt = dict(name=name, kind=kind, inputs=list(inputs), outputs=list(outputs), n_in=len(inputs), n_out=len(outputs))
    files = []
    if kind == "adapter":
        package = f"ts_floor_{name.lower()}"
        shutil.copytree(COMMON, src / package / "common", ignore=shutil.ignore_patterns("__pycache__"))
        (src / package / "__init__.py").write_text("")
        script = ADAPTER.format(package=package, **fmt)
        files = [src / package]
    else:
        script = PLAIN.format(bare=BARE if kind == "bare" else "", **fmt)
    entry = src / f"{name}.py"
    entry.write_text(textwrap.dedent(script))
    raw = Path(FmuBuilder.build_FMU(entry, dest=work / "raw", project_files=files, needsExecutionTool="false"))
    if kind != "adapter":
        return raw
    shim = compile_shim(work / f"{name}_shim.so")  # as fmus/packaging/build.py ships it
    out = work / f"{name}.fmu"
    linux = f"binaries/linux64/{name}.so"
    with zipfile.ZipFile(raw) as a, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as b:
        for item in a.infolist():
            data = a.read(item.filename)
            if item.filename == linux and shim is not None:
                b.writestr(linux.removesuffix(".so") + INNER_SUFFIX, data)
                data = shim.read_bytes()
            b.writestr(item.filename, data)
    return out


def time_calls(path: Path, work: Path, calls: int, repeats: int) -> dict[str, float]:
    """Microseconds per fmi2SetReal (inputs), fmi2DoStep and fmi2GetReal (outputs), medians over ``repeats``."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    real = [v for v in md.modelVariables if v.type == "Real"]
    ins = [v.valueReference for v in real if v.causality == "input"]
    outs = [v.valueReference for v in real if v.causality == "output"]
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path), unzipdir=str(work / f"x_{path.stem}")),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=path.stem,
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    raw, c = fmu._functions, fmu.component
    do_step, get_real, set_real = raw["fmi2DoStep"], raw["fmi2GetReal"], raw["fmi2SetReal"]
    in_vr, out_vr = (ctypes.c_uint * len(ins))(*ins), (ctypes.c_uint * len(outs))(*outs)
    in_buf, out_buf = (ctypes.c_double * len(ins))(*[0.1] * len(ins)), (ctypes.c_double * len(outs))()
    cases = {
        "set_real": lambda: set_real(c, in_vr, len(ins), in_buf),
        "do_step": lambda: do_step(c, 0.0, 0.001, 1),
        "get_real": lambda: get_real(c, out_vr, len(outs), out_buf),
    }
    out: dict[str, float] = {"n_in": len(ins), "n_out": len(outs)}
    for case, call in cases.items():
        if case == "set_real" and not ins or case == "get_real" and not outs:
            out[case] = float("nan")
            continue
        call()
        samples = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(calls):
                call()
            samples.append((time.perf_counter() - t0) / calls * 1e6)
        out[case] = statistics.median(samples)
    fmu.terminate()
    fmu.freeInstance()
    return out


def fmi_floor(
    system: System,
    fmu_dir: Path,
    work: Path,
    kinds: tuple[str, ...] = ("pythonfmu",),
    calls: int = 2000,
    repeats: int = 5,
) -> dict:
    """The cost of one step's FMI calls on FMUs that do nothing, at the loop's port counts (:func:`loop_ports`).

    Returns the ports and calls per component, per kind the microseconds per call of each component, and per
    kind their sum over one step (a component's fmi2SetReal only if it has connected inputs), with the calls
    per step of the whole loop.
    """
    loop = loop_ports(system, fmu_dir)
    per_call: dict[str, dict[str, dict[str, float]]] = {}
    for kind in kinds:
        for name, c in loop.items():
            path = build(kind, c["fmu"], tuple(c["inputs"]), tuple(c["outputs"]), work / kind / name)
            per_call.setdefault(kind, {})[name] = time_calls(path, work / kind, calls, repeats)
    per_step = {
        kind: sum(v for r in rows.values() for k, v in r.items() if k in ("set_real", "do_step", "get_real") and v == v)
        for kind, rows in per_call.items()
    }
    return {
        "components": loop,
        "calls_per_step": sum(c["calls"] for c in loop.values()),
        "per_call_us": per_call,
        "per_step_us": per_step,
    }
