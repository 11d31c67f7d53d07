"""The kernel's own cost per step (issue #26): the kernel driving no-op units, against a bare loop of the same copies.

``python bench/kernel_glue.py [--steps 20000] [--rounds 7] [--before REV] [--clock cpu|wall]`` builds the V.A
loop's four units (reference, plant, controller, allocator) with their real ports (``fmus/*/ports.py``) and the
closed loop's connections (:func:`cosim.loop.systems.closed_loop`), every model call a no-op, and times per step,
in interleaved rounds (the order rotated each round), medians over the rounds:

- ``bare``: a hand-written loop of the same calls and copies: the four steps, the Gauss-Seidel exchange as
  fancy-index copies between the buffers (as :func:`cosim.bench.floor.run_bare`), every output into a
  preallocated table and its finiteness checked;
- ``kernel``: this tree's :class:`cosim.core.kernel.Kernel` on the same units (``Kernel.wall_time``: its loop);
- ``before`` (with ``--before REV``): the kernel of commit REV, its ``cosim/core`` extracted with ``git archive``
  into a temporary package, on its own copies of the units.

Prints microseconds per step and each kernel's ratio to the bare loop; the glue is the difference. ``--clock cpu``
(default) times with this process's CPU time (the kernels' own clock, ``time.perf_counter``, is made
``time.process_time``), so that other processes on a shared machine weigh less; ``wall``: wall time.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.loop.systems import closed_loop  # noqa: E402
from fmus.allocator.ports import PORTS as ALLOCATOR  # noqa: E402
from fmus.common.ports import INPUT, OUTPUT, Port, output_dependencies  # noqa: E402
from fmus.controller.ports import PORTS as CONTROLLER  # noqa: E402
from fmus.plant.ports import PORTS as PLANT  # noqa: E402
from fmus.reference.ports import PORTS as REFERENCE  # noqa: E402

#: The V.A loop's units, in the Gauss-Seidel evaluation order, with their ports.
UNITS: dict[str, tuple[Port, ...]] = {
    "reference": REFERENCE,
    "plant": PLANT,
    "controller": CONTROLLER,
    "allocator": ALLOCATOR,
}
#: The step [s]: only the number of steps matters.
STEP = 0.001


def core_modules(package: str) -> dict[str, ModuleType]:
    """The kernel, stepper, variables and system modules of a ``cosim/core`` package imported as ``package``."""
    return {m: importlib.import_module(f"{package}.{m}") for m in ("kernel", "stepper", "variables", "system")}


def noop_units(core: dict[str, ModuleType]) -> dict[str, object]:
    """The four units with the real ports, on ``core``'s Stepper; every call does nothing."""
    variables, stepper = core["variables"], core["stepper"]

    class Noop(stepper.Stepper):  # type: ignore[name-defined,misc]
        def __init__(self, name: str, ports: tuple[Port, ...]) -> None:
            vs = {}
            for vr, p in enumerate(q for q in ports if q.causality in (INPUT, OUTPUT)):
                vs[p.name] = variables.Variable(p.name, vr, p.fmi_type, p.causality)
            depends = {o: frozenset(i) for o, i in output_dependencies(ports).items()}
            self._declare(variables.Interface(name, vs, depends))

        def instantiate(self) -> None:
            pass

        def set_value(self, var: object, value: object) -> None:
            pass

        def setup_experiment(self, start_time: float, stop_time: float) -> None:
            pass

        def enter_initialization(self) -> None:
            pass

        def exit_initialization(self) -> None:
            pass

        def read_outputs(self) -> None:
            pass

        def write_inputs(self) -> None:
            pass

        def do_step(self, t: float, h: float) -> bool:
            return True

        def close(self) -> None:
            pass

    return {name: Noop(name, ports) for name, ports in UNITS.items()}


def make_kernel(core: dict[str, ModuleType]) -> object:
    """``core``'s Kernel on the no-op units, wired as the closed loop."""
    connection = core["system"].Connection
    links = [connection(c.src, c.src_port, c.dst, c.dst_port) for c in closed_loop().connections or ()]
    return core["kernel"].Kernel(noop_units(core), links)


def time_kernel(kernel: object, steps: int) -> float:
    """Seconds per step of the kernel's loop (its own clock, initialization and results excluded)."""
    results = kernel.run(steps * STEP, STEP)  # type: ignore[attr-defined]
    assert results.completed and len(results.time) == steps + 1
    return kernel.wall_time / steps  # type: ignore[attr-defined]


