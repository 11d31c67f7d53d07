"""The command line's option types and shared option sets: every bad value is a one-line error naming the option.

argparse's own errors (an unknown option, a choice not offered, a missing value) are printed as one line
too (:class:`OneLineParser`), with the exit status 2 of every usage error.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from ..core.errors import TailsitterError
from ..core.kernel import COUPLINGS
from ..core.selection import Recording
from ..loop.disturbances import WIND_MODES, Disturbances

#: Largest number of timed runs ``bench`` accepts.
MAX_RUNS = 1000


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line: ``tailsitter: error: ...``, exit status 2."""

    def error(self, message: str) -> NoReturn:
        print(f"tailsitter: error: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(2)


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{_short(text)} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{_short(text)} is not a finite number")
    return value


def positive_seconds(text: str) -> float:
    """A finite time > 0 [s]."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{_short(text)}: must be a number of seconds > 0")
    return value


def non_negative(text: str) -> float:
    """A finite number >= 0."""
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{_short(text)}: must be a number >= 0")
    return value


def run_count(text: str) -> int:
    """A whole number of runs, 1 to :data:`MAX_RUNS`."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{_short(text)} is not a whole number") from None
    if not 1 <= value <= MAX_RUNS:
        raise argparse.ArgumentTypeError(f"{_short(text)}: must be a whole number from 1 to {MAX_RUNS}")
    return value


def _short(text: str, limit: int = 60) -> str:
    """``text`` for a message: repr, cut to ``limit`` characters."""
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f"... ({len(text)} characters)"


def _path(text: str, what: str) -> Path:
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must name a {what}, not an empty string")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"{_short(text)} cannot be a {what} name (NUL character)")
    path = Path(text)
    try:
        path.exists()
    except OSError as exc:  # a name too long for the file system, ...
        raise argparse.ArgumentTypeError(f"{_short(text)} cannot be a {what}: {exc.strerror}") from None
    return path


def folder(text: str) -> str:
    """A folder path: not empty, usable, and not an existing file."""
    path = _path(text, "folder")
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{_short(text)} is a file, not a folder")
    return text


def file_path(text: str) -> str:
    """A file path: not empty, usable, and not an existing folder."""
    if _path(text, "file").is_dir():
        raise argparse.ArgumentTypeError(f"{_short(text)} is a folder, not a file")
    return text


def out_folder(text: str) -> str:
    """A folder to write into: :func:`folder`, and its nearest existing ancestor a folder one may write in."""
    path = Path(folder(text)).absolute()
    for parent in (path, *path.parents):
        if parent.exists():
            if not parent.is_dir():
                raise argparse.ArgumentTypeError(f"{_short(text)} cannot be created: {parent} is a file")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise argparse.ArgumentTypeError(f"{_short(text)}: no permission to write in {parent}")
            break
    return text


def fmu_file(text: str) -> str:
    """An existing FMU file: a ZIP archive with a modelDescription.xml (FMI 2.0 section 2.1)."""
    path = _path(text, "FMU file")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{_short(text)}: no such FMU file")
    try:
        with zipfile.ZipFile(path) as archive:
            archive.getinfo("modelDescription.xml")
    except (zipfile.BadZipFile, OSError):
        raise argparse.ArgumentTypeError(f"{_short(text)} is not an FMU (not a ZIP archive, or unreadable)") from None
    except KeyError:
        raise argparse.ArgumentTypeError(f"{_short(text)} is not an FMU (no modelDescription.xml)") from None
    return text


def system_source(text: str) -> str:
    """``--system``: a built-in system's name or a JSON system file's path (whether it exists is checked on use)."""
    _path(text, "system file")
    return text


