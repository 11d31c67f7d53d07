"""Random, extreme and non-finite parameters and inputs through FMI: a result or fmi2Error, never worse."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strings_probe import status_of

from cosim.core.fmi import logging_callbacks
from fmus.packaging import CATALOG

#: Each instance's log, by instance name: (status, text).
_LOGS: dict[str, list[tuple[str, str]]] = {}

EXTREME = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 1e300, -1e300, math.inf, -math.inf, math.nan])
NUMBER = st.one_of(EXTREME, st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e3, 1e3))
_COUNTER = itertools.count()


def _text(choices: tuple[str, ...]) -> st.SearchStrategy[str]:
    return st.one_of(st.sampled_from(choices), st.text(max_size=12)) if choices else st.text(max_size=12)


@pytest.fixture(scope="module")
def unpacked(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = {}
    for spec in CATALOG:
        path = fmu_dir / f"{spec.model_identifier}.fmu"
        md = read_model_description(str(path))
        out[spec.model_identifier] = (md, extract(str(path), unzipdir=str(tmp_path_factory.mktemp(spec.package))))
    return out


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_values_give_a_result_or_fmi2_error_with_a_message(unpacked: dict, spec, data) -> None:
    md, unzip = unpacked[spec.model_identifier]
    name = f"fuzz{next(_COUNTER)}"
    ports = {p.name: p for p in spec.ports()}
    settable = [p for p in ports.values() if p.causality in ("parameter", "input")]
    chosen = data.draw(st.lists(st.sampled_from(settable), max_size=6, unique_by=lambda p: p.name))
    values = {p.name: data.draw(_text(p.choices) if p.kind == "String" else NUMBER) for p in chosen}
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=spec.model_identifier, instanceName=name)
    _LOGS[name] = []
    fmu.instantiate(callbacks=logging_callbacks(_LOGS[name]))
    statuses = []
    for key, value in values.items():
        setter = fmu.setString if ports[key].kind == "String" else fmu.setReal
        statuses.append(status_of(setter, [vr[key]], [value]))
    calls = [(fmu.setupExperiment, None, 0.0), (fmu.enterInitializationMode,), (fmu.exitInitializationMode,)]
    calls += [c for k in range(3) for c in ((fmu.doStep, 0.01 * k, 0.01), (fmu.getReal, outputs))]
    for call in calls:
        status = status_of(call[0], *call[1:])
        statuses.append(status)
        if status:
            break
    assert 4 not in statuses, _LOGS[name]  # never fmi2Fatal
    failed = [s for s in statuses if s]
    if failed:
        assert set(failed) <= {2, 3}
        assert any(level in ("error", "discard") and text for level, text in _LOGS[name]), _LOGS[name]
    else:
        fmu.terminate()
    fmu.freeInstance()


# ------------------------------------------------------------------ hostile strings reach C code verbatim
#: Values a user can type that C code must never read as a format: conversions that read (%s, %x, %p) and
#: write (%n) memory, an escaped percent, non-ASCII text, and 100 kB values (one of conversions).
HOSTILE = (
    "runs/100%s.csv",
    "100%.csv",
    "%n%n%n%n%n%n%n%n",
    "%%",
    "%s%s%s%s%s%s%s%s%s%s%s%s",
    "%x %p %ld %.99999f",
    "ünïcödé θ̇ ω 中文 🚁",
    "%s%n" * 25_000,
    "é" * 50_000,
)
#: fmpy's native logger proxy formats each message into a 2048-byte buffer (fmpy/logging): longer ones arrive
#: cut there. The C host of tests/test_c_host.py checks the whole 100 kB message.
FMPY_LOG_BYTES = 2047
PROBE = Path(__file__).with_name("strings_probe.py")


def _fmpy_cut(text: str) -> str:
    return text.encode()[:FMPY_LOG_BYTES].decode("utf-8", "replace")


STRING_SPECS = [s for s in CATALOG if any(p.kind == "String" for p in s.ports())]


@pytest.mark.parametrize("spec", STRING_SPECS, ids=lambda s: s.model_identifier)
def test_hostile_strings_arrive_verbatim_and_the_process_lives(unpacked: dict, fmu_dir: Path, spec) -> None:  # noqa: ANN001
    """Every String parameter of every FMU, set to each HOSTILE value: fmi2Error, the refusal logged verbatim."""
    md, unzip = unpacked[spec.model_identifier]
    names = [p.name for p in spec.ports() if p.kind == "String"]
    cases = [[name, value] for name in names for value in HOSTILE]
    fmu = fmu_dir / f"{spec.model_identifier}.fmu"
    proc = subprocess.run(
        [sys.executable, str(PROBE), str(fmu), unzip, spec.model_identifier],
        input=json.dumps(cases),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])  # -11: a segfault in the log path
    results = json.loads(proc.stdout)
    assert len(results) == len(cases)
    for name, value, statuses, log in results:
        # accepted by fmi2SetString, refused (fmi2Error, never fmi2Fatal) when initialization ends
        assert statuses == [0, 0, 0, 3], (name, value[:40], statuses, log)
        errors = [text for level, text in log if level == "error"]
        assert errors, (name, value[:40], log)
        head = f"{spec.model_identifier}: {name} = {value!r}"  # how every refusal of a String starts
        if len(head.encode()) < FMPY_LOG_BYTES:
            assert errors[0].startswith(head), (errors[0][:200], head[:200])
            assert " is not one of " in errors[0] or " is neither a trajectory name" in errors[0], errors[0][:300]
        else:
            assert errors[0] == _fmpy_cut(head), (errors[0][:100], len(errors[0]))


def test_the_cli_reports_a_trajectory_with_percent_signs_in_one_line(fmu_dir: Path, tmp_path: Path) -> None:
    """`simulate --set reference.trajectory=runs/100%s.csv`: the one-line error, the name as typed, exit 2."""
    for value in ("runs/100%s.csv", "runs/100%.csv", "%n%n%n%n.csv"):
        proc = subprocess.run(
            [sys.executable, "-m", "cosim.cli", "simulate", "--system", "closed-loop", "--fmus", str(fmu_dir)]
            + ["--stop-time", "0.02", "--out", str(tmp_path / "out"), "--set", f"reference.trajectory={value}"],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            timeout=300,
        )
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, (proc.returncode, proc.stderr[-2000:])
        assert lines[0].startswith("tailsitter: error: ") and "Traceback" not in proc.stderr
        assert f"trajectory = {value!r} is neither a trajectory name" in lines[0], lines[0]
