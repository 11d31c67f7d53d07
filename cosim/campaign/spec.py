"""A campaign spec (TOML) read into a :class:`CampaignSpec`, every mistake a one-line error naming its key.

Layout (README, section Campaigns, has a complete example)::

    [campaign]
    scenario = "state-tracking"             # a paper scenario (cosim.scenarios)
    preset = "reproduction"                 # literal | reproduction
    laws = ["mrac-pp", "mrac", "PDController"]   # laws of the scenario, or controller FMUs
    samples = 8
    seed = 1
    sampler = "sobol"                       # sobol | lhs | random
    stop_time = 2.0                         # optional: the scenario's by default
    step = 0.005                            # optional
    nominal = true                          # also run the nominal vehicle once per law (default true)
    trajectory_points = 200                 # the stored trajectory: a row every horizon / 200 (in whole steps)
    # trajectory_interval = 0.1             # or a row every 0.1 s (a multiple of the step); one of the two
    disturbances = { wind = "dryden" }      # optional: as --wind/--sensors/--motors (docs/design.md section 10)
    base = "campaign-va.toml"               # optional: start from this spec (its folder), then apply this file

    [sets]                                  # optional: fixed values for every run, as --set
    "plant.h_max" = 0.001

    [parameters."plant.C_la"]               # one table per sampled parameter
    distribution = "uniform"                # uniform | normal | truncnormal | loguniform | seed
    scale = "relative"                      # relative (a factor of the nominal) | absolute
    low = 0.5
    high = 1.5

The stored trajectory of a run (one rule, as ``--output-interval``: :mod:`cosim.core.selection`) is its rows at
t_0, at every multiple of the interval and at its end (a stopped run keeps its final state). The interval is
``trajectory_interval`` [s], a positive multiple of the step; without it, the horizon over ``trajectory_points``
rounded to a whole number of steps (at least one), so about ``trajectory_points + 1`` rows. A spec gives one of
the two; one given in a file replaces the other of its ``base``.

This module checks the spec's structure and numbers; :mod:`.validate` checks the names against the FMUs.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .distributions import KINDS, SCALES, Distribution
from .imports import DISTURBANCE_KEYS, WIND_MODES, Disturbances, TailsitterError, runner, scenarios

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

SAMPLERS = ("sobol", "lhs", "random")
#: Keys of each distribution (beyond ``distribution`` and ``scale``).
DISTRIBUTION_KEYS: dict[str, tuple[str, ...]] = {
    "uniform": ("low", "high"),
    "loguniform": ("low", "high"),
    "normal": ("mean", "sd"),
    "truncnormal": ("mean", "sd", "low", "high"),
    "seed": (),
}
_CAMPAIGN_KEYS = (
    "scenario",
    "preset",
    "laws",
    "samples",
    "seed",
    "sampler",
    "stop_time",
    "step",
    "nominal",
    "trajectory_points",
    "trajectory_interval",
    "disturbances",
    "base",
)
#: The keys of the stored trajectory's interval: a spec gives at most one (module docstring).
TRAJECTORY_KEYS = ("trajectory_points", "trajectory_interval")
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


class SpecError(TailsitterError):
    """A campaign spec is wrong: the message is ``FILE: KEY: what is wrong``."""


@dataclass(frozen=True)
class ParameterSpec:
    """One sampled parameter: ``component.variable`` and its distribution."""

    name: str
    distribution: Distribution


@dataclass(frozen=True)
class CampaignSpec:
    """Everything a campaign's tasks are made of (see the module docstring for the meaning of each field)."""

    scenario: str
    laws: tuple[str, ...]
    samples: int
    seed: int
    sampler: str
    parameters: tuple[ParameterSpec, ...]
    preset: str = "reproduction"
    stop_time: float | None = None
    step: float | None = None
    nominal: bool = True
    trajectory_points: int = 200
    #: The stored trajectory's interval [s] (None: from ``trajectory_points``); see the module docstring.
    trajectory_interval: float | None = None
    sets: dict[str, str] = field(default_factory=dict)
    #: The optional components of the loop, as a system file's ``"disturbances"`` (empty: none).
    disturbances: dict[str, str | bool] = field(default_factory=dict)
    #: Where the spec was read from (error messages); not part of :meth:`digest`.
    source: str = "campaign.toml"

    def digest(self) -> str:
        """SHA-256 of everything that determines the tasks (a resume must match it)."""
        content = asdict(self)
        content.pop("source")
        if content["trajectory_interval"] is None:  # a spec without it keeps the digest it always had
            content.pop("trajectory_interval")
        return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


