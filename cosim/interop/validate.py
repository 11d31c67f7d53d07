"""``tailsitter validate``: three independent checks of every FMU, in one table.

For each FMU: fmpy's validation (``fmpy.validation.validate_fmu``: schema, variables, model
structure), ``fmutool -check`` of fmu-manipulation-toolbox (FMI 2.0 XSD and its semantic checks, run
as the tool, in a subprocess) and a simulation of the FMU alone in ``fmpy.simulate_fmu`` (inputs and
parameters at their start values, its default step, :data:`STOP_TIME` seconds by default) that must
complete with finite outputs.
"""

from __future__ import annotations

import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .tools import tool_command

#: Columns of the table.
CHECKS = ("fmpy validate", "fmutool -check", "simulate alone")
#: Default horizon of the simulation alone [s]. MRACController alone, its inputs held at their start
#: values, leaves its constraint set at 0.21 s (with K_hat(t0) = 0 nothing holds the weight, so (58)
#: commands theta_cmd = atan2(0, 0) = 0, docs/design.md section 6) and says so with fmi2Discard: the model's answer,
#: not a defect of the FMU; 0.1 s stays clear of it.
STOP_TIME = 0.1


@dataclass
class FmuCheck:
    """The outcome of every check of one FMU: ``problems[check]`` is empty when it passed."""

    path: Path
    problems: dict[str, list[str]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not any(self.problems.values())


def fmutool_command() -> list[str]:
    """The ``fmutool`` of this interpreter's environment (or the one on PATH)."""
    return tool_command("fmutool")


def check_fmpy(path: Path) -> list[str]:
    from fmpy.validation import validate_fmu

    return [str(p) for p in validate_fmu(str(path))]


def check_fmutool(path: Path) -> list[str]:
    proc = subprocess.run(
        [*fmutool_command(), "-input", str(path), "-check"], capture_output=True, text=True, timeout=120
    )
    text = proc.stdout + proc.stderr
    problems = [line.strip() for line in text.splitlines() if line.startswith(("ERROR", "CRITICAL"))]
    if proc.returncode != 0 and not problems:
        problems = [f"fmutool exited with {proc.returncode}: {text.strip().splitlines()[-1:]}"]
    if proc.returncode == 0 and "compliant with FMI-2.0" not in text:
        problems.append("fmutool did not report compliance with FMI-2.0")
    return problems


def check_simulation(path: Path, stop_time: float = STOP_TIME) -> list[str]:
    from fmpy import read_model_description, simulate_fmu

    md = read_model_description(str(path))
    step = md.defaultExperiment.stepSize if md.defaultExperiment and md.defaultExperiment.stepSize else 0.01
    try:
        rows = simulate_fmu(str(path), stop_time=stop_time, output_interval=float(step), fmi_type="CoSimulation")
    except Exception as exc:  # noqa: BLE001 - fmpy raises FMICallException and others
        return [f"the simulation failed: {exc}"]
    names = [n for n in rows.dtype.names if n != "time"]
    bad = [n for n in names if not np.all(np.isfinite(rows[n].astype(float)))]
    problems = [f"{n} is not finite" for n in bad]
    if not len(rows) or abs(float(rows["time"][-1]) - stop_time) > 1e-9:
        problems.append(f"the simulation did not reach {stop_time} s")
    return problems


def validate_fmus(paths: list[Path], stop_time: float = STOP_TIME) -> list[FmuCheck]:
    """Run every check on every FMU."""
    results = []
    for path in paths:
        check = FmuCheck(Path(path))
        check.problems["fmpy validate"] = check_fmpy(path)
        check.problems["fmutool -check"] = check_fmutool(path)
        check.problems["simulate alone"] = check_simulation(path, stop_time)
        results.append(check)
    return results


def table(results: list[FmuCheck]) -> str:
    """One line per FMU and check, then every problem in full."""
    width = max([len("FMU")] + [len(r.path.name) for r in results])
    lines = [f"{'FMU':<{width}}  " + "  ".join(f"{c:<16}" for c in CHECKS)]
    for r in results:
        cells = ["ok" if not r.problems.get(c) else f"{len(r.problems[c])} problem(s)" for c in CHECKS]
        lines.append(f"{r.path.name:<{width}}  " + "  ".join(f"{c:<16}" for c in cells))
    for r in results:
        for c in CHECKS:
            for p in r.problems.get(c, []):
                lines.append(f"{r.path.name}: {c}: {p}")
    bad = sum(not r.ok for r in results)
    lines.append(f"{len(results)} FMU(s), {bad} with problems" if bad else f"{len(results)} FMU(s), no problem found")
    return "\n".join(lines)
