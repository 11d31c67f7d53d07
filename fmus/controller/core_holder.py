"""What the state- and output-tracking controllers share about the hot core they hold (:mod:`.hot`).

A controller builds its core once from ``_classes`` (barrier step, core), ``_core_args``, ``_barrier_args`` and
a work buffer of ``_points`` stage points; :attr:`CoreHolder._matrices` records the step lengths whose
transitions the core holds. The core's C storage does not pickle, so a deep copy builds a core of its own and
assigns it the original's state.
"""

from __future__ import annotations

import copy
from array import array
from typing import Any


class Transitions(dict):
    """The step lengths installed in the core (h -> n substeps); clear() empties the core's cache too."""

    def __init__(self, core_: object) -> None:
        super().__init__()
        self._core = core_

    def clear(self) -> None:
        super().clear()
        self._core.forget()  # type: ignore[attr-defined]


class CoreHolder:
    """The core's construction and deep copy; a subclass sets the attributes above and :meth:`_work`."""

    _classes: tuple[Any, Any]
    _core_args: tuple[Any, ...]
    _barrier_args: tuple[Any, ...]
    _points: int
    core: Any
    _matrices: Transitions
    _inp: array
    _out: array

    def _work(self, points: int) -> array:
        """The barrier step's work buffer for ``points`` stage points."""
        raise NotImplementedError

    def _new_core(self) -> Any:
        """A core (and its barrier step) of the classes this controller was built with, compiled or Python."""
        barrier_class, core_class = self._classes
        return core_class(*self._core_args, barrier_class(*self._barrier_args, self._work(self._points)))

    def _hold_core(self) -> None:
        """Build :attr:`core` and its record of installed step lengths."""
        self.core = self._new_core()
        self._matrices = Transitions(self.core)

    def __deepcopy__(self, memo: dict) -> Any:
        """A copy with its own core in the same state (the core's C storage does not pickle)."""
        new = object.__new__(type(self))
        memo[id(self)] = new
        skip = ("core", "_matrices", "_inp", "_out")
        new.__dict__.update({k: copy.deepcopy(v, memo) for k, v in self.__dict__.items() if k not in skip})
        new._hold_core()
        new.core.assign(self.core)
        new._matrices.update(self._matrices)
        new._inp, new._out = array("d", self._inp), array("d", self._out)
        return new