def time_bare(kernel: object, steps: int) -> float:
    """Seconds per step of a hand-written loop making the kernel's calls and copies on its units."""
    kernel.initialize(0.0, steps * STEP)  # type: ignore[attr-defined]
    u = kernel.units  # type: ignore[attr-defined]
    seq = [u[n] for n in kernel.order]  # type: ignore[attr-defined]
    ref, plant, ctrl, alloc = (u[n] for n in UNITS)

    def route(dst: str, src: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        r = next(r for r in kernel.routes[dst] if r.src == src)  # type: ignore[attr-defined]
        return u[dst].inp["Real"], r.dst_idx, u[src].out["Real"], r.src_idx

    early = [route("controller", "reference"), route("controller", "plant")]
    early2 = [route("allocator", "controller"), route("allocator", "plant")]
    late = route("plant", "allocator")
    widths = np.cumsum([0, *(len(s.out["Real"]) for s in seq)])
    slices = [(s.out["Real"], lo, hi) for s, lo, hi in zip(seq, widths[:-1], widths[1:], strict=True)]
    data = np.empty((steps + 1, widths[-1]))
    times = np.arange(steps + 1) * STEP

    def exchange(k: int) -> None:
        ref.read_outputs()
        plant.read_outputs()
        for d, di, s, si in early:
            d[di] = s[si]
        ctrl.write_inputs()
        ctrl.read_outputs()
        for d, di, s, si in early2:
            d[di] = s[si]
        alloc.write_inputs()
        alloc.read_outputs()
        d, di, s, si = late
        d[di] = s[si]
        plant.write_inputs()
        row = data[k]
        for out, lo, hi in slices:
            row[lo:hi] = out
        if not np.isfinite(row).all():
            raise FloatingPointError(k)

    exchange(0)
    wall0 = time.perf_counter()
    for k in range(steps):
        t = times[k]
        for unit in seq:
            if not unit.do_step(t, STEP):
                raise RuntimeError
        exchange(k + 1)
    wall = time.perf_counter() - wall0
    kernel.close_units()  # type: ignore[attr-defined]
    return wall / steps


def before_package(rev: str, folder: Path) -> str:
    """Extract ``cosim/core`` of ``rev`` into ``folder``/kernel_before (importable by that name)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "cosim/core"], check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    (folder / "cosim" / "core").rename(folder / "kernel_before")
    sys.path.insert(0, str(folder))
    return "kernel_before"


def main(argv: list[str] | None = None) -> None:
    """Time the kernels and the bare loop; print microseconds per step and the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--before", metavar="REV", help="also time the kernel of this commit")
    parser.add_argument("--clock", choices=("cpu", "wall"), default="cpu")
    args = parser.parse_args(argv)
    if args.clock == "cpu":
        time.perf_counter = time.process_time  # the kernels read it at each run: their loop in CPU time too
    with tempfile.TemporaryDirectory() as tmp:
        cores = {"kernel": core_modules("cosim.core")}
        if args.before:
            cores["before"] = core_modules(before_package(args.before, Path(tmp)))
        kernels = {name: make_kernel(core) for name, core in cores.items()}
        bare_kernel = make_kernel(cores["kernel"])
        cases = {"bare": lambda: time_bare(bare_kernel, args.steps)}
        cases.update({name: (lambda k=k: time_kernel(k, args.steps)) for name, k in kernels.items()})
        times: dict[str, list[float]] = {name: [] for name in cases}
        names = list(cases)
        for r in range(args.rounds):
            for name in names[r % len(names) :] + names[: r % len(names)]:
                times[name].append(cases[name]())
        for k in kernels.values():
            k.close()  # type: ignore[attr-defined]
    med = {name: statistics.median(ts) * 1e6 for name, ts in times.items()}
    ports = ", ".join(
        f"{n} {sum(p.causality == INPUT for p in ps)} in / {sum(p.causality == OUTPUT for p in ps)} out"
        for n, ps in UNITS.items()
    )
    print(f"no-op units ({ports}); {args.steps} steps, {args.rounds} interleaved rounds, medians")
    for name, us in med.items():
        ratio = "" if name == "bare" else f"  ratio to bare {us / med['bare']:.2f}, glue {us - med['bare']:.2f} us"
        print(f"  {name:>7}: {us:7.2f} us/step{ratio}")
    if "before" in med:
        print(f"  kernel / before: {med['kernel'] / med['before']:.3f}")


if __name__ == "__main__":
    main()
