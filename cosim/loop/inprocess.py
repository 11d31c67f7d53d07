"""The project's models in this process, with no FMI and no C: a pythonfmu slave class as a Stepper.

:class:`SlaveStepper` makes the calls pythonfmu's binary makes (``set_real``, ``do_step``, ``get_real``,
... on the very slave class the FMU ships) and gives them the status the FMU's status shim
(``fmus/packaging/status_shim.c``) would return: fmi2Error from a call during which the model logged an
error, fmi2Discard from a step it declined, fmi2Fatal from a Python exception. The kernel drives it
exactly as it drives the FMU, so the results equal the FMU master's to the last bit (a test of the FMI
layer: build, adapter, master), faster: the engine of campaigns and investigations.

:class:`InProcessMaster` is the :class:`~cosim.core.kernel.Kernel` of such units for a
:class:`~cosim.core.system.System` whose components are FMUs of this project (by model identifier).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fmus.common.ports import INPUT, OUTPUT, PARAMETER, Port, output_dependencies
from fmus.packaging.catalog import CATALOG, FmuSpec
from fmus.packaging.stage import sources_digest

from ..core.errors import FmuError, SystemDescriptionError, TailsitterError
from ..core.kernel import Kernel
from ..core.stepper import DISCARD, ERROR, FATAL, STATUS_NAMES, CallFailed, Stepper
from ..core.system import System, fmu_path
from ..core.variables import KINDS, Interface, Variable

_CAUSALITY = {INPUT: "input", OUTPUT: "output", PARAMETER: "parameter"}


def port_interface(name: str, ports: tuple[Port, ...], label: str | None = None) -> Interface:
    """The interface a build of these ports declares (value references in declaration order).

    A choice is the build's Enumeration (FMI 2.0 section 2.2.3): its declared type, items valued 1..n and the
    start item's value, so the kernel sets it by an item's name or value as it sets the FMU's.
    """
    variables = {}
    for vr, p in enumerate(ports):
        variability = "fixed" if p.causality == PARAMETER else ("continuous" if p.kind == "Real" else "discrete")
        start = None if p.causality == OUTPUT else str(p.item_value(p.start) if p.choices else p.start)
        items = tuple((item, k) for k, item in enumerate(p.choices, start=1))
        variables[p.name] = Variable(
            p.name,
            vr,
            p.fmi_type,
            _CAUSALITY[p.causality],
            variability,
            p.unit,
            p.description,
            start,
            p.type_name if p.choices else None,
            items,
        )
    depends = {o: frozenset(i) for o, i in output_dependencies(ports).items()}
    return Interface(name, variables, depends, label)


def project_class(name: str, fmu: str, fmu_dir: Path | None = None) -> type:
    """The installed slave class of component ``name``'s FMU (``QuadBiplane.fmu``), when it is that FMU's code.

    The in-process engine can run only the installed sources: a file the component names (relative to
    ``fmu_dir``, or absolute) that exists must be a project FMU built from them, or the run is refused in one
    line (a stale build, another FMU: ``--engine fmu`` runs it). A catalogued name with no file is the
    installed class of that name (what campaigns and tests name).
    """
    ident = Path(fmu).name.removesuffix(".fmu")
    specs = {s.model_identifier: s for s in CATALOG}
    if ident not in specs:
        known = ", ".join(specs)
        raise SystemDescriptionError(
            f"component {name}: {fmu} is not an FMU of this project (in process: {known}); run it with --engine fmu"
        )
    if fmu_dir is not None or Path(fmu).is_absolute():
        path = fmu_path(fmu, fmu_dir or ".")
        if path.is_file():
            _check_build(name, path, specs[ident])
    return getattr(importlib.import_module(f"fmus.{specs[ident].package}.slave"), ident)


def _check_build(name: str, path: Path, spec: FmuSpec) -> None:
    """Refuse a component's FMU file that is not a build of the installed sources of its model."""
    from ..provenance import fmu_build_hash

    built, sources = fmu_build_hash(path), sources_digest(spec)
    if built is None:
        raise TailsitterError(
            f"component {name}: {path} is not an FMU built by this project (no build hash in its modelDescription): "
            f"the in-process engine runs only the installed {spec.model_identifier}; run it with --engine fmu"
        )
    if built != sources:
        raise TailsitterError(
            f"component {name}: {path} is stale (built from sources {built}, the installed sources are {sources}): "
            f"the in-process engine runs the installed sources, not this FMU; rebuild it (tailsitter build --out "
            f"{path.parent} --only {spec.model_identifier}), or run it as built with --engine fmu --allow-stale"
        )


