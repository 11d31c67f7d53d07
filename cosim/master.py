"""A fixed-step co-simulation master for FMI 2.0 co-simulation FMUs, on fmpy.

Coupling (DESIGN.md section 1):

- ``gauss-seidel`` (default): at every communication point the outputs are
  made consistent in the order of the declared direct-feedthrough
  dependencies (plant -> controller -> allocator), so the control computed
  from the plant's state at t_k is applied over [t_k, t_k + h]: a sampled-data
  controller with zero-order hold and no delay.
- ``jacobi``: every FMU steps, then all outputs are read and all inputs
  written at once, as libcosim, ecos and fmpy.ssp do; each link through a
  direct-feedthrough FMU then adds one step of delay.

Initialization (option ``initialization``), to match a third-party engine exactly:

- ``propagate`` (default): outputs are made consistent and copied to the inputs
  in Gauss-Seidel order in initialization mode and again after leaving it, so
  the first step starts from consistent inputs. libcosim and ecos reach the
  same values by N Jacobi sweeps in initialization mode (N = number of FMUs).
- ``zero-inputs``: nothing is exchanged during initialization and every
  connected input is 0.0 over the first step, as in fmpy.ssp.simulate_ssp
  (its connectors start at 0.0 and are written before every doStep).

Jacobi sampling (option ``jacobi_sample``): ``after-step`` (default; libcosim,
fmpy.ssp) records the outputs read right after the step, the values that are
exchanged; ``after-exchange`` (ecos) re-reads every output once the new inputs
are written, so a direct-feedthrough FMU's recorded outputs are those of its
new inputs (the exchanged values, and so the trajectory, are the same).

Every FMU is read with one fmi2GetReal and written with one fmi2SetReal per
step. A run that produces a non-finite output, leaves a user limit or has a
step refused stops at that step and keeps the results up to it.
"""

from __future__ import annotations

import shutil
import tempfile
import time as _time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .component import Component, InputBatch
from .errors import FmuError, SystemDescriptionError
from .results import CsvStream, Results
from .stops import StopRules, catch_sigint, restore_sigint, step_count
from .system import Connection, System

COUPLINGS = ("gauss-seidel", "jacobi")
INITIALIZATIONS = ("propagate", "zero-inputs")
JACOBI_SAMPLES = ("after-step", "after-exchange")
#: Start of the stop reason of a run ended by SIGINT.
INTERRUPTED = "interrupted by SIGINT"


def _auto_connections(components: dict[str, Component]) -> list[Connection]:
    """Connect every input to the unique output of the same name in another component."""
    connections = []
    for dst, comp in components.items():
        for name in comp.inputs:
            sources = [s for s, c in components.items() if s != dst and name in {v.name for v in c.outputs}]
            if len(sources) > 1:
                raise SystemDescriptionError(f"input {dst}.{name} matches outputs of {', '.join(sources)}: connect it")
            if sources:
                connections.append(Connection(sources[0], name, dst, name))
    return connections


def _check_connection(c: Connection, components: dict[str, Component]) -> None:
    src, dst = components[c.src], components[c.dst]
    out = src.variable(c.src_port)
    inp = dst.variable(c.dst_port)
    if out.causality != "output":
        raise SystemDescriptionError(f"connection {c}: {c.src}.{c.src_port} is an {out.causality}, not an output")
    if inp.causality != "input":
        raise SystemDescriptionError(f"connection {c}: {c.dst}.{c.dst_port} is an {inp.causality}, not an input")
    if out.type != inp.type:
        raise SystemDescriptionError(f"connection {c}: type mismatch, {out.type} output to {inp.type} input")
    if out.type != "Real":
        raise SystemDescriptionError(f"connection {c}: only Real connections are supported, not {out.type}")


def evaluation_order(components: dict[str, Component], connections: list[Connection]) -> list[str]:
    """Components sorted so that every direct-feedthrough input is computed before it is used."""
    names = list(components)
    after: dict[str, set[str]] = {n: set() for n in names}
    for c in connections:
        if c.dst_port in components[c.dst].feedthrough_inputs:
            after[c.dst].add(c.src)
    order: list[str] = []
    pending = list(names)
    while pending:
        ready = [n for n in pending if after[n] <= set(order)]
        if not ready:
            loop = " -> ".join(pending)
            raise SystemDescriptionError(f"algebraic loop through direct feedthrough among: {loop}")
        order.append(ready[0])
        pending.remove(ready[0])
    return order


