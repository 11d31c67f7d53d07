"""`tailsitter build` without a working C compiler fails in one line, unless the user opts out of the status shim."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.core.fmi import logging_callbacks

#: Each instance's log, by instance name: (status, text).
_LOGS: dict[str, list[tuple[str, str]]] = {}


def _build(tmp_path: Path, env: dict[str, str], *extra: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "cosim.cli", "build", "--out", str(tmp_path / "dist"), "--only", "ThrustAllocator"]
    return subprocess.run([*cmd, *extra], capture_output=True, text=True, env={**os.environ, **env}, timeout=600)


def _one_line_error(proc: subprocess.CompletedProcess[str], *needles: str) -> None:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, (proc.returncode, proc.stderr[-2000:])
    assert lines[0].startswith("tailsitter: error: ") and "Traceback" not in proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_a_compiler_that_fails_fails_the_build_in_one_line(tmp_path: Path) -> None:
    proc = _build(tmp_path, {"CC": "false"})
    _one_line_error(proc, "status shim did not compile with false", "--no-status-shim", "stale outputs")
    assert not (tmp_path / "dist" / "ThrustAllocator.fmu").exists()


def test_no_compiler_at_all_fails_the_build_in_one_line(tmp_path: Path) -> None:
    proc = _build(tmp_path, {"CC": "no-such-cc", "PATH": str(tmp_path / "empty")})
    _one_line_error(proc, "needs a C compiler ($CC, cc or gcc) and none was found", "--no-status-shim")


def test_the_opt_out_builds_pythonfmus_binary_alone_and_says_what_is_lost(tmp_path: Path) -> None:
    proc = _build(tmp_path, {"CC": "false"}, "--no-status-shim")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "--no-status-shim: on linux64 a refused value or a failed evaluation returns fmi2OK" in proc.stderr
    fmu = tmp_path / "dist" / "ThrustAllocator.fmu"
    with zipfile.ZipFile(fmu) as zf:
        linux = [n for n in zf.namelist() if n.startswith("binaries/linux64/")]
    assert linux == ["binaries/linux64/ThrustAllocator.so"]  # no shim, no *_pythonfmu.so beside it
    # What is lost, measured: a refused parameter is logged as an error, yet initialization returns fmi2OK;
    # and the message reaches a host only if it turned logging on.
    md = read_model_description(str(fmu))
    unzip = extract(str(fmu), str(tmp_path / "unzip"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for logging_on in (False, True):
        name = f"noshim{int(logging_on)}"
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="ThrustAllocator", instanceName=name)
        _LOGS[name] = []
        slave.instantiate(callbacks=logging_callbacks(_LOGS[name]), loggingOn=logging_on)
        slave.setReal([vr["theta_max"]], [2.0])
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()  # no FMICallException: fmi2OK
        said = any(level == "error" and "theta_max = 2.0 is outside" in text for level, text in _LOGS[name])
        assert said is logging_on, _LOGS[name]
        slave.terminate()
        slave.freeInstance()
