"""The thin pythonfmu adapter every FMU of the project derives from.

A model subclasses :class:`PortSlave`, declares ``PORTS`` (see
:mod:`fmus.common.ports`) and implements three hooks that contain no FMI:

- :meth:`PortSlave.setup` builds the model from the parameter values and the
  inputs (initial conditions) when the FMU leaves initialization mode (raise
  :class:`ValueError` to refuse them). Outputs read during initialization mode
  come from a provisional build with the values set so far; the build at exit
  of initialization mode is the one that runs;
- :meth:`PortSlave.evaluate` computes the outputs from the inputs and the
  internal state (it runs lazily, when an output is read after an input was
  set or a step was taken, which is how direct feedthrough is served);
- :meth:`PortSlave.advance` integrates the internal state over one
  communication step with the inputs held.

The port values live in ``self.values`` (name -> value). A choice (:attr:`fmus.common.ports.Port.choices`) is
an FMI Enumeration, which travels as an Integer (FMI 2.0 section 2.1.7): pythonfmu 0.7 has no Enumeration
variable, so it is registered as an Integer (the build declares the Enumeration, :mod:`fmus.packaging`), and
``fmi2SetInteger`` of an item's value stores the item's name, which the model reads (``values["law"] ==
"mrac-pp"``); a value that is no item is refused with fmi2Error. ``fmi2SetString`` of an item's name is
accepted too (the interface of earlier builds, where a choice was a String), checked when initialization ends.
Value references are
batched: one ``fmi2GetReal`` call reads any number of outputs with one
evaluation; the name lookups of a batch are made once and kept (the master
sends the same batch at every step), so a call costs about what pythonfmu's
own round trip costs (bench/pythonfmu_floor.py).

FMU state (fmi2GetFMUstate / fmi2SetFMUstate / serialization, :mod:`.fmu_state`) saves the port
values, the adapter's flags and the model's evolving state, which each model
declares with :meth:`PortSlave.model_state` / :meth:`PortSlave.set_model_state`
(integrator state, adaptive gains, reference-model states: plain numbers and
lists, not the model's design); a model that declares none has every attribute
it added after ``PortSlave.__init__`` deep-copied instead. A serialized state is
data only (:mod:`.state_format`: JSON with a schema, never pickle), read only by
instances of the same FMU build, and checked against the live model when set.
"""

from __future__ import annotations

import copy
import math
import operator
import re
import warnings
from collections.abc import Callable
from typing import Any, ClassVar

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real, String

from . import native
from .fmu_state import FmuStateMixin, undeclared
from .ports import INPUT, OUTPUT, PARAMETER, Port, Value

#: Magnitude beyond which a failed step names an input or output as a suspect (:meth:`PortSlave._suspects`).
LARGE = 1e6

_KINDS = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_CAUSALITY = {
    INPUT: Fmi2Causality.input,
    OUTPUT: Fmi2Causality.output,
    PARAMETER: Fmi2Causality.parameter,
}


#: The start of numpy's floating-point warnings (overflow, invalid value, ...: numpy's ``np.errstate`` categories).
_NUMPY_ARITHMETIC = r"(overflow|invalid value|divide by zero|underflow) encountered"


def quiet_arithmetic(module: str = __name__) -> None:
    """Ignore numpy's floating-point RuntimeWarnings raised in the modules of ``module``'s top-level package.

    A diverging run makes numpy warn ("invalid value encountered in matmul") from deep in a model, on the host's
    stderr, once per line of code: noise, since the run already stops cleanly and says when and why through
    the FMI status and log (a refused step, a non-finite output). The filter is scoped to this FMU's own
    package (this adapter's: ``ts_controller_<hash>`` in an FMU, ``fmus`` in process; not the FMU's entry
    module ``ts_controller_<hash>_fmu``, which holds no maths) and to numpy's messages, so the host's
    warnings and the models' other warnings are untouched; installed once per package (warnings dedups it),
    it costs nothing per step, where ``np.errstate`` around every call would cost about 2 us.
    """
    package = re.escape(module.split(".")[0])
    warnings.filterwarnings("ignore", _NUMPY_ARITHMETIC, RuntimeWarning, rf"{package}(\.|$)")


def _values_of(names: tuple[str, ...]) -> Callable[[dict[str, Value]], tuple] | None:
    """A function of the port values returning those of ``names`` as a tuple (None for no names): an
    itemgetter, which returns the bare value for one name, made to return a tuple always."""
    if not names:
        return None
    if len(names) == 1:
        name = names[0]
        return lambda values: (values[name],)
    return operator.itemgetter(*names)


