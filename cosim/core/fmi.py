"""An FMI 2.0 co-simulation FMU as a :class:`~cosim.core.stepper.Stepper`, on fmpy.

The FMU is read and loaded with fmpy; every call of a step goes to the FMU's C function directly
(fmpy's Python wrapper costs about 10 us per call), with value references and value buffers built once:
one fmi2Get<Kind> per output kind and one fmi2Set<Kind> per bound input kind.

Log messages are filed per instance: every instance gets its own ``fmi2CallbackFunctions`` whose
``componentEnvironment`` is a key into :data:`_ROUTES`, so two instances of the same name in two masters
never see each other's messages. (fmpy's native proxy, which formats the variadic message, keeps one
Python logger per process; it is the same function for every instance here.)
"""

from __future__ import annotations

import ctypes
import hashlib
import itertools
import os
import re
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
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
from .stepper import DISCARD, ERROR, FATAL, STATUS_NAMES, WARNING, CallFailed, Stepper
from .variables import KINDS, Interface, Variable

#: fmi2StatusKind fmi2Terminated (FMI 2.0 section 4.2.3).
_FMI2_TERMINATED = 3
#: The C type of one value of each kind.
_CTYPES = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int, "String": ctypes.c_char_p}

#: componentEnvironment key -> the log of that instance: (status, text) in arrival order.
_ROUTES: dict[int, list[tuple[str, str]]] = {}
_KEYS = itertools.count(1)


def _log_message(env, instance, status, category, message) -> None:  # noqa: ANN001 - a C callback
    log = _ROUTES.get(env or 0)
    if log is None:
        return
    text = message.decode("utf-8", "replace") if message else ""
    log.append((STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status), text))


_LOGGER = fmi2CallbackLoggerTYPE(_log_message)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(_calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(_free)


def logging_callbacks(log: list[tuple[str, str]]) -> fmi2CallbackFunctions:
    """Callbacks for one instance whose messages land in ``log`` as ``(status, text)``.

    Keep the returned structure alive as long as the instance; :func:`forget_callbacks` ends the routing.
    """
    key = next(_KEYS)
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _LOGGER
    callbacks.allocateMemory = _ALLOCATE
    callbacks.freeMemory = _FREE
    callbacks.componentEnvironment = ctypes.c_void_p(key)
    _ROUTES[key] = log
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(callbacks))  # (re)asserts this module's logger behind fmpy's proxy
    except Exception:  # noqa: BLE001 - without the proxy, messages arrive unformatted
        pass
    return callbacks


def forget_callbacks(callbacks: fmi2CallbackFunctions) -> None:
    """Stop routing the messages of an instance freed with these callbacks."""
    _ROUTES.pop(callbacks.componentEnvironment or 0, None)


def read_interface(name: str, path: Path | str) -> tuple[Interface, object]:
    """The interface of an FMI 2.0 co-simulation FMU file, and fmpy's model description (nothing loaded)."""
    path = Path(path)
    if not path.exists():
        raise SystemDescriptionError(f"component {name}: FMU file {path} does not exist (run `tailsitter build`)")
    try:
        md = read_model_description(str(path))
    except Exception as exc:  # noqa: BLE001 - fmpy raises ValidationError, BadZipFile, XML errors
        problems = getattr(exc, "problems", None) or [str(exc)]
        raise SystemDescriptionError(f"component {name}: {path.name} cannot be read: {problems[0]}") from None
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise SystemDescriptionError(f"component {name}: {path.name} is not an FMI 2.0 co-simulation FMU")
    variables, depends = read_variables(md)
    return Interface(name, variables, depends, f"{name} ({path.name})"), md


def read_variables(md) -> tuple[dict[str, Variable], dict[str, frozenset[str]]]:  # noqa: ANN001 - fmpy's type
    """The variables of an fmpy model description and each output's direct-feedthrough inputs.

    An output the ``<Outputs>`` section does not list, or lists without ``dependencies``, depends on every
    input (FMI 2.0 section 2.2.8: the conservative reading), so the Gauss-Seidel order never skips a link.
    """
    variables: dict[str, Variable] = {}
    for v in md.modelVariables:
        declared = v.declaredType
        unit = v.unit or (declared.unit if declared is not None else None) or ""
        items = tuple((i.name, int(i.value)) for i in declared.items) if declared is not None and declared.items else ()
        variables[v.name] = Variable(
            v.name,
            v.valueReference,
            v.type,
            v.causality,
            v.variability or "continuous",
            unit,
            v.description or "",
            None if v.start is None else str(v.start),
            declared.name if declared is not None else None,
            items,
        )
    inputs = frozenset(n for n, v in variables.items() if v.causality == "input")
    listed = {}
    for unknown in md.outputs:
        deps = unknown.dependencies
        listed[unknown.variable.name] = inputs if deps is None else frozenset(d.name for d in deps if d.name in inputs)
    depends = {n: listed.get(n, inputs) for n, v in variables.items() if v.causality == "output"}
    return variables, depends


