"""``tailsitter container``: the whole closed loop as one FMI 2.0 co-simulation FMU.

Built with ``fmucontainer`` (fmu-manipulation-toolbox) from a JSON assembly written here: one
embedded FMU per component (instance names are the component names), every connection as a link,
the parameter values as start values of the embedded FMUs, and as container outputs the reference
trajectory, the thrusts and the plant's states, and the wind and the motors' thrusts when the loop has
them (by their port names: ``x_user``, ``T_upper``, ``x``, ...; ``<component>_<port>`` if two components
share a port name, as the allocator's and the motors' thrusts do).

The container steps its FMUs in parallel mode: all of them step, then all outputs are read and the
inputs are set before the next step: the project's Jacobi coupling with ``propagate``
initialization, to the bit (tested). Its sequential mode is not the project's Gauss-Seidel (there
each FMU would integrate over [t_k, t_k + h] with the inputs of t_k + h already set), so it is not
offered.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from pathlib import Path

from fmus.allocator.ports import THRUSTS
from fmus.plant.dynamics import STATE_NAMES
from fmus.reference.ports import OUTPUTS as REFERENCE_OUTPUTS

from ..core.errors import TailsitterError
from ..core.system import System, fmu_path
from .bundle import pack_trajectories
from .ssp import read_components, resolve_connections
from .tools import tool_command

#: Outputs of the container, as (component, port), when the components exist: the reference trajectory,
#: the thrusts the allocator realizes (63), (64) and the plant's state.
DEFAULT_OUTPUTS: tuple[tuple[str, str], ...] = (
    *(("reference", p.name) for p in REFERENCE_OUTPUTS),
    *(("allocator", p.name) for p in THRUSTS),
    *(("plant", name) for name in STATE_NAMES),
)
#: ... and, with the optional components of the loop (docs/design.md section 10), the wind and the realized
#: thrusts.
OPTIONAL_OUTPUTS: tuple[tuple[str, str], ...] = (
    ("wind", "w_x"),
    ("wind", "w_z"),
    *(("motors", p.name) for p in THRUSTS),
)


class ContainerError(TailsitterError):
    """fmucontainer failed, or the system cannot be described to it."""


def fmucontainer_command() -> list[str]:
    """The ``fmucontainer`` of this interpreter's environment (or the one on PATH)."""
    return tool_command("fmucontainer")


def output_names(outputs: list[tuple[str, str]]) -> dict[tuple[str, str], str]:
    """Container port names: the port name, or ``<component>_<port>`` where two components share it."""
    ports = [p for _, p in outputs]
    return {(c, p): p if ports.count(p) == 1 else f"{c}_{p}" for c, p in outputs}


def assembly(
    system: System,
    fmu_dir: Path | str,
    step: float,
    outputs: list[tuple[str, str]] | None = None,
    name: str = "loop.fmu",
) -> dict:
    """The fmucontainer JSON description of ``system`` (FMU files relative to ``fmu_dir``)."""
    comps = read_components(system, fmu_dir)
    connections = resolve_connections(system, comps)
    if outputs is None:
        wanted = DEFAULT_OUTPUTS + OPTIONAL_OUTPUTS
        outputs = [(c, p) for c, p in wanted if c in comps and p in comps[c].variables]
    for c, p in outputs:
        if c not in comps or p not in comps[c].variables or comps[c].variables[p].causality != "output":
            raise ContainerError(f"{c}.{p} is not an output of the system")
    names = output_names(outputs)
    start = []
    for comp, values in system.parameters.items():
        for var, value in values.items():
            kind = comps[comp].variables[var].type if var in comps[comp].variables else "Real"
            if kind == "Enumeration":  # fmucontainer takes an Enumeration's start as its item's value
                value = comps[comp].variables[var].convert(value, comp)
            text = ("true" if value else "false") if kind == "Boolean" and isinstance(value, bool) else str(value)
            start.append([comp, var, text])
    return {
        "name": name,
        "step_size": step,
        "mt": False,
        "sequential": False,
        "auto_link": False,
        "auto_input": False,
        "auto_output": False,
        "fmu": list(comps),
        "path": {c: fmu_path(system.components[c], ".").name for c in comps},
        "link": [[c.src, c.src_port, c.dst, c.dst_port] for c in connections],
        "output": [[c, p, names[(c, p)]] for c, p in outputs],
        "start": start,
    }


def build_container(
    system: System,
    fmu_dir: Path | str,
    out: Path | str,
    step: float,
    outputs: list[tuple[str, str]] | None = None,
) -> Path:
    """Build ``out`` (an FMI 2.0 co-simulation FMU) holding the whole ``system``; return its path.

    A Reference FMU's CSV trajectory is packed into the container's copy of that FMU (:mod:`.bundle`).
    """
    out = Path(out)
    if out.suffix != ".fmu":
        raise ContainerError(f"{out}: the container's file name must end in .fmu")
    with tempfile.TemporaryDirectory(prefix="tailsitter_container_") as tmp:
        work = Path(tmp)
        system, _ = pack_trajectories(system, fmu_dir, work / "packed")  # a CSV trajectory travels inside
        for fmu in system.components.values():
            src = fmu_path(fmu, fmu_dir)
            if not src.exists():
                raise ContainerError(f"FMU file {src} does not exist (run `tailsitter build`)")
            shutil.copy2(src, work / src.name)
        description = assembly(system, fmu_dir, step, outputs, out.name)
        (work / "container.json").write_text(json.dumps(description, indent=2))
        proc = subprocess.run(
            [*fmucontainer_command(), "-container", "container.json", "-fmu-directory", "."],
            cwd=work,
            capture_output=True,
            text=True,
            timeout=300,
        )
        built = work / out.name
        if proc.returncode != 0 or not built.exists():
            log = (proc.stdout + proc.stderr).strip().splitlines()
            errors = [line for line in log if "ERROR" in line] or log[-5:]
            raise ContainerError("fmucontainer failed: " + " | ".join(errors))
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(built), out)
    return out
