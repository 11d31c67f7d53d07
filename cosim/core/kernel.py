"""The co-simulation kernel: one fixed-step master for any :class:`~cosim.core.stepper.Stepper`.

The kernel owns the time grid, the exchange plan, initialization, the stop rules, failure handling,
recording and CSV streaming, and Ctrl-C. The units it drives are FMI 2.0 FMUs
(:class:`~cosim.core.fmi.FmiStepper`), the project's Python models in process
(:mod:`cosim.loop.inprocess`) or the benchmark's bare models (:mod:`cosim.bench.floor`): all three get
the same protocol, the same stop causes and the same results.

Coupling (docs/design.md section 1):

- ``gauss-seidel`` (default): at every communication point the outputs are made consistent in the order
  of the declared direct-feedthrough dependencies, so a controller's output computed from the plant's
  state at t_k is applied over [t_k, t_k + h]: sampled data with zero-order hold and no delay.
- ``jacobi``: every unit steps, then all outputs are read and all inputs written at once, as libcosim,
  ecos and fmpy.ssp do; each link through a direct-feedthrough unit adds one step of delay.

Initialization (``initialization``): ``propagate`` (default) makes the outputs consistent in
Gauss-Seidel order in initialization mode and again after leaving it (the fixed point libcosim and ecos
reach by N Jacobi sweeps); ``zero-inputs`` writes 0 to every connected input, as fmpy.ssp does.
Jacobi sampling (``jacobi_sample``): ``after-step`` (default; libcosim, fmpy.ssp) records the outputs
read right after the step; ``after-exchange`` (ecos) re-reads them once the new inputs are written.

Recording (``recording``, :mod:`~cosim.core.selection`): every output at every communication point by
default; a :class:`~cosim.core.selection.Recording` thins the table (the columns matching its patterns, the rows
of its output interval and the last row) while the units keep their step and the stop rules check every
output at every point.

A run stops at the first communication point where a rule of :class:`~cosim.core.stops.StopRules`
fires (the kernel names no model: a ground rule, :class:`~cosim.core.stops.Ground`, is handed in by the layer
that knows it), a unit refuses a call (nothing but what its state allows is called on it afterwards), a unit
asks to end (fmi2Terminated: a normal end, its last row at the unit's own last time), the CSV stream
cannot be written, or SIGINT arrives; the results up to there are kept and :attr:`Results.stop` says why.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from .errors import FmuError, SystemDescriptionError
from .exchange import Exchange, run_calls
from .grid import TimeGrid, check_cells
from .plan import auto_connections, check_connections, evaluation_order, routes_into
from .recording import Recorder, after_write_failure
from .results import Results
from .selection import Recording, Selection, select
from .stepper import CallFailed, Stepper, last_successful_time
from .stops import COMPLETED, Ground, StopCause, StopRules, catch_sigint, restore_sigint
from .system import Connection, System

COUPLINGS = ("gauss-seidel", "jacobi")
INITIALIZATIONS = ("propagate", "zero-inputs")
JACOBI_SAMPLES = ("after-step", "after-exchange")
#: Start of the stop reason of a run ended by SIGINT.
INTERRUPTED = "interrupted by SIGINT"
_ZERO = {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise SystemDescriptionError(f"{name} {value!r} is not one of {', '.join(allowed)}")


class Kernel:
    """Connect units, initialize them and run them with a fixed communication step.

    Args:
        units: Name -> unit, in the system's declaration order.
        connections: The connections, or None to connect inputs to outputs of the same name.
        parameters: Component -> variable -> value, set before initialization (converted to each
            variable's type; an Enumeration takes an item's name).
        coupling, initialization, jacobi_sample: See the module docstring.
        ground: The rule ``run(stop_on_ground=True)`` applies; None: that of :attr:`system`, if any.

    Attributes:
        system: The :class:`~cosim.core.system.System` the kernel runs, when a subclass is built from one
            (:class:`~cosim.core.master.Master`, :class:`~cosim.loop.inprocess.InProcessMaster`); else None.
    """

    system: System | None = None

    def __init__(
        self,
        units: Mapping[str, Stepper],
        connections: Sequence[Connection] | None = None,
        parameters: Mapping[str, Mapping[str, object]] | None = None,
        coupling: str = "gauss-seidel",
        initialization: str = "propagate",
        jacobi_sample: str = "after-step",
        ground: Ground | None = None,
    ) -> None:
        _choice("coupling", coupling, COUPLINGS)
        _choice("initialization", initialization, INITIALIZATIONS)
        _choice("jacobi_sample", jacobi_sample, JACOBI_SAMPLES)
        self.units: dict[str, Stepper] = dict(units)
        self.coupling, self.initialization, self.jacobi_sample = coupling, initialization, jacobi_sample
        interfaces = {n: u.interface for n, u in self.units.items()}
        conns = auto_connections(interfaces) if connections is None else list(connections)
        params = {c: dict(v) for c, v in (parameters or {}).items()}
        check_connections(conns, interfaces, params)
        self.parameters = {
            comp: [(self.units[comp].variable(var), value) for var, value in values.items()]
            for comp, values in params.items()
        }
        for comp, values in self.parameters.items():  # convert now: a bad value fails before any FMU runs
            self.parameters[comp] = [(v, v.convert(value, comp)) for v, value in values]
        self.connections = conns
        try:
            self.order = evaluation_order(interfaces, conns)
        except SystemDescriptionError:
            if coupling != "jacobi":
                raise
            self.order = list(self.units)  # Jacobi needs no order: exchanges happen after all steps
        self.ground = ground
        self._plan()
        self._exchange: Exchange | None = None
        self.wall_time = 0.0
        self._live = False

    def _plan(self) -> None:
        units, order = self.units, self.order
        position = {n: i for i, n in enumerate(order)}
        self.routes = {n: routes_into(n, units, self.connections, order) for n in order}
        self._late = [n for n in order if any(not r.early for r in self.routes[n])]
        early_feedthrough = {
            n: any(
                c.dst_port in units[n].feedthrough_inputs and position[c.src] < position[n]
                for c in self.connections
                if c.dst == n
            )
            for n in order
        }
        self._write_early = {n: n not in self._late or early_feedthrough[n] for n in order}
        self._seq = [units[n] for n in order]
        # Recorded columns: every output of every unit, in evaluation order, then declaration order.
        self.columns = [f"{n}.{v.name}" for n in order for v in units[n].outputs]
        self.real_columns = [f"{n}.{v.name}" for n in order for v in units[n].out_vars["Real"]]
        self.types = {f"{n}.{v.name}": v.type for n in order for v in units[n].outputs if v.type != "Real"}

    # ----------------------------------------------------------------- transfer
    def _compile_exchange(self) -> Exchange:
        """The exchange as lists of calls on the units' buffers and methods as they are now (:mod:`.exchange`)."""
        after = self.jacobi_sample == "after-exchange"
        return Exchange(self.units, self.order, self.routes, self._write_early, self._late, after)

    def _propagate(self) -> None:
        """Make every output consistent at the current time (Gauss-Seidel order).

        Inputs fed by units earlier in the order are written before the unit's outputs are read;
        inputs fed by later units (only ever inputs without direct feedthrough, such as the plant's
        thrusts) are written once those are fresh. One fmi2Set<Kind> per unit and kind.
        """
        run_calls(self._exchange.gauss_seidel)  # type: ignore[union-attr]

    def _zero_inputs(self) -> None:
        """Write 0 to every connected input and read every output (fmpy.ssp's start of a run)."""
        for unit in self._seq:
            for kind, buf in unit.inp.items():
                buf[:] = [_ZERO[kind]] * len(buf) if kind != "Real" else 0.0
            unit.write_inputs()
        for unit in self._seq:
            unit.read_outputs()

    # ----------------------------------------------------------- initialization
    def _failure(self, what: str, exc: Exception) -> FmuError:
        """An FmuError naming the unit that failed and its own message."""
        if isinstance(exc, FmuError):
            return exc
        if isinstance(exc, CallFailed):
            unit = self.units[exc.component]
            detail = f": {exc.message}" if exc.message else f" ({exc.call} returned status {exc.status})"
            return FmuError(f"{unit.describe()} {what} failed{detail}")
        return FmuError(f"{what} failed: {exc}")

    def initialize(self, start_time: float, stop_time: float) -> None:
        """Instantiate, set parameters, make the inputs consistent and leave initialization mode.

        The exchange is compiled once every unit is in initialization mode: from there on a unit's buffers
        (``inp``, ``out``) and its exchange methods are those it keeps to the end of the run.
        """
        self.close_units()
        self._live = True
        for unit in self.units.values():
            unit.instantiate()
        for comp, values in self.parameters.items():
            for var, value in values:
                self.units[comp].set_value(var, value)
        try:
            for unit in self._seq:
                unit.setup_experiment(start_time, stop_time)
                unit.enter_initialization()
            self._exchange = self._compile_exchange()
            if self.initialization == "propagate":
                self._propagate()
            for unit in self._seq:
                unit.exit_initialization()
            if self.initialization == "propagate":
                self._propagate()
            else:
                self._zero_inputs()
        except (CallFailed, FmuError) as exc:
            raise self._failure("initialization", exc) from None

    # --------------------------------------------------------------------- run
    def run(
        self,
        stop_time: float,
        step: float,
        start_time: float = 0.0,
        max_abs: dict[str, float] | None = None,
        progress: Callable[[int, int], None] | None = None,
        stream: Path | None = None,
        stop_on_ground: bool | Ground | None = False,
        clock: str = "float",
        recording: Recording | None = None,
    ) -> Results:
        """Run from ``start_time`` to ``stop_time`` with communication step ``step``.

        ``max_abs`` maps recorded Real columns to a limit on their absolute value; ``stop_on_ground`` stops the run
        by a :class:`~cosim.core.stops.Ground` rule (``True``: the kernel's, :meth:`stop_rules`).
        ``progress(k, n)`` is called as the run goes. With ``stream``, every row is also written to that
        CSV file as the run goes (flushed in chunks), so a killed run leaves the rows before the kill; a write
        that fails ends the run with the cause ``write-failed`` naming the file, every step in its Results
        (:mod:`~cosim.core.recording`). ``clock`` is the time grid's arithmetic (:data:`~cosim.core.grid.CLOCKS`;
        ``nanoseconds``: libcosim's). ``recording`` chooses the recorded columns and rows (None: every output at
        every point; :meth:`selection`). SIGINT (Ctrl-C), from initialization on, ends the run at the current step
        with the reason :data:`INTERRUPTED`. Calling :meth:`run` again starts from fresh instances.
        """
        grid = TimeGrid(start_time, stop_time, step, clock)
        rules = self.stop_rules(max_abs, stop_on_ground)
        chosen = self.selection(recording, grid)  # a bad pattern or interval fails before any unit runs
        interrupted: list[bool] = []
        previous = catch_sigint(interrupted)  # from here: a Ctrl-C in initialization ends the run at t_0
        try:
            self.initialize(start_time, stop_time)
            rec = Recorder(self._seq, self.columns, self.real_columns, self.types, grid.times, rules, stream, chosen)
            return self._steps_of(grid, rec, interrupted, progress)
        finally:
            restore_sigint(previous)

    def stop_rules(
        self, max_abs: dict[str, float] | None = None, stop_on_ground: bool | Ground | None = False
    ) -> StopRules:
        """The stop rules of a run (:class:`~cosim.core.stops.StopRules`), checked against the recorded columns.

        ``stop_on_ground``: a :class:`~cosim.core.stops.Ground` rule, ``True`` for the kernel's own (``ground``, else
        its system's: a one-line error if it has none), False or None for none.
        """
        ground: Ground | None
        if stop_on_ground is True:
            ground = self.ground if self.ground is not None else (self.system.ground if self.system else None)
            if ground is None:
                raise SystemDescriptionError("--stop-on-ground: this system gives no ground rule (which altitude)")
        else:
            ground = stop_on_ground or None
        return StopRules(self.real_columns, max_abs, ground, components=list(self.units))

    def selection(self, recording: Recording | None, grid: TimeGrid) -> Selection:
        """The columns and rows ``recording`` asks of these units on ``grid``, within the kernel's memory bound.

        A one-line error for a pattern that matches no output, an interval that is not a multiple of the step, or
        a table of more than :data:`~cosim.core.grid.MAX_CELLS` values (rows x columns recorded).
        """
        chosen = select(recording, self.columns, self.real_columns, grid.h)
        r = recording or Recording()
        fewer = f"{r.interval_name}, {r.patterns_name}"
        check_cells(grid, chosen.rows(grid.n), len(chosen.columns), len(chosen.every_step), fewer)
        return chosen

    def _steps_of(
        self, grid: TimeGrid, rec: Recorder, interrupted: list[bool], progress: Callable[[int, int], None] | None
    ) -> Results:
        """Step the initialized units over the grid, recording every row; the Results, whatever ends the run."""
        wall0 = _time.perf_counter()
        cause: StopCause | None = None
        try:
            cause = self._first_row(rec)
            if cause is None:
                cause = self._loop(grid, rec, interrupted, progress)
        except CallFailed as exc:
            k = max(rec.last, 0)  # the last point recorded: the step from there failed
            cause = self._stop_cause(exc, grid.times[k], grid.times[min(k + 1, grid.n)])
        except Exception as exc:  # noqa: BLE001 - a unit broke its contract (only CallFailed may escape it)
            t = grid.times[max(rec.last, 0)]
            msg = f"the step from t = {t:.6g} s failed: {type(exc).__name__}: {exc}"
            cause = StopCause("call-failed", msg, float(t), detail=f"{type(exc).__name__}: {exc}")
        except KeyboardInterrupt:
            t_last = grid.times[max(rec.last, 0)]
            cause = StopCause("interrupted", f"{INTERRUPTED} at t = {t_last:.6g} s", float(t_last))
        finally:
            failure = rec.close()  # the stream is closed whatever ended the run
        self.wall_time = _time.perf_counter() - wall0
        return rec.results(after_write_failure(failure, cause) or COMPLETED, self.wall_time)

    @staticmethod
    def _first_row(rec: Recorder) -> StopCause | None:
        """Record the consistent outputs at t_0: the rule they break, or a failed write."""
        cause = rec.record(0)
        return after_write_failure(rec.flush(), cause)

    def _loop(
        self, grid: TimeGrid, rec: Recorder, interrupted: list[bool], progress: Callable[[int, int], None] | None
    ) -> StopCause | None:
        """The steps from t_0 to the end of the grid: why they stopped, or None at the stop time.

        Per step: the units step, the exchange's calls run (:mod:`.exchange`), the row is recorded and checked,
        the stream is handed its rows if there is one. Everything that can be is decided before the first step.
        """
        n, times, plain, h_plain, step_of = grid.n, grid.times, grid.plain, grid.h, grid.step
        stepping = [(unit, unit.do_step) for unit in self._seq]
        exchange = self._exchange.gauss_seidel if self.coupling == "gauss-seidel" else self._exchange.jacobi  # type: ignore[union-attr]
        record, flush = rec.record, (rec.flush if rec.sink is not None else None)
        k = 0
        while k < n:
            if interrupted:
                raise KeyboardInterrupt
            t = times[k]
            h = h_plain if k < plain else step_of(k)
            for unit, do_step in stepping:
                if not do_step(t, h):
                    return self._terminated(unit, rec, k, t, h)
            for call in exchange:
                call()
            k += 1
            cause = record(k)
            if flush is not None:
                cause = after_write_failure(flush(), cause)
            if progress is not None:
                progress(k, n)
            if cause is not None:
                return cause
        return None

    def _terminated(self, unit: Stepper, rec: Recorder, k: int, t: float, h: float) -> StopCause:
        """The end of a run that ``unit`` ends itself in the step from ``t`` (fmi2Discard, then fmi2Terminated).

        FMI 2.0 section 4.2.3: the time the unit ended at is fmi2GetRealStatus(fmi2LastSuccessfulTime). When it is
        past ``t``, the unit's outputs there (fmi2Get* is allowed after a discarded step) are the last row, at that
        time, as fmpy.simulate_fmu records it; the other units' outputs in it are those held since ``t`` (nothing
        else is stepped or written once a unit has asked to end). A unit that does not say ends at ``t``, the end
        of the last step it completed.
        """
        times = rec.times
        t_end = last_successful_time(unit)
        if t_end is not None and t < t_end <= t + h + 1e-12 * max(1.0, abs(t + h)):
            times[k + 1] = t_end  # the grid is this run's own: its last point becomes the unit's time
            unit.read_outputs()
            broken = rec.record(k + 1)
            if broken is not None:
                return broken
        else:
            t_end = float(t)
        msg = f"{unit.name} ended the simulation at t = {t_end:.6g} s (fmi2Terminated)"
        return StopCause("terminated", msg, float(t_end), unit.name)

    def _stop_cause(self, exc: CallFailed, t: float, t_next: float) -> StopCause:
        """The stop cause of a refused call: a step refused at ``t``, or an exchange failed at ``t_next``."""
        if exc.call == "fmi2DoStep":
            detail = exc.message or f"fmi2DoStep returned status {exc.status}"
            msg = f"{exc.component} refused the step at t = {t:.6g} s: {detail}"
            return StopCause(
                "refused", msg, float(t), exc.component, call=exc.call, status=exc.status, detail=exc.message
            )
        detail = exc.message or f"status {exc.status}"
        msg = f"{exc.component}: {exc.call} failed at t = {t_next:.6g} s: {detail}"
        return StopCause(
            "call-failed", msg, float(t_next), exc.component, call=exc.call, status=exc.status, detail=exc.message
        )

    # ------------------------------------------------------------------- close
    def close_units(self) -> None:
        """Terminate and free every unit (each makes only the calls its state allows)."""
        if not self._live:
            return
        self._live = False
        for unit in self.units.values():
            unit.close()

    def close(self) -> None:
        """Release everything the kernel holds."""
        self.close_units()

    def __enter__(self) -> Kernel:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
