"""FMU state of :class:`~.slave.PortSlave` (FMI 2.0 sec 2.1.8): get, set, serialize, deserialize; no pickle.

A state (:class:`SavedState`) holds every port value, the adapter's flags and the model's evolving state
(:meth:`PortSlave.model_state`). In memory (fmi2GetFMUstate / fmi2SetFMUstate) it is a Python object the
FMU made itself; serialized it is the data-only blob of :mod:`.state_format`. Setting a state checks it
against this FMU and the live model (the one built from the state's parameters) and is all or nothing: a
refused state is logged at error level (fmi2Error through the status shim) and the instance keeps its
state, so the next fmi2DoStep continues from it.

pythonfmu 0.7 calls fmi2DeSerializeFMUstate on the FMU's class, not on the instance that was called, so a
refused blob is logged to that instance only when it is the one live instance of the FMU in the process
(the usual host: fmi2Error from fmi2DeSerializeFMUstate). With several instances of one FMU in a process
the refusal cannot be told to the right one: fmi2DeSerializeFMUstate then returns a refused state, which
fmi2SetFMUstate refuses with fmi2Error and the reason, and which serializes to an empty blob (for the same
reason: fmi2SerializeFMUstate too is called on the class).
"""

from __future__ import annotations

import dataclasses
import gc
import math
import weakref
from collections.abc import Callable
from typing import Any

from pythonfmu.enums import Fmi2Status

from . import state_format
from .ports import PARAMETER
from .state_format import StateFormatError

#: The FMU's package (``ts_<model>_<sources hash>`` in an FMU, ``fmus`` in process): its build, in a blob.
BUILD = __name__.split(".")[0]

_LIVE: weakref.WeakKeyDictionary[type, weakref.WeakSet] = weakref.WeakKeyDictionary()


@dataclasses.dataclass
class SavedState:
    """An FMU state: whose (model identifier, build), the port values, the adapter's flags, the model's state.

    ``decoded``: read from a blob, so the model's state is data still to check against the live model.
    ``refusal``: why a blob was refused (the state then holds nothing). ``creator``: the instance that made it.
    """

    owner: tuple[str, str]
    values: dict[str, Any]
    adapter: dict[str, Any]
    model: Any
    decoded: bool = False
    refusal: str | None = None
    creator: Any = None  # weakref.ref to the instance, or None


def _identical(a: Any, b: Any) -> bool:
    """Same type and value, and for floats the same sign of zero (a start value left out of a blob)."""
    if type(a) is not type(b) or a != b:
        return False
    return not isinstance(a, float) or math.copysign(1.0, a) == math.copysign(1.0, b)


def undeclared(hook: Callable[..., object]) -> Callable[..., object]:
    """Mark the adapter's default ``model_state`` (a model that declares no state: its attributes, copied)."""
    hook.undeclared = True  # type: ignore[attr-defined]
    return hook


