"""The controller's hot modules (:mod:`.held_core`, :mod:`.core`), loaded so that both run the same way.

The compiled core cimports the compiled barrier step (reads its C attributes without Python calls), so the two
are compiled together or run as Python together: when :mod:`.held_core` runs as Python (``TAILSITTER_NATIVE=0``,
no or a stale extension), :mod:`.core` runs as Python too, for the same reason (recorded in
:data:`fmus.common.native.STATUS`); when :mod:`.core` runs as Python or its extension refuses the barrier's
(built from another ``held_core.pxd``: Cython checks the size of the type), both run as Python.
"""

from __future__ import annotations

from ..common import native

_BARRIER, _CORE = f"{__package__}.held_core", f"{__package__}.core"

held_core = native.load(__package__, "held_core")
core = None
if native.compiled(held_core):
    try:
        core = native.load(__package__, "core")
    except ValueError as exc:  # "BarrierStep size changed": built against another held_core.pxd
        native.STATUS[_CORE] = f"its extension did not load beside held_core's: {exc}"
        native.LOG.warning("%s runs as Python: %s", _CORE, native.STATUS[_CORE])
    if core is None or not native.compiled(core):  # a Python core reads attributes only a Python barrier has
        native.STATUS[_BARRIER] = f"as {_CORE}: {native.STATUS[_CORE]}"
        held_core = native.load_python(__package__, "held_core")
else:  # the compiled core would not load beside a Python barrier step
    native.STATUS[_CORE] = native.STATUS[_BARRIER]
if core is None:
    core = native.load_python(__package__, "core")
