"""The benchmark: the suite, its floor, the FMI floor, the peers, one run per process."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path


def fmus_or_build(fmu_dir: Path | str | None, work: Path, log: Callable[[str], None] | None = None) -> Path:
    """``fmu_dir`` if given; else this work tree's FMUs, built into ``work / "fmus"`` (fmus.packaging.build_all)."""
    if fmu_dir is not None:
        return Path(fmu_dir)
    from fmus.packaging import build_all

    out = work / "fmus"
    if log is not None:
        log(f"building the FMUs of this work tree into {out}")
    build_all(out)
    return out