class FmuStateMixin:
    """The FMU-state calls of :class:`~.slave.PortSlave` (pythonfmu's ``_get_fmu_state`` and the others)."""

    _ADAPTER_STATE = ("_dirty", "_ready", "_initialized", "start_time", "refusal")

    def _track_instance(self) -> None:
        """Count this instance among its FMU's live ones (see the module docstring)."""
        _LIVE.setdefault(type(self), weakref.WeakSet()).add(self)

    @classmethod
    def _only_instance(cls) -> Any:
        """The one live instance of this FMU class, or None if there are several (or none)."""
        live = _LIVE.get(cls, ())
        if len(live) > 1:
            gc.collect()  # freed instances held by a reference cycle (the failure path only)
        return next(iter(live)) if len(live) == 1 else None

    @classmethod
    def _owner(cls) -> tuple[str, str]:
        return cls.__name__, BUILD

    def _get_fmu_state(self) -> SavedState:
        """Every port value, the adapter's flags and the model's evolving state (:meth:`model_state`)."""
        return SavedState(
            self._owner(),
            dict(self.values),
            {k: getattr(self, k) for k in self._ADAPTER_STATE},
            self.model_state() if self._ready else None,
            creator=weakref.ref(self),
        )

    def _set_fmu_state(self, state: SavedState) -> None:
        """Restore ``state``, or log why not (error) and keep the instance's state as it was."""
        name = type(self).__name__
        if not isinstance(state, SavedState):
            problem = f"a {type(state).__name__} is not a state of this FMU"
        elif state.owner != self._owner():
            problem = f"a state of {state.owner[0]} (build {state.owner[1]}) is not one of {name} (build {BUILD})"
        elif state.refusal is not None:
            problem = state.refusal
        elif not state.decoded:  # made by this FMU in memory: restored as it was saved
            problem = self._restore(state)
        else:
            before = self._get_fmu_state()
            try:
                problem = self._restore(state)
            except StateFormatError as exc:
                problem = str(exc)
            except Exception as exc:  # noqa: BLE001 - a model's set_model_state refusing data that passed the checks
                problem = f"the model refused it ({type(exc).__name__}: {exc})"
            if problem is not None:
                self._restore(before)  # its own state: restores
        if problem is not None:
            self.log(f"{name}: fmi2SetFMUstate refused: {problem}; the instance keeps its state", Fmi2Status.error)

    def _restore(self, state: SavedState) -> str | None:
        """Apply ``state``; the reason if the model refuses it (the caller rolls back)."""
        saved, adapter = state.values, state.adapter
        parameters = self._parameters_of
        same = self._ready and parameters(self.values) == parameters(saved)
        self.values.clear()  # keep the dictionary: the registered getters hold it
        self.values.update(saved)
        if (state.model is not None or adapter["_ready"]) and not same:  # built from other parameters: again
            self._ready, self.refusal = False, None
            if not self._ensure_ready():
                return f"the model refuses the state's parameters: {self.refusal}"
        model = self._checked_model(state.model) if state.decoded else state.model
        for k, v in adapter.items():
            setattr(self, k, v)
        if model is not None:
            self.set_model_state(model)
        self._dirty = True
        return None

    def _checked_model(self, model: Any) -> Any:
        """A decoded model state, checked against the live model's own (and its objects made)."""
        if model is None:
            return None
        template = self.model_state()
        if not getattr(type(self).model_state, "undeclared", False):
            state_format.check_shape(model, template)  # a declared state: plain data of fixed structure
            return model
        if not (isinstance(model, dict) and isinstance(template, dict) and set(model) == set(template)):
            raise StateFormatError(f"model: expected the attributes {sorted(template or ())}")
        return state_format.materialize(model, template, BUILD)

    @classmethod
    def _fmu_state_to_bytes(cls, state: SavedState) -> bytes:
        """The blob of ``state``, without the parameters that hold their start values (most of them).

        On failure (a refused state, one over the size limit) the error goes to the state's instance and the
        blob is empty: pythonfmu would make an exception fmi2Fatal.
        """
        try:
            if not isinstance(state, SavedState) or state.owner != cls._owner() or state.refusal is not None:
                raise StateFormatError(
                    state.refusal if isinstance(state, SavedState) and state.refusal else "not a state of this FMU"
                )
            starts = {p.name: p.start for p in cls.PORTS if p.causality == PARAMETER}
            values = {k: v for k, v in state.values.items() if not (k in starts and _identical(v, starts[k]))}
            body = {"values": values, "adapter": state.adapter, "model": state.model}
            return state_format.dumps(cls.__name__, BUILD, body, BUILD)
        except StateFormatError as exc:
            creator = state.creator() if isinstance(state, SavedState) and state.creator else None
            target = creator if creator is not None else cls._only_instance()
            if target is not None:
                target.log(f"{cls.__name__}: fmi2SerializeFMUstate refused: {exc}", Fmi2Status.error)
            return b""

    @classmethod
    def _fmu_state_from_bytes(cls, blob: bytes) -> SavedState:
        """The state of a blob; a refused state (the reason logged, see the module docstring) if it is not one."""
        try:
            return cls.decode_state(blob)
        except StateFormatError as exc:
            reason = f"{exc}"
        except Exception as exc:  # noqa: BLE001 - untrusted bytes: whatever fails is fmi2Error, never fmi2Fatal
            reason = f"the blob is not a state ({type(exc).__name__}: {exc})"
        only = cls._only_instance()
        if only is not None:
            only.log(f"{cls.__name__}: fmi2DeSerializeFMUstate refused: {reason}", Fmi2Status.error)
        return SavedState(cls._owner(), {}, {}, None, refusal=reason)

    @classmethod
    def decode_state(cls, blob: bytes) -> SavedState:
        """The state of a blob of this FMU, its values and flags checked; raises StateFormatError otherwise."""
        state = state_format.loads(bytes(blob), cls.__name__, BUILD)
        starts = {p.name: p.start for p in cls.PORTS if p.causality == PARAMETER}
        values = {**starts, **state["values"]}
        state_format.check_values(values, {p.name: p.kind for p in cls.PORTS})
        state_format.check_adapter(state["adapter"], state["model"] is not None)
        return SavedState(cls._owner(), values, state["adapter"], state["model"], decoded=True)
