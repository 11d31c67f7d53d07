"""The stepping interface the kernel drives: one co-simulation unit (an FMU, a Python model, a bare model).

A :class:`Stepper` follows the FMI 2.0 co-simulation calling sequence (instantiate, set start values,
setup experiment, initialization mode, steps, terminate, free) and exchanges values through buffers the
kernel reads and writes with no per-variable Python calls on the hot path:

- ``out[kind]``: every output of that kind, in :attr:`Stepper.outputs` order, filled by
  :meth:`Stepper.read_outputs` (a float64 numpy array for ``Real``, a list for the other kinds);
- ``inp[kind]``: the inputs the kernel bound with :meth:`Stepper.bind`, written by
  :meth:`Stepper.write_inputs`.

A call the unit refuses raises :class:`CallFailed` with the unit's own message; the stepper then knows
which calls its state still allows (after fmi2Error only fmi2FreeInstance, after fmi2Fatal nothing:
FMI 2.0 section 2.1.3), and :meth:`Stepper.close` makes only those.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from .variables import KINDS, Interface, Variable

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")


class CallFailed(Exception):
    """A unit refused a call (status above fmi2Warning).

    Attributes:
        component: The unit's name in the system.
        call: The FMI function (``fmi2DoStep``, ``fmi2GetReal``...).
        status: The status it returned (2 discard, 3 error, 4 fatal).
        message: The unit's own explanation (its last error log), or ``""``.
    """

    def __init__(self, component: str, call: str, status: int, message: str = "") -> None:
        self.component, self.call, self.status, self.message = component, call, status, message
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        super().__init__(f"{component}: {call} returned fmi2{label.capitalize()}" + (f": {message}" if message else ""))


class Stepper(ABC):
    """One unit of a co-simulation, as the kernel drives it.

    Subclasses call :meth:`_declare` with their :class:`~cosim.core.variables.Interface` in ``__init__``
    and implement the FMI calls. ``failed`` is ``None``, ``"error"`` or ``"fatal"``.
    """

    interface: Interface

    def _declare(self, interface: Interface) -> None:
        """Take the unit's interface and make its empty buffers."""
        self.interface = interface
        self.name = interface.name
        self.out: dict[str, np.ndarray | list] = {
            k: np.zeros(len(vs)) if k == "Real" else [None] * len(vs) for k, vs in self.out_vars.items()
        }
        self.in_vars: dict[str, tuple[Variable, ...]] = {k: () for k in KINDS}
        self.inp: dict[str, np.ndarray | list] = {k: np.zeros(0) if k == "Real" else [] for k in KINDS}
        self.failed: str | None = None

    # The static attributes are the interface's, named one by one (no catch-all delegation).
    @property
    def variables(self) -> dict[str, Variable]:
        """Every variable, by name (:attr:`Interface.variables`)."""
        return self.interface.variables

    @property
    def inputs(self) -> dict[str, Variable]:
        """The inputs, by name."""
        return self.interface.inputs

    @property
    def outputs(self) -> tuple[Variable, ...]:
        """The outputs, in declaration order."""
        return self.interface.outputs

    @property
    def out_vars(self) -> dict[str, tuple[Variable, ...]]:
        """The outputs of each kind, in declaration order (the order of ``out[kind]``)."""
        return self.interface.out_vars

    @property
    def depends(self) -> dict[str, frozenset[str]]:
        """Output name -> the inputs it depends on directly."""
        return self.interface.depends

    @property
    def feedthrough_inputs(self) -> frozenset[str]:
        """The inputs some output depends on directly."""
        return self.interface.feedthrough_inputs

    def variable(self, name: str) -> Variable:
        """A variable by name; a one-line error with the closest names otherwise (:meth:`Interface.variable`)."""
        return self.interface.variable(name)

    def describe(self) -> str:
        """How messages name this unit (``plant (QuadBiplane.fmu)``)."""
        return self.interface.label

    def bind(self, inputs: Sequence[Variable]) -> None:
        """Fix the inputs :meth:`write_inputs` writes (the connected ones), in this order within each kind."""
        self.in_vars = {k: tuple(v for v in inputs if v.kind == k) for k in KINDS}
        self.inp = {k: np.zeros(len(vs)) if k == "Real" else [None] * len(vs) for k, vs in self.in_vars.items()}

    # ----------------------------------------------------------------- lifecycle
    @abstractmethod
    def instantiate(self) -> None:
        """Create a fresh instance (fmi2Instantiate)."""

    @abstractmethod
    def set_value(self, var: Variable, value: float | int | bool | str) -> None:
        """Set one parameter or input, already converted to its type (fmi2Set<Type>)."""

    @abstractmethod
    def setup_experiment(self, start_time: float, stop_time: float) -> None:
        """fmi2SetupExperiment."""

    @abstractmethod
    def enter_initialization(self) -> None:
        """fmi2EnterInitializationMode."""

    @abstractmethod
    def exit_initialization(self) -> None:
        """fmi2ExitInitializationMode."""

    @abstractmethod
    def read_outputs(self) -> None:
        """Fill ``out`` with every output (one fmi2Get<Kind> per kind)."""

    @abstractmethod
    def write_inputs(self) -> None:
        """Write ``inp`` to the bound inputs (one fmi2Set<Kind> per kind)."""

    @abstractmethod
    def do_step(self, t: float, h: float) -> bool:
        """fmi2DoStep(t, h); False if the unit asks to end the simulation there (fmi2Terminated)."""

    @abstractmethod
    def close(self) -> None:
        """Terminate and free the instance, making only the calls its state allows."""

    def last_error(self) -> str:
        """The unit's own explanation of its last refusal (``""`` if it gave none)."""
        return ""


#: fmi2StatusKind fmi2LastSuccessfulTime (FMI 2.0 section 4.2.3).
_FMI2_LAST_SUCCESSFUL_TIME = 2


def last_successful_time(unit: Stepper) -> float | None:
    """fmi2GetRealStatus(fmi2LastSuccessfulTime) of a unit that ended the simulation, or None if it gives none.

    A unit's own ``last_successful_time()`` if it has one; else, for an FMU, the inquiry through its C functions
    (optional in FMI 2.0: a refusal is no answer, and its log message is dropped so that it does not read as the
    unit's last error).
    """
    own = getattr(unit, "last_successful_time", None)
    if callable(own):
        return own()
    functions, fmu = getattr(unit, "fn", None), getattr(unit, "fmu", None)
    if not isinstance(functions, dict) or "fmi2GetRealStatus" not in functions or fmu is None:
        return None
    import ctypes

    log = getattr(unit, "log", None)
    n = len(log) if isinstance(log, list) else 0
    value = ctypes.c_double(0.0)
    status = functions["fmi2GetRealStatus"](fmu.component, _FMI2_LAST_SUCCESSFUL_TIME, ctypes.byref(value))
    if status > WARNING:
        if isinstance(log, list):
            del log[n:]
        return None
    return float(value.value)
