"""One FMU instance in the master: its variables, batched value transfer and log."""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi2 import calloc as _calloc
from fmpy.fmi2 import free as _free

from .errors import FmuError, SystemDescriptionError

_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


@dataclass(frozen=True)
class Variable:
    """What the master needs to know of one model variable."""

    name: str
    vr: int
    type: str
    causality: str
    variability: str
    unit: str
    description: str
    start: str | None


#: Log of every live component, by instance name. fmpy's native logger proxy (which formats the
#: variadic message) keeps one Python logger for the whole process, so one logger serves every FMU
#: and files each message under the instance name the FMU reports.
_LOGS: dict[str, list[tuple[str, str]]] = {}
_CALLBACKS: list[fmi2CallbackFunctions] = []


def _log_message(env, instance, status, category, message) -> None:  # noqa: ANN001
    name = instance.decode("utf-8", "replace") if instance else ""
    text = message.decode("utf-8", "replace") if message else ""
    label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
    _LOGS.setdefault(name, []).append((label, text))


def _shared_callbacks() -> fmi2CallbackFunctions:
    if not _CALLBACKS:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_log_message)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(callbacks))
        except Exception:  # noqa: BLE001 - without the proxy, messages arrive unformatted
            pass
        _CALLBACKS.append(callbacks)
    return _CALLBACKS[0]


