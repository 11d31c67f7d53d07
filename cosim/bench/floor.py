"""The floor of the benchmark: the models' own code as kernel units, and the same units in a bare loop.

Each :class:`FloorUnit` wraps one model's pure code (:mod:`fmus.plant.dynamics`,
:mod:`fmus.allocator.allocation`, :class:`fmus.controller.state_tracking.StateTrackingController` or
:func:`fmus.pdcontroller.pd.pd_control`, :mod:`fmus.reference.trajectories`) behind the kernel's stepping
interface, with no slave adapter, no value references and no ctypes: inputs and outputs are the numpy
buffers the kernel routes. The MRAC unit computes and records every output the model computes (46
columns; the FMU adds copies of them, such as e~ = [0; e] for the state-tracking laws).

- :func:`run_floor` runs them on :class:`~cosim.core.kernel.Kernel` (Gauss-Seidel), so the floor
  differs from the FMU master only by FMI and the adapters: what the models cost behind the kernel.
- :func:`run_bare` steps the very same units in a hand-written loop (fixed order, direct copies), so
  floor / bare is what the kernel itself costs.

tests/test_bench.py checks that the floor flies the FMU master's trajectory to the bit, and the bare loop
the floor's.
"""

from __future__ import annotations

import time as _time
from abc import abstractmethod

import numpy as np

from fmus.allocator.allocation import allocator
from fmus.allocator.ports import PORTS as ALLOCATOR_PORTS
from fmus.common.ports import OUTPUT, PARAMETER, Port
from fmus.controller.laws import BarrierViolation
from fmus.controller.parameters import ControllerParams
from fmus.controller.ports import PORTS as CONTROLLER_PORTS
from fmus.controller.state_tracking import OUTPUTS as MRAC_OUTPUTS
from fmus.controller.state_tracking import StateTrackingController
from fmus.pdcontroller.pd import PDGains, pd_control
from fmus.pdcontroller.ports import GAIN_NAMES
from fmus.pdcontroller.ports import PORTS as PD_PORTS
from fmus.plant.dynamics import PlantParameters
from fmus.plant.dynamics import core as plant_core
from fmus.plant.ports import INITIAL, PHYSICAL
from fmus.plant.ports import PORTS as PLANT_PORTS
from fmus.reference.ports import PORTS as REFERENCE_PORTS
from fmus.reference.trajectories import reference_core

from ..core.errors import FmuError, SystemDescriptionError
from ..core.grid import TimeGrid
from ..core.kernel import Kernel
from ..core.results import Results
from ..core.stepper import ERROR, CallFailed, Stepper
from ..core.stops import COMPLETED, StopCause
from ..core.system import System
from ..core.variables import Variable
from ..loop.inprocess import port_interface

#: Components of the loop, in the master's Gauss-Seidel evaluation order.
ORDER = ("reference", "plant", "controller", "allocator")


def controller_kind(system: System) -> str:
    """``"mrac"`` or ``"pd"``: which controller FMU the closed loop holds."""
    fmu = system.components.get("controller", "")
    name = fmu.rsplit("/", 1)[-1].removesuffix(".fmu")
    if name == "MRACController":
        return "mrac"
    if name == "PDController":
        return "pd"
    raise SystemDescriptionError(f"the floor runs the closed loop with MRACController or PDController, not {fmu!r}")


class FloorUnit(Stepper):
    """A model's own code behind the stepping interface: parameters into ``values``, buffers for the rest."""

    PORTS: tuple[Port, ...] = ()
    #: The model's name in messages, as the FMU's adapter writes it.
    MODEL = ""

    def __init__(self, name: str) -> None:
        self._declare(port_interface(name, self.PORTS))
        self._ports = {p.name: p for p in self.PORTS}
        self.start_time = 0.0

    def bind(self, inputs: list[Variable]) -> None:  # type: ignore[override]
        """Every input, connected or not, in declaration order (the models read them by position)."""
        super().bind(list(self.inputs.values()))
        self.inp["Real"][:] = [float(v.start or 0.0) for v in self.in_vars["Real"]]

    def instantiate(self) -> None:
        self.values: dict[str, object] = {p.name: p.start for p in self.PORTS if p.causality == PARAMETER}
        self.failed = None

    def set_value(self, var: Variable, value: float | int | bool | str) -> None:
        """Store a parameter; an Enumeration's item value (the kernel converts an item's name to it) as the item's
        name, which the models read, as the FMU's adapter does (:class:`fmus.common.slave.PortSlave`)."""
        if var.name not in self.values:
            raise SystemDescriptionError(f"the floor knows no parameter {self.name}.{var.name}")
        if var.type == "Enumeration":
            port = self._ports[var.name]
            item = port.item_name(value)
            if item is None:
                raise FmuError(
                    f"{self.describe()} setting {var.name} = {value!r} failed: {self.MODEL}: {var.name} is an "
                    f"Enumeration of the items {port.allowed_items()}"
                )
            value = item
        self.values[var.name] = value

    def setup_experiment(self, start_time: float, stop_time: float) -> None:
        self.start_time = float(start_time)

    def enter_initialization(self) -> None:
        self.build()

    def exit_initialization(self) -> None:
        pass

    def write_inputs(self) -> None:
        pass  # the kernel writes the input buffer itself: nothing to transfer

    def close(self) -> None:
        pass

    def read_outputs(self) -> None:
        try:
            self.evaluate()
        except (ArithmeticError, ValueError) as exc:  # as the slave adapter: the outputs cannot be computed
            self.failed = "error"
            message = f"{self.MODEL}: the outputs cannot be computed: {exc}"
            raise CallFailed(self.name, "fmi2GetReal", ERROR, message) from None

    def do_step(self, t: float, h: float) -> bool:
        try:
            self.advance(t, h)
        except (ArithmeticError, ValueError) as exc:  # as the slave adapter: a diverging state
            self.failed = "error"
            raise CallFailed(
                self.name, "fmi2DoStep", ERROR, f"{self.MODEL}: the step from t = {t:g} s failed: {exc}"
            ) from None
        return True

    @abstractmethod
    def build(self) -> None:
        """Make the model from ``values``."""

    @abstractmethod
    def evaluate(self) -> None:
        """Fill ``out["Real"]`` from the inputs and the state."""

    def advance(self, t: float, h: float) -> None:
        """Advance the state from t to t + h with the inputs held (stateless units: nothing)."""