class PortSlave(FmuStateMixin, Fmi2Slave):
    """Registers ``PORTS`` with pythonfmu and maps FMI calls to the model hooks."""

    PORTS: ClassVar[tuple[Port, ...]] = ()

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        quiet_arithmetic()  # again per instance: a host may have reset the filters since (pytest does)
        self.values: dict[str, Value] = {p.name: p.start for p in self.PORTS}
        self._names: list[str] = []
        self._input_names = tuple(p.name for p in self.PORTS if p.causality == INPUT and p.kind == "Real")
        self._is_input = {p.name: p.causality == INPUT for p in self.PORTS}
        self._is_parameter = {p.name: p.causality == PARAMETER for p in self.PORTS}
        self._choices = {p.name: p for p in self.PORTS if p.choices}  # Enumerations: item value <-> name
        self._input_values = _values_of(self._input_names)
        self._readers: dict[tuple[int, ...], Callable[[dict[str, Value]], list]] = {}  # vrs -> reader of a batch
        self._writers: dict[tuple[int, ...], tuple[str, ...] | None] = {}  # vrs -> names, if all are Real inputs
        self._is_real_input = {p.name: p.causality == INPUT and p.kind == "Real" for p in self.PORTS}
        parameters = tuple(p.name for p in self.PORTS if p.causality == PARAMETER)
        self._parameters_of = operator.itemgetter(*parameters) if parameters else (lambda values: ())
        self._dirty = True
        self._ready = False
        self._initialized = False
        #: Why the model refused its parameters (None while it accepts them).
        self.refusal: str | None = None
        self.start_time = 0.0
        self._native_logged = False
        for port in self.PORTS:
            self._register(port)
        self._track_instance()
        # Everything set so far belongs to pythonfmu or this adapter; later attributes are the model's.
        self._fixed_attributes = frozenset(self.__dict__) | {"_fixed_attributes"}

    def _register(self, port: Port) -> None:
        name = port.name
        values = self.values
        kwargs: dict[str, Any] = {
            "causality": _CAUSALITY[port.causality],
            "description": port.description,
            "getter": lambda: values[name],
        }
        if port.causality == OUTPUT:
            kwargs["variability"] = Fmi2Variability.continuous if port.kind == "Real" else Fmi2Variability.discrete
        else:
            kwargs["start"] = port.start
            kwargs["setter"] = lambda v: values.__setitem__(name, v)
            if port.causality == PARAMETER:
                kwargs["variability"] = Fmi2Variability.fixed
            else:
                kwargs["variability"] = Fmi2Variability.continuous if port.kind == "Real" else Fmi2Variability.discrete
        kind = port.kind
        if port.choices:  # an Enumeration, as an Integer of the item's value (the build declares its type)
            kind = "Integer"
            kwargs["start"] = port.item_value(port.start)
            kwargs["getter"] = lambda: port.item_value(values[name]) or 0
            kwargs["setter"] = lambda v: values.__setitem__(name, port.item_name(v) or values[name])
        self.register_variable(_KINDS[kind](name, **kwargs), nested=False)
        self._names.append(name)

    # ------------------------------------------------------------------ hooks
    def setup(self) -> None:
        """Build the model from the parameters in ``self.values``; raise ValueError to refuse."""

    def evaluate(self) -> None:
        """Compute every output in ``self.values`` from the inputs and the internal state."""

    def advance(self, t: float, h: float) -> None:
        """Advance the internal state from ``t`` to ``t + h`` with the inputs held."""

    @undeclared
    def model_state(self) -> object:
        """The model's evolving state, for FMU state: new plain numbers and lists; None for a stateless model.

        Only what :meth:`advance` changes: the rest is rebuilt from the parameters by :meth:`setup`. By
        default (a model that declares nothing): every attribute the model added, deep-copied.
        """
        return copy.deepcopy({k: v for k, v in self.__dict__.items() if k not in self._fixed_attributes})

    def set_model_state(self, state: object) -> None:
        """Restore a :meth:`model_state` into a model built from the same parameters.

        Copy what you keep: a saved state may be set again later.
        """
        for k, v in copy.deepcopy(state).items():  # type: ignore[union-attr]
            setattr(self, k, v)

    # -------------------------------------------------------------- FMI calls
    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        self.start_time = float(start_time)

    def exit_initialization_mode(self) -> None:
        self._ready = False  # build from the final parameter and input values
        self.refusal = None
        self._ensure_ready()
        self._initialized = True

    def initialize(self) -> None:
        """Leave initialization mode from Python (no FMI): raise ValueError if the model refuses.

        The in-process use of :meth:`exit_initialization_mode`, whose refusal a host sees as fmi2Error.
        """
        self.exit_initialization_mode()
        if self.refusal is not None:
            raise ValueError(self.refusal)

    def _ensure_ready(self) -> bool:
        """Build the model if needed; False (the refusal logged at error level) if it refuses its values.

        A refusal is logged, never raised: pythonfmu would turn an exception into fmi2Fatal and
        leave the instance unusable. The FMU's status shim (fmus/packaging/status_shim.c) returns
        fmi2Error from the call instead, and every later call is refused the same way.
        """
        if self._ready:
            return True
        if self.refusal is None:
            for port in self.PORTS:
                if port.causality == PARAMETER:
                    problem = port.check(self.values[port.name])
                    if problem is not None:
                        self.refusal = problem
                        break
        if self.refusal is None:
            try:
                self.setup()
            except ValueError as exc:
                self.refusal = str(exc)
        if self.refusal is not None:
            self.log(f"{type(self).__name__}: {self.refusal}", Fmi2Status.error)
            return False
        if not self._native_logged:
            self._native_logged = True
            self._log_native()
        self._ready = True
        self._dirty = True
        return True

    def _log_native(self) -> None:
        """Log once per instance how the hot modules of this model's package run (:data:`.native.STATUS`):
        at info level when compiled, or as Python because ``TAILSITTER_NATIVE=0`` asked; else a warning."""
        top = __name__.split(".")[0]  # this FMU's package (ts_<model>_<hash>), or fmus in process
        units = {c.__module__.split(".")[1] for c in type(self).__mro__ if c.__module__.startswith(top + ".")}
        mine = {
            k.removeprefix(top + "."): v
            for k, v in sorted(native.STATUS.items())
            if k.split(".")[0] == top and k.split(".")[1] in units
        }
        if not mine:
            return
        compiled = [k for k, v in mine.items() if v == "compiled"]
        python = [f"{k} runs as Python: {v}" for k, v in mine.items() if v != "compiled"]
        text = "; ".join(python + ([f"compiled: {', '.join(compiled)}"] if compiled else []))
        asked = all(v == "compiled" or v.startswith(native.ENV) for v in mine.values())
        self.log(f"{type(self).__name__}: hot modules: {text}", Fmi2Status.ok if asked else Fmi2Status.warning)

    def do_step(self, current_time: float, step_size: float) -> bool:
        if not (self._ready or self._ensure_ready()):
            return False
        inputs = self._input_values
        # One sum to see that every input is finite (a NaN or an infinity makes it non-finite); only then, or
        # when finite inputs overflow the sum, the inputs one by one.
        if inputs is not None and not math.isfinite(sum(inputs(self.values))):
            for name in self._input_names:
                v = self.values[name]
                if not math.isfinite(v):  # type: ignore[arg-type]
                    self.log(
                        f"{type(self).__name__}: input {name} = {v!r} at t = {current_time:g} s is not finite",
                        Fmi2Status.error,
                    )
                    return False
        try:
            self.advance(current_time, step_size)
        except (ArithmeticError, ValueError) as exc:  # a diverging state (overflow, cos(inf)...)
            self.log(
                f"{type(self).__name__}: the step from t = {current_time:g} s failed: {exc}{self._suspects()}",
                Fmi2Status.error,
            )
            return False
        self._dirty = True
        return True

    def _suspects(self) -> str:
        """``" (at t_k: theta = 3.2e+154 rad, T_upper = 1e+21 N)"``: the Real inputs and outputs, as held at the
        start of the failed step, that are not finite or beyond :data:`LARGE` in magnitude, largest first (at most
        four), so that a failure deep in the maths names the variables that drove it; ``""`` if none."""
        found = []
        for port in self.PORTS:
            if port.kind != "Real" or port.causality == PARAMETER:
                continue
            v = self.values.get(port.name)
            if isinstance(v, float) and not (abs(v) <= LARGE):
                found.append((-abs(v) if math.isfinite(v) else -math.inf, port))
        if not found:
            return ""
        found.sort(key=lambda item: item[0])
        named = ", ".join(f"{p.name} = {self.values[p.name]:.3g} {p.unit}".rstrip() for _, p in found[:4])
        return f" (at t_k: {named})"

    def _refresh(self) -> None:
        if self._ready or self._ensure_ready():
            try:
                self.evaluate()
            except (ArithmeticError, ValueError) as exc:  # inputs the model cannot evaluate (overflow...)
                self.log(f"{type(self).__name__}: the outputs cannot be computed: {exc}", Fmi2Status.error)
                return
            self._dirty = False

    def get_real(self, vrs: list[int]) -> list[float]:
        if self._dirty:
            self._refresh()
        key = tuple(vrs)
        reader = self._readers.get(key)
        if reader is None:  # the same references come at every step: one reader per batch
            if len(self._readers) > 64:
                self._readers.clear()
            reader = self._readers[key] = self._reader(key)
        return reader(self.values)

    def _reader(self, vrs: tuple[int, ...]) -> Callable[[dict[str, Value]], list]:
        """A function of ``self.values`` returning the values of ``vrs`` as a list of floats.

        The models store their outputs as Python floats (evaluate), so one itemgetter call reads the batch.
        """
        names = [self._names[vr] for vr in vrs]
        real = all(isinstance(self.values[n], float) or self._is_parameter[n] for n in names)
        if not names:
            return lambda values: []
        if len(names) == 1:
            name = names[0]
            return (lambda values: [values[name]]) if real else (lambda values: [float(values[name])])  # type: ignore[arg-type]
        getter = operator.itemgetter(*names)
        if real:
            return lambda values: list(getter(values))
        return lambda values: [float(v) for v in getter(values)]  # type: ignore[arg-type]

    def get_string(self, vrs: list[int]) -> list[str]:
        return [str(self.values[self._names[vr]]) for vr in vrs]

    def get_integer(self, vrs: list[int]) -> list[int]:
        if self._dirty and not all(self._is_parameter[self._names[vr]] for vr in vrs):  # a parameter needs no build
            self._refresh()
        if not self._choices:
            return [int(self.values[self._names[vr]]) for vr in vrs]  # type: ignore[arg-type]
        out = []
        for vr in vrs:
            name = self._names[vr]
            port = self._choices.get(name)
            # an Enumeration: its item's value (0 for a String set that is no item, refused at initialization)
            out.append(int(self.values[name]) if port is None else port.item_value(self.values[name]) or 0)  # type: ignore[arg-type]
        return out

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        if self._dirty:
            self._refresh()
        return [bool(self.values[self._names[vr]]) for vr in vrs]

    def _set(self, vrs: list[int], values: list[Value], cast: type) -> None:
        names, store, is_input = self._names, self.values, self._is_input
        for vr, value in zip(vrs, values, strict=True):
            name = names[vr]
            if is_input[name]:
                store[name] = cast(value)
                self._dirty = True
            elif (is_parameter := self._is_parameter[name]) and not self._initialized:
                if cast is int and name in self._choices:  # an Enumeration's item value
                    item = self._item(name, value)
                    if item is None:
                        continue
                    store[name] = item
                else:
                    store[name] = cast(value)
                self._ready = False  # parameters changed before initialization: build again
                self.refusal = None
            else:  # FMI 2.0 sec 4.2.4: fixed parameters only until initialization ends, outputs never
                what = "a fixed parameter, set only until initialization ends" if is_parameter else "an output"
                self.log(
                    f"{type(self).__name__}: {name} = {value!r} refused: {name} is {what}; it stays {store[name]!r}",
                    Fmi2Status.error,
                )

    def _item(self, name: str, value: Value) -> str | None:
        """The name of the item of Enumeration ``name`` valued ``value``; None (the refusal logged) if none is."""
        port = self._choices[name]
        item = port.item_name(value)
        if item is None:
            self.log(
                f"{type(self).__name__}: {name} = {value!r} refused: {name} is an Enumeration of the items "
                f"{port.allowed_items()}; it stays {self.values[name]!r}",
                Fmi2Status.error,
            )
        return item

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        key = tuple(vrs)
        names = self._writers.get(key, ())
        if names == ():  # first time for this batch: are they all Real inputs?
            if len(self._writers) > 64:
                self._writers.clear()
            batch = tuple(self._names[vr] for vr in key) if all(0 <= vr < len(self._names) for vr in key) else None
            names = self._writers[key] = batch if batch and all(self._is_real_input[n] for n in batch) else None
        if names is not None and len(values) == len(names):  # what _set does for inputs, in one update
            self.values.update(zip(names, map(float, values), strict=False))  # lengths equal: checked above
            self._dirty = True
            return
        self._set(vrs, values, float)  # type: ignore[arg-type]

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._set(vrs, values, int)  # type: ignore[arg-type]

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set(vrs, values, bool)  # type: ignore[arg-type]

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._set(vrs, values, str)  # type: ignore[arg-type]