class Master:
    """Load a :class:`System`, initialize it and run it with a fixed communication step."""

    def __init__(
        self,
        system: System,
        fmu_dir: Path | str = "dist",
        coupling: str = "gauss-seidel",
        initialization: str = "propagate",
        jacobi_sample: str = "after-step",
    ) -> None:
        if coupling not in COUPLINGS:
            raise SystemDescriptionError(f"coupling {coupling!r} is not one of {', '.join(COUPLINGS)}")
        if initialization not in INITIALIZATIONS:
            raise SystemDescriptionError(
                f"initialization {initialization!r} is not one of {', '.join(INITIALIZATIONS)}"
            )
        if jacobi_sample not in JACOBI_SAMPLES:
            raise SystemDescriptionError(f"jacobi_sample {jacobi_sample!r} is not one of {', '.join(JACOBI_SAMPLES)}")
        self.system = system
        self.coupling = coupling
        self.initialization = initialization
        self.jacobi_sample = jacobi_sample
        self._tmp = Path(tempfile.mkdtemp(prefix="tailsitter_master_"))
        self.components: dict[str, Component] = {}
        try:
            for name, fmu in system.components.items():
                path = Path(fmu) if Path(fmu).is_absolute() else Path(fmu_dir) / fmu
                self.components[name] = Component(name, path, self._tmp)
            conns = _auto_connections(self.components) if system.connections is None else list(system.connections)
            for c in conns:
                _check_connection(c, self.components)
            seen: dict[tuple[str, str], Connection] = {}
            for c in conns:
                key = (c.dst, c.dst_port)
                if key in seen:
                    raise SystemDescriptionError(f"input {c.dst}.{c.dst_port} is connected twice ({seen[key]}, {c})")
                seen[key] = c
            for comp, values in system.parameters.items():
                for var in values:
                    if (comp, var) in seen:
                        raise SystemDescriptionError(
                            f"{comp}.{var} is connected from {seen[(comp, var)]}; it cannot be set"
                        )
                    self.components[comp].variable(var)
            self.connections = conns
            self.order = evaluation_order(self.components, conns)
        except BaseException:
            self.close()
            raise
        self._plan()

    def _plan(self) -> None:
        """Precompute, per component, which recorded output feeds which input buffer slot."""
        position = {n: i for i, n in enumerate(self.order)}
        self.batches: dict[str, InputBatch] = {}
        self.routes: dict[str, list[tuple[np.ndarray, str, np.ndarray, bool]]] = {}
        for name, comp in self.components.items():
            incoming = [c for c in self.connections if c.dst == name]
            batch = InputBatch(comp, [c.dst_port for c in incoming])
            self.batches[name] = batch
            routes = []
            for src in dict.fromkeys(c.src for c in incoming):
                out_names = [v.name for v in self.components[src].outputs]
                sel = [(i, out_names.index(c.src_port)) for i, c in enumerate(incoming) if c.src == src]
                dst_idx = np.array([d for d, _ in sel], dtype=int)
                src_idx = np.array([s for _, s in sel], dtype=int)
                routes.append((dst_idx, src, src_idx, position[src] < position[name]))
            self.routes[name] = routes
        self._late = [n for n in self.order if any(not early for *_, early in self.routes[n])]
        self._early_feedthrough = {
            n: any(
                c.dst_port in self.components[n].feedthrough_inputs and position[c.src] < position[n]
                for c in self.connections
                if c.dst == n
            )
            for n in self.order
        }
        self.columns = [f"{n}.{v.name}" for n in self.order for v in self.components[n].outputs]

    # ----------------------------------------------------------------- transfer
    def _gather(self, name: str, early_only: bool | None) -> None:
        batch = self.batches[name]
        for dst_idx, src, src_idx, early in self.routes[name]:
            if early_only is None or early == early_only:
                batch.values[dst_idx] = self.components[src].out_values[src_idx]

    def _propagate(self) -> None:
        """Make every output consistent at the current time (Gauss-Seidel order).

        Inputs fed by components earlier in the order are written before the
        component's outputs are read; inputs fed by later components (only
        ever inputs without direct feedthrough, such as the plant's thrusts)
        are written once those are fresh. One fmi2SetReal per component.
        """
        for name in self.order:
            self._gather(name, early_only=True)
            if name not in self._late or self._early_feedthrough[name]:
                self.batches[name].write()
            self.components[name].read_outputs()
        for name in self._late:
            self._gather(name, early_only=False)
            self.batches[name].write()

    def _exchange_jacobi(self) -> None:
        for name in self.order:
            self.components[name].read_outputs()
        for name in self.order:
            self._gather(name, early_only=None)
            self.batches[name].write()
        if self.jacobi_sample == "after-exchange":
            for name in self.order:
                self.components[name].read_outputs()

    def _zero_inputs(self) -> None:
        """Write 0.0 to every connected input and read every output (fmpy.ssp's start of a run)."""
        for name in self.order:
            batch = self.batches[name]
            batch.values[:] = 0.0
            batch.write()
        for name in self.order:
            self.components[name].read_outputs()

    # --------------------------------------------------------------------- run
    def initialize(self, start_time: float, stop_time: float) -> None:
        """Instantiate, set parameters, make the inputs consistent and leave initialization mode."""
        for comp in self.components.values():
            comp.instantiate()
        for name, values in self.system.parameters.items():
            for var, value in values.items():
                self.components[name].set_value(var, value)
        for name in self.order:
            comp = self.components[name]
            try:
                comp.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
                comp.fmu.enterInitializationMode()
            except Exception as exc:  # noqa: BLE001
                raise comp.fail("initialization", exc) from None
        propagate = self.initialization == "propagate"
        try:
            if propagate:
                self._propagate()
        except Exception as exc:  # noqa: BLE001
            raise self._failure("initialization", exc) from None
        for name in self.order:
            comp = self.components[name]
            try:
                comp.fmu.exitInitializationMode()
                comp.initialized = True
            except Exception as exc:  # noqa: BLE001
                raise comp.fail("initialization", exc) from None
        try:
            if propagate:
                self._propagate()
            else:
                self._zero_inputs()
        except Exception as exc:  # noqa: BLE001
            raise self._failure("initialization", exc) from None

    def _failure(self, what: str, exc: Exception) -> FmuError:
        if isinstance(exc, FmuError):
            return exc
        for comp in self.components.values():
            if comp.last_error():
                return comp.fail(what, exc)
        return FmuError(f"{what} failed: {exc}")

    def run(
        self,
        stop_time: float,
        step: float,
        start_time: float = 0.0,
        max_abs: dict[str, float] | None = None,
        progress: Callable[[int, int], None] | None = None,
        stream: Path | None = None,
        stop_on_ground: bool = False,
    ) -> Results:
        """Run from ``start_time`` to ``stop_time`` with communication step ``step``.

        ``max_abs`` maps recorded columns to a limit on their absolute value:
        leaving it stops the run (as a non-finite output does), with the reason;
        so does ``stop_on_ground`` once the plant is below z = 0 after take-off.
        ``progress(k, n)`` is called as the run goes. With ``stream``, every
        row is also written to that CSV file as the run goes (flushed in
        chunks), so a killed run leaves the rows before the kill. SIGINT
        (Ctrl-C) ends the run at the current step with the reason
        :data:`INTERRUPTED` and returns the results so far.
        """
        n = step_count(start_time, stop_time, step)
        self.initialize(start_time, stop_time)
        rules = StopRules(self.columns, max_abs, stop_on_ground)
        data = np.empty((n + 1, len(self.columns)))
        times = start_time + step * np.arange(n + 1)
        comps = [self.components[nm] for nm in self.order]
        slices = []
        col = 0
        for c in comps:
            slices.append((c, slice(col, col + len(c.outputs))))
            col += len(c.outputs)

        def record(k: int) -> str | None:
            row = data[k]
            for c, sl in slices:
                row[sl] = c.out_values
            return rules.check(row, times[k])

        units, descriptions = {}, {}
        for c in comps:
            for v in c.outputs:
                units[f"{c.name}.{v.name}"] = v.unit
                descriptions[f"{c.name}.{v.name}"] = v.description
        sink = CsvStream(stream, self.columns, units, descriptions) if stream is not None else None
        reason = record(0)
        last = 0
        wall0 = _time.perf_counter()
        exchange = self._propagate if self.coupling == "gauss-seidel" else self._exchange_jacobi
        k = 0
        streamed = 0  # rows handed to the sink

        def flush_rows() -> int:
            if sink is not None:
                for i in range(streamed, last + 1):
                    sink.append(times[i], data[i])
            return last + 1

        interrupted: list[bool] = []
        previous = catch_sigint(interrupted)
        try:
            streamed = flush_rows()
            while reason is None and k < n:
                if interrupted:
                    raise KeyboardInterrupt
                t = times[k]
                for c in comps:
                    try:
                        c.do_step(t, step)
                    except Exception as exc:  # noqa: BLE001
                        c.mark_failed(exc)
                        reason = f"{c.name} refused the step at t = {t:.6g} s: {c.last_error() or exc}"
                        break
                if reason is not None:
                    break
                try:
                    exchange()
                except FmuError as exc:
                    reason = f"{exc} (at t = {times[k + 1]:.6g} s)"
                    break
                k += 1
                last = k
                reason = record(k)
                streamed = flush_rows()
                if progress is not None:
                    progress(k, n)
        except KeyboardInterrupt:
            reason = f"{INTERRUPTED} at t = {times[last]:.6g} s"
            streamed = flush_rows()
        finally:
            restore_sigint(previous)
            if sink is not None:
                sink.close()
        self.wall_time = _time.perf_counter() - wall0
        completed = reason is None
        cols = {name: data[: last + 1, i].copy() for i, name in enumerate(self.columns)}
        return Results(times[: last + 1].copy(), cols, units, descriptions, completed, reason or "completed")

    def close(self) -> None:
        """Terminate and free every FMU and remove the unpacked files."""
        for comp in self.components.values():
            comp.free()
        shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> Master:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def simulate(
    system: System,
    fmu_dir: Path | str,
    stop_time: float,
    step: float,
    coupling: str = "gauss-seidel",
    initialization: str = "propagate",
    jacobi_sample: str = "after-step",
    **kwargs: object,
) -> Results:
    """Load, run and close a system in one call (options as for :class:`Master`)."""
    with Master(system, fmu_dir, coupling, initialization, jacobi_sample) as master:
        results = master.run(stop_time, step, **kwargs)  # type: ignore[arg-type]
        results.wall_time_s = master.wall_time
        return results
