"""Building the FMUs: staging the sources under unique names, pythonfmu, complete model descriptions.

The names below are imported on first use, so that :mod:`fmus.packaging.native` (which setup.py runs at
install, where pythonfmu may not be installed yet) imports nothing but the standard library.
"""

from __future__ import annotations

import importlib
from typing import Any

_FROM = {
    "BuildError": "build",
    "build_all": "build",
    "build_fmu": "build",
    "validate": "build",
    "CATALOG": "catalog",
    "FmuSpec": "catalog",
    "find": "catalog",
}

__all__ = ["CATALOG", "BuildError", "FmuSpec", "build_all", "build_fmu", "find", "validate"]


def __getattr__(name: str) -> Any:
    if name not in _FROM:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_FROM[name]}", __name__), name)