class ReferenceUnit(FloorUnit):
    """The trajectory (65), (67): outputs are functions of time (:class:`fmus.reference.core.ReferenceCore`)."""

    PORTS = REFERENCE_PORTS
    MODEL = "Reference"

    def build(self) -> None:
        v = self.values
        self.core = reference_core(str(v["trajectory"]), str(v["trajectory_file"]))
        self.core.bind(self.out["Real"])  # the kernel keeps its buffers for the run: no buffer acquired per call
        self.time = self.start_time

    def evaluate(self) -> None:
        self.core.bound_outputs(self.time)

    def advance(self, t: float, h: float) -> None:
        self.time = t + h


class PlantUnit(FloorUnit):
    """The plant (42)-(53) (:class:`fmus.plant.core.PlantCore`): outputs are its state and the aerodynamic
    diagnostics; the Real input and output buffers are the core's layout (the plant's Real ports in order)."""

    PORTS = PLANT_PORTS
    MODEL = "QuadBiplane"

    def build(self) -> None:
        v = self.values
        params = PlantParameters(**{k: float(v[k]) for k in PHYSICAL})  # type: ignore[arg-type]
        state = [float(v[k]) for k in INITIAL]  # type: ignore[arg-type]
        inputs = dict(zip(plant_core.INPUTS, self.inp["Real"].tolist(), strict=True))
        direct = v["actuation"] == "direct-forces"
        wind = (inputs["w_x"], inputs["w_z"])
        self.core = plant_core.PlantCore(params.constants, float(v["h_max"]), direct, state, wind)  # type: ignore[arg-type]
        self.core.bind(self.inp["Real"], self.out["Real"])

    def evaluate(self) -> None:
        self.core.bound_outputs()

    def advance(self, t: float, h: float) -> None:
        self.core.bound_advance(h)


class AllocatorUnit(FloorUnit):
    """The thrust realization (62)-(64) (:class:`fmus.allocator.core.AllocatorCore`): stateless."""

    PORTS = ALLOCATOR_PORTS
    MODEL = "ThrustAllocator"

    def build(self) -> None:
        v = self.values
        self.core = allocator(float(v["l"]), float(v["theta_max"]), str(v["large_error_thrust"]))  # type: ignore[arg-type]
        self.core.bind(self.inp["Real"], self.out["Real"])

    def evaluate(self) -> None:
        self.core.bound_outputs()


_MRAC_RECORDED = tuple(p for p in CONTROLLER_PORTS if p.causality != OUTPUT or p.name in MRAC_OUTPUTS)


class MracUnit(FloorUnit):
    """The state-tracking controller (55)-(60), (8)/(29)-(30): its outputs at t_k, its laws over the step."""

    PORTS = _MRAC_RECORDED
    MODEL = "MRACController"

    def build(self) -> None:
        self.ctrl = StateTrackingController(ControllerParams.from_values(self.values))  # type: ignore[arg-type]
        # the Real buffers are the core's layout: INPUTS in, the OUTPUTS prefix of BUFFER out
        self.ctrl.core.bind(self.inp["Real"], self.out["Real"])
        self.time = self.start_time

    def evaluate(self) -> None:
        if not self.ctrl.advanced:  # as the FMU: the host may set the initial inputs after initialization
            self.ctrl.start(self.start_time, self.inp["Real"][:6])
        self.ctrl.core.evaluate()

    def advance(self, t: float, h: float) -> None:
        try:
            if self.ctrl.core.advance(t, h):  # not done: a new step length to install, or the reason to raise
                self.ctrl.advance(t, h)
        except BarrierViolation as exc:  # as the FMU: the step is refused with the barrier's message
            self.failed = "error"
            raise CallFailed(self.name, "fmi2DoStep", ERROR, f"MRACController: t = {t:g} s: {exc}") from None
        self.time = t + h


