"""System descriptions: which FMUs, how their ports connect, which parameters to set.

A system file is JSON::

    {
      "components": {"plant": "QuadBiplane.fmu", "allocator": "ThrustAllocator.fmu"},
      "connections": [["allocator.T_upper", "plant.T_upper"], ["allocator.T_lower", "plant.T_lower"]],
      "parameters": {"plant.m": 2.0, "allocator.theta_max": 0.61}
    }

FMU paths are relative to the FMU folder given to the master (``--fmus``), or
absolute. ``"connections": "auto"`` connects every input to the one output of
the same name in another component (an input no output matches keeps its
start value; two matching outputs are an error). A bare name such as
``"QuadBiplane"`` means ``QuadBiplane.fmu``, so a component is swapped by
changing one word.

``"recording": {"output_interval": 0.01, "record": ["plant.*", "controller.e_*"]}`` (both keys optional)
thins what a run of the system records, as ``--output-interval`` and ``--record`` do (which win over it):
:mod:`cosim.core.selection`.

A component name is a letter or ``_`` followed by letters, digits or ``_`` (:data:`NAME_RULE`): it names a
folder the FMU is unpacked into, the FMI 2.0 ``instanceName`` and the SSP 1.0 ``name`` of the component, and
the results' ``<component>.<variable>`` columns, whose first dot ends the component name. A key the format
does not have is refused, with the closest known key (``"paramters"`` would otherwise be dropped, and a
misspelled ``"conections"`` would fall back to ``"auto"``).
"""

from __future__ import annotations

import json
import re
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path

from .errors import SystemDescriptionError
from .keys import check_keys, named, shown
from .selection import Recording, check_patterns
from .stops import Ground

#: The keys of a system file that :func:`parse` reads.
KEYS = ("components", "connections", "parameters", "recording")
#: The keys of a system file's ``"recording"``.
RECORDING_KEYS = ("output_interval", "record")
#: The keys that :func:`cosim.loop.systems.load` reads before it hands the rest of a file to :func:`parse`.
LOOP_KEYS = ("system", "disturbances")
#: A component name: an ASCII identifier of at most 64 characters, so no dot, path separator, ``..`` or control
#: character (FMI 2.0's instanceName and SSP 1.0's name take any string, but here it is also a folder name and
#: the prefix of results columns, which a dot would make ambiguous).
NAME_RULE = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
#: :data:`NAME_RULE` in words, for the error message.
NAME_RULE_TEXT = "a letter or _, then letters, digits or _ ([A-Za-z_][A-Za-z0-9_]*, at most 64 characters)"


@dataclass(frozen=True)
class Connection:
    """``src.src_port`` (an output) feeds ``dst.dst_port`` (an input)."""

    src: str
    src_port: str
    dst: str
    dst_port: str

    def __str__(self) -> str:
        return f"{self.src}.{self.src_port} -> {self.dst}.{self.dst_port}"


@dataclass
class System:
    """Components (name -> FMU file), connections and parameter values.

    ``connections`` is a list of :class:`Connection`, or None for automatic
    connection by port name (resolved by the master once the FMUs are read). ``ground`` is the ground rule a
    run asked to stop on the ground applies (:class:`~cosim.core.stops.Ground`), given by the layer that knows
    the model (:mod:`cosim.loop.systems`); None: the system has none, and that request is refused.
    """

    components: dict[str, str]
    connections: list[Connection] | None
    parameters: dict[str, dict[str, float | str | int | bool]] = field(default_factory=dict)
    name: str = "system"
    ground: Ground | None = None

    def with_parameters(self, values: dict[str, float | str | int | bool]) -> System:
        """A copy with ``component.variable`` values added (later values win)."""
        params = {c: dict(v) for c, v in self.parameters.items()}
        for key, value in values.items():
            comp, var = split_name(key)
            if comp not in self.components:
                raise SystemDescriptionError(
                    f"--set {key}: no component {comp!r} in the system (components: {', '.join(self.components)})"
                )
            params.setdefault(comp, {})[var] = value
        return System(dict(self.components), self.connections, params, self.name, self.ground)

    def with_component(self, name: str, fmu: str) -> System:
        """A copy with component ``name`` replaced by another FMU (same port names)."""
        if name not in self.components:
            raise SystemDescriptionError(f"no component {name!r} to replace (components: {', '.join(self.components)})")
        components = dict(self.components)
        components[name] = fmu
        parameters = {c: dict(v) for c, v in self.parameters.items()}
        return System(components, self.connections, parameters, self.name, self.ground)