class Component:
    """An instantiated FMI 2.0 co-simulation FMU with prebuilt value-reference buffers."""

    def __init__(self, name: str, path: Path, unpack_dir: Path) -> None:
        self.name = name
        self.path = Path(path)
        if not self.path.exists():
            raise SystemDescriptionError(
                f"component {name}: FMU file {self.path} does not exist (run `tailsitter build`)"
            )
        try:
            md = read_model_description(str(self.path))
        except Exception as exc:  # noqa: BLE001 - fmpy raises ValidationError, BadZipFile, XML errors
            problems = getattr(exc, "problems", None) or [str(exc)]
            raise SystemDescriptionError(f"component {name}: {self.path.name} cannot be read: {problems[0]}") from None
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise SystemDescriptionError(f"component {name}: {self.path.name} is not an FMI 2.0 co-simulation FMU")
        self.model_description = md
        self.variables: dict[str, Variable] = {}
        for v in md.modelVariables:
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
            self.variables[v.name] = Variable(
                v.name, v.valueReference, v.type, v.causality, v.variability, unit, v.description or "", v.start
            )
        self.outputs = [v for v in self.variables.values() if v.causality == "output" and v.type == "Real"]
        self.inputs = {v.name: v for v in self.variables.values() if v.causality == "input"}
        # Direct feedthrough: output name -> names of the inputs it depends on (None: all of them).
        self.depends: dict[str, set[str]] = {}
        for unknown in md.outputs:
            if unknown.dependencies is None:
                self.depends[unknown.variable.name] = set(self.inputs)
            else:
                self.depends[unknown.variable.name] = {d.name for d in unknown.dependencies if d.name in self.inputs}
        self.feedthrough_inputs = set().union(*self.depends.values()) if self.depends else set()
        self.log: list[tuple[str, str]] = []
        self._unzip = extract(str(self.path), unzipdir=str(unpack_dir / name))
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self._unzip,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        _LOGS[name] = self.log
        # The C functions themselves, for the calls of every step: fmpy's wrapper (_call, which also raises
        # FMICallException above fmi2Warning) costs about 10 us per call in Python, the ctypes call itself ~1 us.
        raw = self.fmu._functions
        self._do_step, self._get_real, self._set_real = raw["fmi2DoStep"], raw["fmi2GetReal"], raw["fmi2SetReal"]
        self._callbacks = _shared_callbacks()
        self.out_vr = (ctypes.c_uint * len(self.outputs))(*[v.vr for v in self.outputs])
        self.out_buf = (ctypes.c_double * len(self.outputs))()
        self.out_values = np.ctypeslib.as_array(self.out_buf) if self.outputs else np.zeros(0)
        self.instantiated = False
        self.failed: str | None = None
        self.initialized = False  # left initialization mode

    # ------------------------------------------------------------------ logging
    def last_error(self) -> str:
        """The FMU's own explanation of its last failure, from its log.

        A model's own error message is preferred to pythonfmu's generic
        "Fatal py exception encountered" wrapper that may follow it.
        """
        wrapper = ""
        for status, text in reversed(self.log):
            if status not in ("error", "fatal", "discard"):
                continue
            text = text.strip()
            if text.startswith("Fatal py exception"):
                last = text.splitlines()[-1] if text else ""
                wrapper = wrapper or ("" if last == "unknown error" else last)
                continue
            return text.splitlines()[-1] if text else text
        return wrapper

    def mark_failed(self, exc: Exception) -> None:
        """Remember that a call failed: after fmi2Error only freeInstance may follow, after fmi2Fatal nothing."""
        status = getattr(exc, "status", 4)
        if status >= 4:
            self.failed = "fatal"
        elif status == 3 and self.failed is None:
            self.failed = "error"

    def fail(self, what: str, exc: Exception) -> FmuError:
        """An FmuError naming this component, the call and the FMU's own message."""
        self.mark_failed(exc)
        msg = self.last_error()
        detail = f": {msg}" if msg else f" ({exc})"
        return FmuError(f"{self.name} ({self.path.name}) {what} failed{detail}")

    # --------------------------------------------------------------- lifecycle
    def instantiate(self) -> None:
        try:
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:  # noqa: BLE001
            raise self.fail("instantiation", exc) from None
        self.instantiated = True

    def variable(self, name: str) -> Variable:
        try:
            return self.variables[name]
        except KeyError:
            close = [n for n in self.variables if n.lower() == name.lower() or n.startswith(name)]
            hint = f" (did you mean {', '.join(close[:5])}?)" if close else ""
            raise SystemDescriptionError(f"{self.name} ({self.path.name}) has no variable {name!r}{hint}") from None

    def set_value(self, name: str, value: float | str | int | bool) -> None:
        """Set one parameter or input, converting ``value`` to the variable's type."""
        v = self.variable(name)
        if v.causality not in ("parameter", "input"):
            raise SystemDescriptionError(f"{self.name}.{name} is an {v.causality}, not a parameter or input")
        try:
            if v.type == "Real":
                self.fmu.setReal([v.vr], [float(value)])
            elif v.type == "Integer":
                self.fmu.setInteger([v.vr], [int(value)])
            elif v.type == "Boolean":
                flag = value if isinstance(value, bool) else str(value).strip().lower() in ("1", "true", "yes")
                self.fmu.setBoolean([v.vr], [flag])
            else:
                self.fmu.setString([v.vr], [str(value)])
        except ValueError:
            raise SystemDescriptionError(f"{self.name}.{name} is {v.type}; {value!r} is not a {v.type}") from None
        except Exception as exc:  # noqa: BLE001
            raise self.fail(f"setting {name} = {value!r}", exc) from None

    def do_step(self, t: float, h: float) -> None:
        """fmi2DoStep(t, h) (noSetFMUStatePriorToCurrentPoint = fmi2True); FMICallException above fmi2Warning."""
        status = self._do_step(self.fmu.component, t, h, 1)
        if status > 1:
            raise FMICallException(function="fmi2DoStep", status=status)

    def read_outputs(self) -> np.ndarray:
        """Read every Real output with one fmi2GetReal call (values land in ``out_values``)."""
        if self.outputs:
            status = self._get_real(self.fmu.component, self.out_vr, len(self.outputs), self.out_buf)
            if status > 1:
                raise FMICallException(function="fmi2GetReal", status=status)
        return self.out_values

    def free(self) -> None:
        """Terminate and free the instance, as far as the FMI state machine allows after a failure."""
        if not self.instantiated:
            return
        self.instantiated = False
        if self.failed == "fatal":
            return  # fmi2Fatal: the FMU may not be called again (pythonfmu crashes if it is)
        if self.failed is None and self.initialized:  # fmi2Terminate is not allowed in initialization mode
            try:
                self.fmu.terminate()
            except Exception:  # noqa: BLE001 - terminating a failed FMU may fail too
                pass
        try:
            self.fmu.freeInstance()
        except Exception:  # noqa: BLE001
            pass


class InputBatch:
    """The connected Real inputs of one component, written with one fmi2SetReal call."""

    def __init__(self, component: Component, names: list[str]) -> None:
        self.component = component
        self.names = names
        self.vr = (ctypes.c_uint * len(names))(*[component.inputs[n].vr for n in names])
        self.buf = (ctypes.c_double * len(names))()
        self.values = np.ctypeslib.as_array(self.buf) if names else np.zeros(0)

    def write(self) -> None:
        if self.names:
            c = self.component
            status = c._set_real(c.fmu.component, self.vr, len(self.names), self.buf)
            if status > 1:
                raise FMICallException(function="fmi2SetReal", status=status)
