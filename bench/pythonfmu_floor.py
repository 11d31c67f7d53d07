"""What pythonfmu itself costs per FMI call, and what the project's adapter adds, through ctypes as the master calls.

``python bench/pythonfmu_floor.py [--calls 2000] [--repeats 5] [--json out.json]`` builds, for the port counts of
each FMU of the closed loop (the Real inputs the master writes, the Real outputs it reads), FMUs whose models
do nothing:

- ``pythonfmu``: a plain ``pythonfmu.Fmi2Slave`` with its own ``get_real``/``set_real`` (a Python getter or
  setter per variable) and a ``do_step`` that returns True: pythonfmu's floor as a pythonfmu user meets it;
- ``bare``: the same, with ``get_real`` returning a list kept ready and ``set_real`` doing nothing: the C++
  round trip of pythonfmu 0.7.0 (GIL, a Python list of value references built per call, a method looked up by
  name, the log buffer read after every call) with the least Python behind it;
- ``adapter``: :class:`fmus.common.slave.PortSlave` with the model's ports and empty hooks, behind the status
  shim the project's FMUs ship (fmus/packaging/shim.py): the adapter's own cost.

Each is loaded with fmpy and timed with the C functions called directly (as cosim/component.py does):
fmi2SetReal of the inputs, fmi2DoStep, fmi2GetReal of the outputs (not after a step: the adapter then only
reads). Prints microseconds per call (median of ``--repeats`` batches of ``--calls`` calls).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import shutil
import statistics
import sys
import tempfile
import textwrap
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: Components of the closed loop: (FMU, Real inputs the master writes, Real outputs it reads).
LOOP = (
    ("Reference", (), None),
    ("MRACController", None, None),
    ("ThrustAllocator", None, None),
    ("QuadBiplane", ("T_upper", "T_lower"), None),
)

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


def ports(identifier: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(Real inputs, Real outputs) of one of the project's FMUs, from its port declarations."""
    from fmus.common.ports import INPUT, OUTPUT
    from fmus.packaging import find

    declared = find(identifier).ports()
    inputs = tuple(p.name for p in declared if p.causality == INPUT and p.kind == "Real")
    outputs = tuple(p.name for p in declared if p.causality == OUTPUT and p.kind == "Real")
    return inputs, outputs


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
        shutil.copytree(
            ROOT / "fmus" / "common", src / package / "common", ignore=shutil.ignore_patterns("__pycache__")
        )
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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--calls", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = p.parse_args(argv)
    results: dict[str, dict[str, dict[str, float]]] = {}
    with tempfile.TemporaryDirectory(prefix="pythonfmu_floor_") as tmp:
        work = Path(tmp)
        for identifier, wanted_in, wanted_out in LOOP:
            inputs, outputs = ports(identifier)
            inputs = inputs if wanted_in is None else wanted_in
            outputs = outputs if wanted_out is None else wanted_out
            for kind in ("pythonfmu", "bare", "adapter"):
                path = build(kind, identifier, inputs, outputs, work / kind / identifier)
                results.setdefault(identifier, {})[kind] = time_calls(path, work, args.calls, args.repeats)
    print(
        f"us per call, median of {args.repeats} x {args.calls} calls "
        "(fmi2SetReal of the inputs, fmi2GetReal of the outputs)"
    )
    print(f"{'ports of':<16} {'in':>3} {'out':>3}  {'FMU':<10} {'SetReal':>8} {'DoStep':>8} {'GetReal':>8}")
    for identifier, kinds in results.items():
        for kind, r in kinds.items():
            print(
                f"{identifier:<16} {int(r['n_in']):>3} {int(r['n_out']):>3}  {kind:<10} "
                f"{r['set_real']:>8.2f} {r['do_step']:>8.2f} {r['get_real']:>8.2f}"
            )
    per_step = {
        kind: sum(
            v
            for r in results.values()
            for k, v in r[kind].items()
            if k in ("set_real", "do_step", "get_real") and v == v
        )
        for kind in ("pythonfmu", "bare", "adapter")
    }
    print("one step of the loop (each component: one SetReal of its inputs, one DoStep, one GetReal):")
    for kind, us in per_step.items():
        print(f"  {kind:<10} {us:8.1f} us")
    if args.json:
        args.json.write_text(json.dumps({"per_call_us": results, "per_step_us": per_step}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
