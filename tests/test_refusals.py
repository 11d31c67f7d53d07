"""Refusals through FMI: fmi2Error with the model's own message, the instance and the process alive."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from cosim.core.fmi import logging_callbacks

#: Each instance's log, by instance name: (status, text).
_LOGS: dict[str, list[tuple[str, str]]] = {}

BAD = [
    ("QuadBiplane", {"m": -1.0}, "m = -1.0 is outside its valid range"),
    ("ThrustAllocator", {"theta_max": 2.0}, "theta_max = 2.0 is outside its valid range"),
    ("Reference", {"trajectory": "nope"}, "trajectory = 'nope'"),
    ("MRACController", {"kappa_outer": -1.0}, "kappa_outer = -1.0"),
    ("MRACController", {"K_g0_scale": 1.0}, "K_g"),  # Thm III.1 requires K_g(t0) != K_e
    ("MRACController", {"law": "lqr"}, "law = 'lqr' is not one of"),
]


def _instance(fmu_dir: Path, tmp_path: Path, ident: str, name: str) -> tuple[FMU2Slave, dict]:
    path = fmu_dir / f"{ident}.fmu"
    md = read_model_description(str(path))
    unzip = extract(str(path), unzipdir=str(tmp_path / name))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=ident, instanceName=name)
    _LOGS[name] = []
    fmu.instantiate(callbacks=logging_callbacks(_LOGS[name]))
    return fmu, {v.name: (v.valueReference, v.type) for v in md.modelVariables}


def _set(fmu: FMU2Slave, vrs: dict, values: dict) -> None:
    for key, value in values.items():
        vr, kind = vrs[key]
        (fmu.setString if kind in ("String", "Enumeration") else fmu.setReal)([vr], [value])


@pytest.mark.parametrize(("ident", "values", "needle"), BAD, ids=[f"{b[0]}-{next(iter(b[1]))}" for b in BAD])
def test_a_refused_parameter_is_fmi2_error_with_its_reason(fmu_dir: Path, tmp_path: Path, ident, values, needle):
    fmu, vrs = _instance(fmu_dir, tmp_path, ident, "bad")
    _set(fmu, vrs, values)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as info:
        fmu.exitInitializationMode()
    assert info.value.status == 3  # fmi2Error, not fmi2Fatal: the instance stays usable
    errors = [text for status, text in _LOGS["bad"] if status == "error"]
    assert any(needle in text for text in errors), errors
    fmu.reset()  # allowed after fmi2Error; the instance is back to its start values
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.01)
    fmu.terminate()
    fmu.freeInstance()


def test_a_non_finite_input_is_fmi2_error_and_reset_recovers(fmu_dir: Path, tmp_path: Path) -> None:
    fmu, vrs = _instance(fmu_dir, tmp_path, "QuadBiplane", "nan")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.01)
    fmu.setReal([vrs["T_upper"][0]], [math.nan])
    with pytest.raises(FMICallException) as info:
        fmu.doStep(0.01, 0.01)
    assert info.value.status == 3
    assert any("input T_upper = nan at t = 0.01 s is not finite" in t for _, t in _LOGS["nan"])
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.01)
    assert abs(fmu.getReal([vrs["z"][0]])[0]) < 1e-12  # hovering again on its start thrusts
    fmu.terminate()
    fmu.freeInstance()