def assignments(items: Sequence[str], flag: str, example: str) -> dict[str, str]:
    """``NAME=VALUE`` items as a dict; a one-line error naming ``flag`` for anything else."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise TailsitterError(f"{flag} {item!r}: expected NAME=VALUE, e.g. {flag} {example}")
        out[key.strip()] = value.strip()
    return out


def limits(items: Sequence[str]) -> dict[str, float]:
    """``--max-abs COLUMN=LIMIT`` items: a finite limit >= 0 for each column."""
    out = {}
    for name, text in assignments(items, "--max-abs", "plant.q=50").items():
        try:
            out[name] = non_negative(text)
        except argparse.ArgumentTypeError as exc:
            raise TailsitterError(f"--max-abs {name}={text}: the limit {exc}") from None
    return out


def add_run_options(
    p: argparse.ArgumentParser, out: str, stop_help: str = "stop time [s] (default: the scenario's)"
) -> None:
    """The options every running command shares (simulate, compare)."""
    add_model_options(p, stop_help)
    p.add_argument("--diagnostic", default=None, help="a labelled non-vehicle run of the scenario: ideal-actuation")
    p.add_argument("--coupling", default="gauss-seidel", choices=COUPLINGS)
    p.add_argument("--max-abs", action="append", default=[], metavar="COLUMN=LIMIT", help="stop if |column| > limit")
    p.add_argument("--stop-on-ground", action="store_true", help="stop when plant.z > 0 after take-off")
    p.add_argument("--engine", default="fmu", choices=["fmu", "inprocess"], help="FMUs through FMI, or in-process")
    p.add_argument("--out", default=out, type=out_folder, help=f"results folder (default: {out})")
    p.add_argument(
        "--output-interval",
        type=positive_seconds,
        default=None,
        metavar="DT",
        help="write a row of results.csv every DT seconds (a multiple of the step) and the last row; the run keeps "
        "its step, and metrics.json its numbers",
    )
    p.add_argument(
        "--record",
        nargs="+",
        action="extend",
        default=None,
        metavar="PATTERN",
        help="record only the columns matching these patterns over <component>.<variable> (quoted: 'plant.*' "
        "'controller.e_*'), and those the scenario's metrics and figures need",
    )
    p.add_argument("--dry-run", action="store_true", help="check every option, the system and the FMUs; run nothing")


def recording(args: argparse.Namespace) -> Recording | None:
    """The recording ``--output-interval`` and ``--record`` ask for (None: neither given)."""
    interval, patterns = getattr(args, "output_interval", None), getattr(args, "record", None)
    if interval is None and patterns is None:
        return None
    return Recording(interval, tuple(patterns) if patterns is not None else None)


def add_model_options(p: argparse.ArgumentParser, stop_help: str) -> None:
    """What selects and sets up the loop: preset, deviations, controller, FMUs, horizon, step, parameters."""
    p.add_argument(
        "--preset",
        default=None,
        help="literal, reproduction, or an extension of this project's: extended (Sec V.B), payload (Sec V.A); "
        "default: reproduction",
    )
    p.add_argument("--without", action="append", default=[], metavar="DEVIATION", help="revert one deviation")
    p.add_argument("--controller", default=None, help="replace the controller component by this FMU")
    p.add_argument(
        "--fmus",
        default="dist",
        type=folder,
        help="folder of the FMUs (default: dist; a project FMU missing or stale, i.e. built from other sources than "
        "the installed ones, is built first)",
    )
    p.add_argument(
        "--allow-stale",
        action="store_true",
        help="run the stale project FMUs in --fmus as they are instead of rebuilding them, labelled so in "
        "provenance.json and the summary (the in-process engine still refuses a stale FMU)",
    )
    p.add_argument("--stop-time", type=positive_seconds, default=None, help=stop_help)
    p.add_argument("--step", type=positive_seconds, default=None, help="communication step [s]")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="set a parameter: plant.m=2.5")
    add_disturbance_options(p)


def add_disturbance_options(p: argparse.ArgumentParser) -> None:
    """The optional components of docs/design.md section 10, each one option; their presets: docs/disturbances.md."""
    p.add_argument(
        "--wind",
        default=None,
        choices=WIND_MODES,
        help="add the Wind FMU: a 2 m/s head wind, a 3 m/s downward 1-cosine gust at 12 s, or light Dryden "
        "turbulence (then --set wind.W20=15.43 for moderate, wind.seed=N)",
    )
    p.add_argument(
        "--sensors",
        action="store_true",
        help="add the Sensors FMU between the plant and the controller and allocator (white noise of an "
        "RTK-GNSS/IMU grade; --set sensors.noise_x=...)",
    )
    p.add_argument(
        "--motors",
        action="store_true",
        help="add the Motors FMU between the allocator and the plant (30 ms lag, 0 <= T <= m g per pair)",
    )


def disturbances(args: argparse.Namespace) -> Disturbances:
    """The optional components the options turn on."""
    return Disturbances(args.wind, args.sensors, args.motors)


def add_loop_options(p: argparse.ArgumentParser, stop_help: str) -> None:
    """The options of the commands that take a whole loop (export-ssp, engines, container)."""
    p.add_argument("--scenario", default=None, help="paper scenario (default: state-tracking unless --system)")
    p.add_argument(
        "--system",
        default=None,
        type=system_source,
        help="built-in system (closed-loop, open-loop) or a JSON system file",
    )
    p.add_argument("--law", default=None, help="adaptive law of the controller (mrac, mrac-pp, ...)")
    add_model_options(p, stop_help)