def check_name(name: object, where: str) -> str:
    """``name`` if it is a valid component name (:data:`NAME_RULE`); a one-line error naming it otherwise."""
    if not isinstance(name, str) or not NAME_RULE.fullmatch(name):
        raise SystemDescriptionError(f"{where}: component {shown(name)}: a component name is {NAME_RULE_TEXT}")
    return name


def split_name(key: str, where: str = "") -> tuple[str, str]:
    """Split ``"component.port"`` at its first dot: a component name has none, the port may (``x_ref[0]``).

    ``where`` (a file) starts the error message if given.
    """
    comp, sep, var = key.partition(".")
    if not sep or not comp or not var:
        prefix = f"{where}: " if where else ""
        raise SystemDescriptionError(f"{prefix}{shown(key)} is not of the form <component>.<variable>")
    return comp, var


def fmu_path(entry: str, fmu_dir: Path | str) -> Path:
    """The FMU file of a component entry: absolute, or relative to ``fmu_dir``."""
    return Path(entry) if Path(entry).is_absolute() else Path(fmu_dir) / entry


def fmus_present(system: System, fmu_dir: Path | str) -> bool:
    """True if every FMU the system names exists."""
    return all(fmu_path(f, fmu_dir).exists() for f in system.components.values())


def fmu_filename(entry: str) -> str:
    """``"QuadBiplane"`` -> ``"QuadBiplane.fmu"``; paths ending in .fmu are kept."""
    return entry if entry.endswith(".fmu") else f"{entry}.fmu"


def read(path: str | Path) -> System:
    """A system from a JSON system file (the format of the module docstring; no key of :data:`LOOP_KEYS`)."""
    return parse(read_json(path), Path(path).stem, also=())