class FmiStepper(Stepper):
    """One FMI 2.0 co-simulation FMU in the kernel.

    ``fn`` holds the FMU's C functions by FMI name; every call after instantiation goes through it (a
    test may wrap its entries to see every call). ``log`` is this instance's log, ``(status, text)``.
    """

    def __init__(self, name: str, path: Path | str, unpack_dir: Path | str) -> None:
        self.path = Path(path)
        interface, self.model_description = read_interface(name, self.path)
        self._declare(interface)
        self.log: list[tuple[str, str]] = []
        folder = unpack_folder(unpack_dir, name)
        try:
            self._unzip = extract(str(self.path), unzipdir=str(folder))
        except Exception as exc:  # noqa: BLE001 - fmpy raises a plain Exception for an illegal member path
            raise SystemDescriptionError(f"component {name}: {self.path.name} cannot be unpacked: {exc}") from None
        self.fmu: FMU2Slave | None = None
        self.instantiated = False
        self.initialized = False  # left initialization mode
        # Output buffers: one ctypes array per kind, value references in `outputs` order.
        self._out_vr = {k: _vr_array(vs) for k, vs in self.out_vars.items()}
        self._out_buf = {k: (_CTYPES[k] * len(vs))() for k, vs in self.out_vars.items()}
        self.out["Real"] = np.ctypeslib.as_array(self._out_buf["Real"]) if self.out_vars["Real"] else np.zeros(0)
        self._out_kinds = tuple(k for k in KINDS if self.out_vars[k])
        self._in_kinds: tuple[str, ...] = ()
        self.fn: dict[str, Callable[..., int]] = {}

    def bind(self, inputs: list[Variable]) -> None:  # type: ignore[override]
        super().bind(inputs)
        self._in_vr = {k: _vr_array(vs) for k, vs in self.in_vars.items()}
        self._in_buf = {k: (_CTYPES[k] * len(vs))() for k, vs in self.in_vars.items()}
        if self.in_vars["Real"]:
            self.inp["Real"] = np.ctypeslib.as_array(self._in_buf["Real"])
        self._in_kinds = tuple(k for k in KINDS if self.in_vars[k])

    # ------------------------------------------------------------------ errors
    def last_error(self) -> str:
        """The FMU's own explanation of its last failure, from its log.

        A model's own error message is preferred to pythonfmu's generic "Fatal py exception
        encountered" wrapper that may follow it.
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

    def _check(self, call: str, status: int) -> None:
        """Raise :class:`CallFailed` for a status above fmi2Warning, remembering what the state allows."""
        if status <= WARNING:
            return
        if status >= FATAL:
            self.failed = "fatal"
        elif status == ERROR and self.failed is None:
            self.failed = "error"
        raise CallFailed(self.name, call, status, self.last_error())

    def fail(self, what: str, exc: Exception) -> FmuError:
        """An FmuError naming this component, the call and the FMU's own message."""
        if isinstance(exc, CallFailed):
            msg = exc.message
        else:
            self.failed = self.failed or "fatal"
            msg = self.last_error()
        detail = f": {msg}" if msg else f" ({exc})"
        return FmuError(f"{self.describe()} {what} failed{detail}")

    # --------------------------------------------------------------- lifecycle
    def instantiate(self) -> None:
        md = self.model_description
        self.log.clear()
        self.failed = None
        self.initialized = False
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self._unzip,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self._callbacks = logging_callbacks(self.log)
        try:
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:  # noqa: BLE001 - fmpy raises a plain Exception on a NULL instance
            self.failed = "fatal"  # nothing more may be called; the library stays loaded, as after fmi2Fatal
            forget_callbacks(self._callbacks)
            self.fmu = None
            raise self.fail("instantiation", exc) from None
        self.instantiated = True
        self.fn = self._load_functions()
        self._component = self.fmu.component
        self._do_step = self.fn["fmi2DoStep"]
        self._getters = [
            (k, self.fn[f"fmi2Get{k}"], self._out_vr[k], len(self._out_vr[k]), self._out_buf[k])
            for k in self._out_kinds
        ]
        self._setters = [
            (k, self.fn[f"fmi2Set{k}"], self._in_vr[k], len(self._in_vr[k]), self._in_buf[k]) for k in self._in_kinds
        ]

    def _load_functions(self) -> dict[str, Callable[..., int]]:
        """The FMU's C functions by FMI name (fmpy's ctypes objects, argument types set; fmpy is pinned)."""
        assert self.fmu is not None
        return dict(self.fmu._functions)  # noqa: SLF001

    def _call(self, name: str, *args: object) -> None:
        self._check(name, self.fn[name](self._component, *args))

    def set_value(self, var: Variable, value: float | int | bool | str) -> None:
        vr = (ctypes.c_uint * 1)(var.vr)
        if var.kind == "String":
            data = str(value).encode("utf-8")
            if b"\0" in data:
                raise SystemDescriptionError(f"{self.name}.{var.name}: a String cannot contain a NUL character")
            buf = (ctypes.c_char_p * 1)(data)
        else:
            buf = (_CTYPES[var.kind] * 1)(value)  # type: ignore[arg-type]
        try:
            self._call(f"fmi2Set{var.kind}", vr, 1, buf)
        except CallFailed as exc:
            raise self.fail(f"setting {var.name} = {value!r}", exc) from None

    def setup_experiment(self, start_time: float, stop_time: float) -> None:
        self._call("fmi2SetupExperiment", 0, 0.0, float(start_time), 1, float(stop_time))

    def enter_initialization(self) -> None:
        self._call("fmi2EnterInitializationMode")

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode")
        self.initialized = True

    def do_step(self, t: float, h: float) -> bool:
        status = self._do_step(self._component, t, h, 1)
        if status <= WARNING:
            return True
        if status == DISCARD and self._terminated():
            return False
        self._check("fmi2DoStep", status)
        return True  # pragma: no cover - _check raised

    def _terminated(self) -> bool:
        """fmi2GetBooleanStatus(fmi2Terminated) after a discarded step: does the FMU ask to end there?"""
        flag = ctypes.c_int(0)
        n = len(self.log)
        status = self.fn["fmi2GetBooleanStatus"](self._component, _FMI2_TERMINATED, ctypes.byref(flag))
        if status > WARNING:  # the inquiry is optional (pythonfmu does not offer it): a plain refusal
            del self.log[n:]  # keep the model's own reason as the last message
            return False
        return bool(flag.value)

    def read_outputs(self) -> None:
        comp, out = self._component, self.out
        for kind, get, vr, nvr, buf in self._getters:
            status = get(comp, vr, nvr, buf)
            if status > WARNING:
                self._check(f"fmi2Get{kind}", status)
            if kind == "String":
                out[kind][:] = [b.decode("utf-8", "replace") if b is not None else "" for b in buf]
            elif kind == "Integer":
                out[kind][:] = list(buf)
            elif kind == "Boolean":
                out[kind][:] = [bool(b) for b in buf]

    def write_inputs(self) -> None:
        comp, inp = self._component, self.inp
        for kind, set_, vr, nvr, buf in self._setters:
            if kind == "String":
                buf[:] = [str(s).encode("utf-8") for s in inp[kind]]
            elif kind != "Real":
                buf[:] = [int(b) for b in inp[kind]]
            status = set_(comp, vr, nvr, buf)
            if status > WARNING:
                self._check(f"fmi2Set{kind}", status)

    def close(self) -> None:
        """Terminate and free, as far as the FMI state machine allows after a failure.

        After fmi2Fatal nothing may be called (pythonfmu would crash); after fmi2Error only
        fmi2FreeInstance; fmi2Terminate is not allowed in initialization mode.
        """
        if not self.instantiated or self.fmu is None:
            return
        self.instantiated = False
        fmu, self.fmu = self.fmu, None
        if self.failed == "fatal":  # the library stays loaded: unloading it may run the dead instance's code
            forget_callbacks(self._callbacks)
            return
        if self.failed is None and self.initialized:
            try:
                self._call("fmi2Terminate")
            except CallFailed:
                pass
        if self.failed != "fatal":
            self.fn["fmi2FreeInstance"](self._component)
            fmu.freeLibrary()
            _forget_resources_path(Path(self._unzip) / "resources")
        forget_callbacks(self._callbacks)


