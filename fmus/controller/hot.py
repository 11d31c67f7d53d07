"""The controller's hot modules (:mod:`.held_core`, :mod:`.core`, :mod:`.output_core`), loaded to run alike.

The compiled cores cimport the compiled barrier step (they read its C attributes without Python calls), so
they are compiled together or run as Python together: when :mod:`.held_core` runs as Python
(``TAILSITTER_NATIVE=0``, no or a stale extension) the cores run as Python too, for the same reason (recorded
in :data:`fmus.common.native.STATUS`); when a core runs as Python, or its extension refuses the barrier's
(built from another ``held_core.pxd``: Cython checks the size of the type), every one runs as Python.
"""

from __future__ import annotations

from types import ModuleType

from ..common import native

_PACKAGE = __package__ or "fmus.controller"
_CORES = ("core", "output_core")


def _load() -> tuple[ModuleType, ModuleType, ModuleType]:
    barrier = native.load(_PACKAGE, "held_core")
    why = None if native.compiled(barrier) else native.STATUS[f"{_PACKAGE}.held_core"]
    loaded: dict[str, ModuleType] = {}
    for name in _CORES if why is None else ():
        try:
            loaded[name] = native.load(_PACKAGE, name)
        except ValueError as exc:  # "BarrierStep size changed": built against another held_core.pxd
            native.STATUS[f"{_PACKAGE}.{name}"] = f"its extension did not load beside held_core's: {exc}"
        if name not in loaded or not native.compiled(loaded[name]):
            why = f"as {_PACKAGE}.{name}: {native.STATUS[f'{_PACKAGE}.{name}']}"
            break
    if why is None:
        return barrier, loaded["core"], loaded["output_core"]
    (native.LOG.info if why.startswith(native.ENV) else native.LOG.warning)(
        "the controller's hot modules run as Python: %s", why
    )
    for name in ("held_core", *_CORES):
        native.STATUS[f"{_PACKAGE}.{name}"] = why
    python = [native.load_python(_PACKAGE, name) for name in ("held_core", *_CORES)]
    return python[0], python[1], python[2]


held_core, core, output_core = _load()
