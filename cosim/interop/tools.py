"""Command-line tools of the environment the project runs in (fmu-manipulation-toolbox's fmutool, fmucontainer)."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from ..core.errors import TailsitterError


def tool_command(name: str, package: str = "fmu-manipulation-toolbox") -> list[str]:
    """The command ``name`` of this interpreter's environment (or the one on PATH); a one-line error if absent."""
    exe = Path(sys.executable).parent / name
    found = str(exe) if exe.exists() else shutil.which(name)
    if not found:
        raise TailsitterError(f"{name} ({package}) is not installed")
    return [found]