def unpack_folder(parent: Path | str, name: str) -> Path:
    """The folder inside ``parent`` that component ``name``'s FMU is unpacked into.

    ``name`` is untrusted (a system file's key; a :class:`~cosim.core.system.System` built in Python is not
    checked): only its ``[A-Za-z0-9_]`` characters are kept, and a digest of the whole name keeps two names
    apart that keep the same ones. The folder is checked to be a child of ``parent`` (``../../x`` is not).
    """
    parent = Path(parent).resolve()
    safe = re.sub(r"[^A-Za-z0-9_]", "_", name)[:64]
    if safe != name or not safe:
        safe = f"{safe}_{hashlib.sha256(name.encode('utf-8', 'surrogatepass')).hexdigest()[:12]}"
    folder = (parent / safe).resolve()
    if folder.parent != parent:  # not an assert: it must hold under python -O too
        raise SystemDescriptionError(f"component {name!r}: its unpack folder {folder} is not inside {parent}")
    return folder


def _forget_resources_path(resources: Path) -> None:
    """Take a freed instance's resources folder off ``sys.path``, where pythonfmu put it.

    A pythonfmu FMU inserts its resources folder first on ``sys.path`` at every instantiation, to import its
    model, and never removes it: every master run added one entry per FMU, at the front of the path that every
    later import in the process searches, for folders deleted with the run. The folder is this master's own
    extraction, so an entry equal to it is pythonfmu's; one goes per freed instance.
    """
    target = os.path.normpath(resources)
    for i, entry in enumerate(sys.path):
        if isinstance(entry, str) and os.path.normpath(entry) == target:
            del sys.path[i]
            return


def _vr_array(variables: tuple[Variable, ...]) -> ctypes.Array:
    return (ctypes.c_uint * len(variables))(*[v.vr for v in variables])