def key_path(*parts: str | int) -> str:
    """A TOML key path as written in the file: ``parameters."plant.C_l0".low``, ``campaign.laws[2]``."""
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            word = p if _BARE_KEY.match(p) else json.dumps(p)
            out += f".{word}" if out else word
    return out


class _Reader:
    """Typed access to the parsed TOML with errors that name the key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, path: tuple[str | int, ...], message: str) -> SpecError:
        return SpecError(f"{self.source}: {key_path(*path)}: {message}")

    def table(self, data: Any, path: tuple[str | int, ...]) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.error(path, f"must be a table, not {type(data).__name__}")
        return data

    def known(self, table: dict[str, Any], path: tuple[str | int, ...], keys: tuple[str, ...]) -> None:
        for key in table:
            if key not in keys:
                raise self.error((*path, key), f"unknown key (known: {', '.join(keys)})")

    def required(self, table: dict[str, Any], path: tuple[str | int, ...], key: str) -> Any:
        if key not in table:
            raise self.error((*path, key), "missing")
        return table[key]

    def number(self, value: Any, path: tuple[str | int, ...]) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise self.error(path, f"must be a finite number, not {value!r}")
        return float(value)

    def integer(self, value: Any, path: tuple[str | int, ...], low: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(path, f"must be an integer, not {value!r}")
        if value < low:
            raise self.error(path, f"must be >= {low}, not {value}")
        return int(value)

    def string(self, value: Any, path: tuple[str | int, ...], choices: tuple[str, ...] = ()) -> str:
        if not isinstance(value, str):
            raise self.error(path, f"must be a string, not {value!r}")
        if choices and value not in choices:
            raise self.error(path, f"{value!r} is not one of {', '.join(choices)}")
        return value


def _distribution(r: _Reader, table: dict[str, Any], path: tuple[str | int, ...]) -> Distribution:
    kind = r.string(r.required(table, path, "distribution"), (*path, "distribution"), KINDS)
    keys = DISTRIBUTION_KEYS[kind]
    r.known(table, path, ("distribution", *(("scale",) if kind != "seed" else ()), *keys))
    if kind == "seed":
        return Distribution("seed", "")
    scale = r.string(r.required(table, path, "scale"), (*path, "scale"), SCALES)
    v = {k: r.number(r.required(table, path, k), (*path, k)) for k in keys}
    if "low" in v and not v["low"] < v["high"]:
        raise r.error((*path, "low"), f"must be < high ({v['low']:g} >= {v['high']:g})")
    if kind == "loguniform" and v["low"] <= 0:
        raise r.error((*path, "low"), f"must be > 0 for a log-uniform distribution, not {v['low']:g}")
    if "sd" in v and not v["sd"] > 0:
        raise r.error((*path, "sd"), f"must be > 0, not {v['sd']:g}")
    if kind == "truncnormal" and not v["low"] <= v["mean"] <= v["high"]:
        raise r.error((*path, "mean"), f"must be within [low, high] = [{v['low']:g}, {v['high']:g}]")
    return Distribution(kind, scale, v.get("low"), v.get("high"), v.get("mean"), v.get("sd"))


def _set_value(r: _Reader, value: Any, path: tuple[str | int, ...]) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int | float):
        return repr(value) if isinstance(value, float) else str(value)
    return r.string(value, path)


def _disturbances(r: _Reader, value: Any, path: tuple[str | int, ...]) -> dict[str, str | bool]:
    """``{wind = "dryden", sensors = true, motors = true}``: which optional components the loop has."""
    table = r.table(value, path)
    r.known(table, path, DISTURBANCE_KEYS)
    if "wind" in table:
        r.string(table["wind"], (*path, "wind"), WIND_MODES)
    for key in ("sensors", "motors"):
        if key in table and not isinstance(table[key], bool):
            raise r.error((*path, key), f"must be true or false, not {table[key]!r}")
    return Disturbances(table.get("wind"), table.get("sensors", False), table.get("motors", False)).to_json()


def _interval(r: _Reader, value: Any, step: float | None, scenario: str) -> float:
    """``trajectory_interval``: seconds > 0, a multiple of the step (the spec's, else the scenario's if known)."""
    path = ("campaign", "trajectory_interval")
    interval = r.number(value, path)
    if interval <= 0:
        raise r.error(path, f"must be > 0, not {interval:g}")
    try:
        h = step if step is not None else scenarios.get(scenario).step
    except TailsitterError:
        return interval  # an unknown scenario: validate.py names it
    try:
        runner.interval_steps(interval, h, key_path(*path))
    except TailsitterError as exc:
        raise SpecError(f"{r.source}: {exc}") from None
    return interval


def parse_spec(data: dict[str, Any], source: str = "campaign.toml") -> CampaignSpec:
    """A :class:`CampaignSpec` from parsed TOML; :class:`SpecError` names the first wrong key."""
    r = _Reader(source)
    r.known(data, (), ("campaign", "sets", "parameters"))
    c = r.table(r.required(data, (), "campaign"), ("campaign",))
    r.known(c, ("campaign",), _CAMPAIGN_KEYS)
    p = ("campaign",)
    scenario = r.string(r.required(c, p, "scenario"), (*p, "scenario"))
    laws_raw = r.required(c, p, "laws")
    if not isinstance(laws_raw, list) or not laws_raw:
        raise r.error((*p, "laws"), "must be a non-empty list of laws or controllers")
    laws = tuple(r.string(x, (*p, "laws", i)) for i, x in enumerate(laws_raw))
    for i, law in enumerate(laws):
        if law in laws[:i]:
            raise r.error((*p, "laws", i), f"{law!r} is listed twice")
    spec_kw: dict[str, Any] = {}
    if "preset" in c:
        spec_kw["preset"] = r.string(c["preset"], (*p, "preset"))
    for key in ("stop_time", "step"):
        if key in c:
            value = r.number(c[key], (*p, key))
            if value <= 0:
                raise r.error((*p, key), f"must be > 0, not {value:g}")
            spec_kw[key] = value
    if "nominal" in c:
        if not isinstance(c["nominal"], bool):
            raise r.error((*p, "nominal"), f"must be true or false, not {c['nominal']!r}")
        spec_kw["nominal"] = c["nominal"]
    if set(TRAJECTORY_KEYS) <= set(c):
        raise r.error((*p, "trajectory_interval"), "give trajectory_interval or trajectory_points, not both")
    if "trajectory_points" in c:
        spec_kw["trajectory_points"] = r.integer(c["trajectory_points"], (*p, "trajectory_points"), 2)
    if "trajectory_interval" in c:
        spec_kw["trajectory_interval"] = _interval(r, c["trajectory_interval"], spec_kw.get("step"), scenario)
    if "disturbances" in c:
        spec_kw["disturbances"] = _disturbances(r, c["disturbances"], (*p, "disturbances"))
    sets = r.table(data.get("sets", {}), ("sets",))
    spec_kw["sets"] = {k: _set_value(r, v, ("sets", k)) for k, v in sets.items()}
    params_raw = r.table(data.get("parameters", {}), ("parameters",))
    parameters = tuple(
        ParameterSpec(name, _distribution(r, r.table(t, ("parameters", name)), ("parameters", name)))
        for name, t in params_raw.items()
    )
    for ps in parameters:
        if ps.name in spec_kw["sets"]:
            raise r.error(("parameters", ps.name), "is also fixed in [sets]: keep one")
    return CampaignSpec(
        scenario=scenario,
        laws=laws,
        samples=r.integer(r.required(c, p, "samples"), (*p, "samples"), 1),
        seed=r.integer(r.required(c, p, "seed"), (*p, "seed"), 0),
        sampler=r.string(r.required(c, p, "sampler"), (*p, "sampler"), SAMPLERS),
        parameters=parameters,
        source=source,
        **spec_kw,
    )


def _read_toml(path: Path, chain: tuple[Path, ...] = ()) -> dict[str, Any]:
    """The TOML of ``path`` with its ``campaign.base`` spec underneath: this file's tables update the base's,
    key by key (``[campaign]``, ``[sets]``, each ``[parameters."..."]`` replaced whole)."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise SpecError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    campaign = data.get("campaign")
    if not isinstance(campaign, dict) or "base" not in campaign:
        return data
    base = campaign.pop("base")
    if not isinstance(base, str):
        raise SpecError(f"{path}: campaign.base: must be a file name, not {base!r}")
    base_path = (path.parent / base).resolve()
    if base_path in chain or base_path == path.resolve():
        raise SpecError(f"{path}: campaign.base: {base!r} includes itself")
    merged = _read_toml(base_path, (*chain, path.resolve()))
    for table, values in data.items():
        if isinstance(values, dict) and isinstance(merged.get(table), dict):
            under = merged[table]
            if table == "campaign" and set(TRAJECTORY_KEYS) & set(values):  # one setting: this file's replaces
                under = {k: v for k, v in under.items() if k not in TRAJECTORY_KEYS}
            merged[table] = {**under, **values}
        else:
            merged[table] = values
    return merged