class PdUnit(FloorUnit):
    """The PD controller: stateless."""

    PORTS = PD_PORTS
    MODEL = "PDController"

    def build(self) -> None:
        self.gains = PDGains(**{k: float(self.values[k]) for k in GAIN_NAMES})  # type: ignore[arg-type]
        self.names = [p.name for p in PD_PORTS if p.causality == OUTPUT]

    def evaluate(self) -> None:
        inp = self.inp["Real"].tolist()
        o = pd_control(tuple(inp[:6]), tuple(inp[6:]), self.gains)  # type: ignore[arg-type]
        self.out["Real"][:] = [getattr(o, c) for c in self.names]


def floor_kernel(system: System) -> Kernel:
    """The closed loop ``system`` as floor units on the kernel (Gauss-Seidel)."""
    kinds = {"reference": ReferenceUnit, "plant": PlantUnit, "allocator": AllocatorUnit}
    kinds["controller"] = MracUnit if controller_kind(system) == "mrac" else PdUnit
    if set(system.components) != set(ORDER):
        raise SystemDescriptionError(
            f"the floor runs the closed loop ({', '.join(ORDER)}), not {', '.join(system.components)}"
        )
    units = {name: kinds[name](name) for name in system.components}
    return Kernel(units, system.connections, system.parameters)


def columns(system: System) -> list[str]:
    """Recorded columns, in the FMU master's order."""
    return floor_kernel(system).columns


def run_floor(system: System, stop_time: float, h: float, start_time: float = 0.0) -> Results:
    """Fly the closed loop ``system`` (its parameters) from ``start_time`` to ``stop_time`` with step ``h``.

    The models' own code behind the kernel, Gauss-Seidel: stops (and keeps the rows so far) as the FMU
    master does, at a step the controller refuses (BarrierViolation, mrac-pp) or a non-finite value.
    """
    with floor_kernel(system) as kernel:
        return kernel.run(stop_time, h, start_time)


def run_bare(system: System, stop_time: float, h: float, start_time: float = 0.0) -> Results:
    """The floor units of :func:`run_floor` stepped by a hand-written loop: the kernel's cost is the difference.

    The same calls in the same order as the kernel's Gauss-Seidel exchange, wired by hand for this loop
    (reference and plant into the controller, controller and plant into the allocator, thrusts into the
    plant); stops at a refused step or a non-finite value. No CSV, no SIGINT, no limits.
    """
    kernel = floor_kernel(system)  # only to build, wire and initialize the same units
    grid = TimeGrid(start_time, stop_time, h)
    kernel.initialize(start_time, stop_time)
    u = kernel.units
    ref, plant, ctrl, alloc = (u[n] for n in ORDER)
    c_in, a_in, p_in = ctrl.inp["Real"], alloc.inp["Real"], plant.inp["Real"]
    p_out, r_out, c_out, a_out = plant.out["Real"], ref.out["Real"], ctrl.out["Real"], alloc.out["Real"]

    def route(dst: str, src: str):  # noqa: ANN202 - the kernel's Route from src into dst
        return next(r for r in kernel.routes[dst] if r.src == src)

    c_ref, c_plant = route("controller", "reference"), route("controller", "plant")
    a_ctrl, a_plant, p_alloc = (
        route("allocator", "controller"),
        route("allocator", "plant"),
        route("plant", "allocator"),
    )
    steps = (ref, plant, ctrl, alloc)
    data = np.empty((grid.n + 1, len(kernel.columns)))
    widths = np.cumsum([0, *(len(s.out["Real"]) for s in steps)])

    def evaluate(k: int) -> None:
        ref.read_outputs()
        plant.read_outputs()
        c_in[c_ref.dst_idx] = r_out[c_ref.src_idx]
        c_in[c_plant.dst_idx] = p_out[c_plant.src_idx]
        ctrl.read_outputs()
        a_in[a_ctrl.dst_idx] = c_out[a_ctrl.src_idx]
        a_in[a_plant.dst_idx] = p_out[a_plant.src_idx]
        alloc.read_outputs()
        p_in[p_alloc.dst_idx] = a_out[p_alloc.src_idx]
        row = data[k]
        for s, lo, hi in zip(steps, widths[:-1], widths[1:], strict=True):
            row[lo:hi] = s.out["Real"]

    wall0 = _time.perf_counter()
    cause: StopCause | None = None
    k = 0
    evaluate(0)
    while k < grid.n:
        t = grid.times[k]
        try:
            for s in steps:
                s.do_step(t, grid.step(k))
        except CallFailed as exc:
            cause = StopCause("refused", f"{exc.component} refused the step at t = {t:.6g} s: {exc.message}", float(t))
            break
        k += 1
        evaluate(k)
        if not np.isfinite(data[k]).all():
            cause = StopCause("non-finite", f"non-finite value at t = {grid.times[k]:.6g} s", float(grid.times[k]))
            break
    wall = _time.perf_counter() - wall0
    cause = cause or COMPLETED
    series = {c: data[: k + 1, i].copy() for i, c in enumerate(kernel.columns)}
    return Results(grid.times[: k + 1].copy(), series, {}, {}, cause.completed, str(cause), wall, cause)