class SlaveStepper(Stepper):
    """A pythonfmu slave class with declared ``PORTS`` run in process, with the FMU's status semantics."""

    def __init__(self, name: str, cls: type, resources: str | None = None) -> None:
        self.cls = cls
        self.resources = resources
        self._declare(port_interface(name, tuple(cls.PORTS), f"{name} ({cls.__name__})"))
        self.log: list[tuple[str, str]] = []
        self.slave: Any = None
        self.initialized = False
        self._out_vr = {k: [v.vr for v in vs] for k, vs in self.out_vars.items()}

    def bind(self, inputs: list[Variable]) -> None:  # type: ignore[override]
        super().bind(inputs)
        self._in_vr = {k: [v.vr for v in vs] for k, vs in self.in_vars.items()}

    # ----------------------------------------------------------------- status
    def last_error(self) -> str:
        for status, text in reversed(self.log):
            if status in ("error", "fatal", "discard"):
                return text.strip().splitlines()[-1] if text.strip() else ""
        return ""

    def _drain(self) -> int:
        """Move the slave's log queue into :attr:`log`; the highest status it held."""
        worst = 0
        for m in self.slave.log_queue:
            status = int(m.status)
            worst = max(worst, status)
            self.log.append((STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status), str(m.msg)))
        self.slave.log_queue.clear()
        return worst

    def _refuse(self, call: str, status: int, message: str | None = None) -> CallFailed:
        if status >= FATAL:
            self.failed = "fatal"
        elif status == ERROR and self.failed is None:
            self.failed = "error"
        return CallFailed(self.name, call, status, self.last_error() if message is None else message)

    def _invoke(self, call: str, fn: Callable[..., Any], *args: object) -> Any:
        """``fn(*args)``, a method of the slave, with the shim's status: error if the model logged one, fatal if it
        raised."""
        try:
            result = fn(*args)
        except Exception as exc:  # noqa: BLE001 - pythonfmu turns any exception into fmi2Fatal
            self._drain()
            self.log.append(("fatal", f"{type(exc).__name__}: {exc}"))
            raise self._refuse(call, FATAL) from None
        if self.slave.log_queue and self._drain() >= ERROR:
            raise self._refuse(call, ERROR)
        return result

    def _call(self, call: str, method: str, *args: object) -> Any:
        """:meth:`_invoke` of the slave's method by name (the calls outside the step)."""
        return self._invoke(call, getattr(self.slave, method), *args)

    # -------------------------------------------------------------- lifecycle
    def instantiate(self) -> None:
        self.log.clear()
        self.failed = None
        self.initialized = False
        try:
            self.slave = self.cls(instance_name=self.name, resources=self.resources, visible=False)
        except Exception as exc:  # noqa: BLE001
            self.failed = "fatal"
            raise FmuError(f"{self.describe()} instantiation failed: {type(exc).__name__}: {exc}") from None
        slave = self.slave
        # The calls of a step, bound once (no lookup by name per call): (FMI name, the slave's method, vrs, kind).
        self._do_step = slave.do_step
        self._reads = [
            (f"fmi2Get{k}", getattr(slave, f"get_{k.lower()}"), self._out_vr[k], k) for k in KINDS if self._out_vr[k]
        ]
        self._writes = [
            (f"fmi2Set{k}", getattr(slave, f"set_{k.lower()}"), vrs, k) for k, vrs in self._in_vr.items() if vrs
        ]

    def set_value(self, var: Variable, value: float | int | bool | str) -> None:
        try:
            self._call(f"fmi2Set{var.kind}", f"set_{var.kind.lower()}", [var.vr], [value])
        except CallFailed as exc:
            raise FmuError(f"{self.describe()} setting {var.name} = {value!r} failed: {exc.message}") from None

    def setup_experiment(self, start_time: float, stop_time: float) -> None:
        self._call("fmi2SetupExperiment", "setup_experiment", start_time, stop_time, None)

    def enter_initialization(self) -> None:
        self._call("fmi2EnterInitializationMode", "enter_initialization_mode")

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode", "exit_initialization_mode")
        self.initialized = True

    def do_step(self, t: float, h: float) -> bool:
        if not self._invoke("fmi2DoStep", self._do_step, t, h):
            raise self._refuse("fmi2DoStep", DISCARD)  # pythonfmu offers no fmi2Terminated: a refusal
        return True

    def read_outputs(self) -> None:
        out = self.out
        for call, get, vrs, kind in self._reads:
            out[kind][:] = self._invoke(call, get, vrs)

    def write_inputs(self) -> None:
        inp = self.inp
        for call, set_, vrs, kind in self._writes:
            values = inp[kind]
            self._invoke(call, set_, vrs, values.tolist() if kind == "Real" else list(values))

    def close(self) -> None:
        if self.slave is None:
            return
        if self.failed is None and self.initialized:
            try:
                self._call("fmi2Terminate", "terminate")
            except CallFailed:
                pass
        self.slave = None


class InProcessMaster(Kernel):
    """:class:`~cosim.core.master.Master` without FMI: the project's slave classes, called directly.

    Components are FMUs of this project, named by file (``QuadBiplane.fmu``); with ``fmu_dir`` (the folder
    of the system's FMUs, ``--fmus``) a named file that exists must be a build of the installed sources
    (:func:`project_class`); options as for the kernel.
    """

    def __init__(
        self,
        system: System,
        coupling: str = "gauss-seidel",
        initialization: str = "propagate",
        jacobi_sample: str = "after-step",
        fmu_dir: Path | None = None,
    ) -> None:
        self.system = system
        units = {name: SlaveStepper(name, project_class(name, fmu, fmu_dir)) for name, fmu in system.components.items()}
        super().__init__(units, system.connections, system.parameters, coupling, initialization, jacobi_sample)