def read_json(path: str | Path) -> object:
    """The JSON content of a system file, or a one-line error naming it.

    A top-level key neither :func:`parse` nor :func:`cosim.loop.systems.load` reads is refused here, whichever
    of them reads the rest (a file naming a built-in ``"system"`` never reaches :func:`parse`).
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise SystemDescriptionError(f"system file {str(path)!r} does not exist") from None
    except json.JSONDecodeError as exc:
        raise SystemDescriptionError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SystemDescriptionError(f"{path}: cannot be read ({exc})") from None
    if isinstance(data, dict):
        check_keys(data, (*KEYS, *LOOP_KEYS), str(path), SystemDescriptionError)
    return data


def parse(data: object, name: str = "system", also: Collection[str] = LOOP_KEYS) -> System:
    """Build a :class:`System` from the JSON structure described in the module docstring.

    ``also``: keys a caller reads itself and :func:`parse` leaves alone; any other unknown key is refused.
    """
    if isinstance(data, dict):
        check_keys(data, (*KEYS, *also), name, SystemDescriptionError)
        recording_of(data, name)  # a wrong "recording" fails with the rest of the file
    if not isinstance(data, dict) or not isinstance(data.get("components"), dict) or not data["components"]:
        raise SystemDescriptionError(f"{name}: 'components' must be a non-empty object of name -> FMU file")
    components = {check_name(k, name): _fmu_entry(k, v, name) for k, v in data["components"].items()}
    raw = data.get("connections", "auto")
    connections: list[Connection] | None
    if raw == "auto":
        connections = None
    elif isinstance(raw, list):
        connections = []
        for item in raw:
            if not (isinstance(item, list) and len(item) == 2 and all(isinstance(s, str) for s in item)):
                raise SystemDescriptionError(
                    f'{name}: each connection must be ["src.output", "dst.input"], got {shown(item)}'
                )
            (src, sp), (dst, dp) = split_name(item[0], name), split_name(item[1], name)
            for comp in (src, dst):
                if comp not in components:
                    raise SystemDescriptionError(
                        f"{name}: connection {named(item[0])} -> {named(item[1])}: no component {comp!r}"
                    )
            connections.append(Connection(src, sp, dst, dp))
    else:
        raise SystemDescriptionError(f"{name}: 'connections' must be \"auto\" or a list of pairs")
    params: dict[str, dict[str, float | str | int | bool]] = {}
    raw_params = data.get("parameters", {})
    if not isinstance(raw_params, dict):
        raise SystemDescriptionError(f"{name}: 'parameters' must be an object of component.variable -> value")
    for key, value in raw_params.items():
        comp, var = split_name(key, name)
        if comp not in components:
            raise SystemDescriptionError(f"{name}: parameter {named(key)}: no component {comp!r}")
        if not isinstance(value, bool | int | float | str):
            raise SystemDescriptionError(
                f"{name}: parameter {named(key)}: the value must be a number, a string or true/false, "
                f"not {shown(value)}"
            )
        params.setdefault(comp, {})[var] = value
    return System(components, connections, params, name)


def recording_of(data: object, where: str) -> Recording | None:
    """The ``"recording"`` of a system file's JSON (None if it has none); a one-line error naming the key."""
    if not isinstance(data, dict) or "recording" not in data:
        return None
    table = data["recording"]
    if not isinstance(table, dict):
        raise SystemDescriptionError(
            f'{where}: recording: must be an object such as {{"output_interval": 0.01, "record": ["plant.*"]}}, '
            f"not {shown(table)}"
        )
    check_keys(table, RECORDING_KEYS, f"{where}: recording", SystemDescriptionError)
    interval = table.get("output_interval")
    iname = f"{where}: recording.output_interval"
    if interval is not None and (
        isinstance(interval, bool) or not isinstance(interval, int | float) or not 0 < interval < float("inf")
    ):
        raise SystemDescriptionError(f"{iname}: must be a number of seconds > 0, not {shown(interval)}")
    pname = f"{where}: recording.record"
    patterns = check_patterns(table["record"], pname) if "record" in table else None
    dt = float(interval) if interval is not None else None
    return Recording(dt, patterns, interval_name=iname, patterns_name=pname)


def read_recording(path: str | Path) -> Recording | None:
    """The ``"recording"`` of a JSON system file (None if it has none or ``path`` is a built-in system's name)."""
    if not Path(path).is_file():
        return None
    return recording_of(read_json(path), str(path))


def _fmu_entry(component: str, entry: object, where: str) -> str:
    """The FMU file name of a ``"components"`` entry: a non-empty path without NUL (a bare name gets .fmu)."""
    if not isinstance(entry, str) or not entry.strip() or "\0" in entry:
        raise SystemDescriptionError(
            f'{where}: component {component}: the FMU must be a file name or path such as "QuadBiplane", '
            f"not {shown(entry)}"
        )
    return fmu_filename(entry)


def to_json(system: System) -> dict:
    """The JSON structure of a system (inverse of :func:`parse`)."""
    out: dict = {"components": dict(system.components)}
    if system.connections is None:
        out["connections"] = "auto"
    else:
        out["connections"] = [[f"{c.src}.{c.src_port}", f"{c.dst}.{c.dst_port}"] for c in system.connections]
    out["parameters"] = {f"{c}.{k}": v for c, vals in system.parameters.items() for k, v in vals.items()}
    return out