def _toml_string(text: str) -> str:
    """A TOML basic string: JSON's escapes, less its surrogate pairs (literal UTF-8), plus DEL (TOML 1.0, Strings)."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{value!r} has no TOML form in a spec")
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"{type(value).__name__} has no TOML form in a spec")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _toml_string(key)


def spec_toml(spec: CampaignSpec) -> str:
    """The spec as a TOML file of its own, its ``base`` merged: :func:`load_spec` of it gives the same
    :meth:`CampaignSpec.digest` (what a campaign folder keeps, so that it needs no other file)."""
    c: dict[str, object] = {
        "scenario": spec.scenario,
        "preset": spec.preset,
        "laws": list(spec.laws),
        "samples": spec.samples,
        "seed": spec.seed,
        "sampler": spec.sampler,
    }
    c.update({k: v for k, v in (("stop_time", spec.stop_time), ("step", spec.step)) if v is not None})
    c["nominal"] = spec.nominal
    if spec.trajectory_interval is not None:
        c["trajectory_interval"] = spec.trajectory_interval
    else:
        c["trajectory_points"] = spec.trajectory_points
    if spec.disturbances:
        c["disturbances"] = dict(spec.disturbances)
    lines = ["[campaign]", *(f"{k} = {_toml_value(v)}" for k, v in c.items())]
    if spec.sets:
        lines += ["", "[sets]", *(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in spec.sets.items())]
    for p in spec.parameters:
        d = p.distribution
        lines += ["", f"[parameters.{_toml_key(p.name)}]", f"distribution = {_toml_value(d.kind)}"]
        if d.kind != "seed":
            lines.append(f"scale = {_toml_value(d.scale)}")
            lines += [f"{k} = {_toml_value(getattr(d, k))}" for k in DISTRIBUTION_KEYS[d.kind]]
    return "\n".join(lines) + "\n"


def load_spec(path: Path) -> CampaignSpec:
    """Read and check a spec file (structure and numbers; names are checked by :mod:`.validate`)."""
    path = Path(path)
    return parse_spec(_read_toml(path), str(path))
