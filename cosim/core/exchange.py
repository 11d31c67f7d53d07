"""The exchange of one run as flat lists of calls: Gauss-Seidel propagation and the Jacobi exchange.

:class:`Exchange` compiles the routes of :mod:`.plan` once the units' buffers are fixed (initialization mode) into
lists of calls, in the kernel's order (docs/design.md section 1.4): the units' own bound ``read_outputs`` and
``write_inputs`` and one copy per route. A Real route between runs of consecutive slots copies one view of the
source's ``out`` into one view of the destination's ``inp`` (``dst[:] = src``, a call made in C); any other Real
route is one fancy-index copy; a route of another kind copies element by element. Running a list is one loop over
its calls: no lookup, no test and no object made per step.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import partial

import numpy as np

from .plan import Route
from .stepper import Stepper

Call = Callable[[], None]
_ALL = slice(None)


def _span(index: np.ndarray) -> slice | None:
    """``index`` as a slice if it is a run of consecutive increasing integers, else None."""
    if index.size == 0:
        return None
    first = int(index[0])
    if np.array_equal(index, np.arange(first, first + index.size)):
        return slice(first, first + index.size)
    return None


def _fancy(dst: np.ndarray, dst_idx: np.ndarray, src: np.ndarray, src_idx: np.ndarray) -> None:
    dst[dst_idx] = src[src_idx]


def _each(dst: list, src: list, pairs: tuple[tuple[int, int], ...]) -> None:
    for d, s in pairs:
        dst[d] = src[s]


def copy_call(route: Route, units: Mapping[str, Stepper], dst: Stepper) -> Call:
    """The call that copies ``route``'s values: ``dst.inp[kind][dst_idx] = units[src].out[kind][src_idx]``."""
    src, buf = units[route.src].out[route.kind], dst.inp[route.kind]
    if route.kind != "Real":
        pairs = tuple(zip(route.dst_idx.tolist(), route.src_idx.tolist(), strict=True))
        return partial(_each, buf, src, pairs)
    into, out_of = _span(route.dst_idx), _span(route.src_idx)
    if into is not None and out_of is not None:
        return partial(buf[into].__setitem__, _ALL, src[out_of])  # type: ignore[index]
    return partial(_fancy, buf, route.dst_idx, src, route.src_idx)


class Exchange:
    """The calls that make the outputs consistent at a communication point, for the units as they are now.

    Args:
        units: Name -> unit.
        order: The evaluation order.
        routes: Unit name -> the routes into it (:func:`~cosim.core.plan.routes_into`).
        write_early: Unit name -> whether its inputs are written before its outputs are read in Gauss-Seidel
            order (it has inputs from no later unit, or a direct-feedthrough input from an earlier one).
        late: The units with inputs from later units, in order: written once those are fresh.

    Attributes:
        gauss_seidel: The Gauss-Seidel propagation (:mod:`cosim.core.kernel`).
        jacobi: Every output read, then every input written (``after_exchange``: outputs read again).
    """

    def __init__(
        self,
        units: Mapping[str, Stepper],
        order: Sequence[str],
        routes: Mapping[str, Sequence[Route]],
        write_early: Mapping[str, bool],
        late: Sequence[str],
        after_exchange: bool = False,
    ) -> None:
        self.gauss_seidel: list[Call] = []
        for n in order:
            unit = units[n]
            self.gauss_seidel += [copy_call(r, units, unit) for r in routes[n] if r.early]
            if write_early[n]:
                self.gauss_seidel.append(unit.write_inputs)
            self.gauss_seidel.append(unit.read_outputs)
        for n in late:
            unit = units[n]
            self.gauss_seidel += [copy_call(r, units, unit) for r in routes[n] if not r.early]
            self.gauss_seidel.append(unit.write_inputs)
        reads = [units[n].read_outputs for n in order]
        self.jacobi: list[Call] = list(reads)
        for n in order:
            unit = units[n]
            self.jacobi += [copy_call(r, units, unit) for r in routes[n]]
            self.jacobi.append(unit.write_inputs)
        if after_exchange:
            self.jacobi += reads


def run_calls(calls: Sequence[Call]) -> None:
    """Make each call in turn."""
    for call in calls:
        call()
