"""A fixed parameter set after initialization (and an output set at all) is refused: fmi2Error, the value kept.

FMI 2.0 sec 4.2.4: after fmi2ExitInitializationMode only inputs and tunable parameters may be set; every
parameter of these models is fixed. The plant is the witness: with the aerodynamics off (rho = 0) and
pitch pi/2, equal thrusts T on both pairs accelerate it vertically by (2 T / m - g) upward (eqs 43, 44), so
z(t) = -(2 T / m - g) t^2 / 2 from rest tells which mass the model flies with.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from cosim.core.fmi import logging_callbacks
from fmus.plant.slave import QuadBiplane

_LOGS: dict[str, list[tuple[str, str]]] = {}

M, G, T, H, STEPS = 2.0, 9.81, 12.0, 0.01, 10


def _z(t: np.ndarray, m: float = M) -> np.ndarray:
    return -(2 * T / m - G) * t**2 / 2


def test_in_process_a_fixed_parameter_after_initialization_is_refused_and_kept() -> None:
    plant = QuadBiplane(instance_name="plant")
    vr = {name: i for i, name in enumerate(plant._names)}
    plant.set_real([vr["rho"]], [0.0])
    plant.setup_experiment(0.0)
    plant.initialize()
    plant.set_real([vr["T_upper"], vr["T_lower"]], [T, T])
    z = []
    for k in range(STEPS):
        if k == STEPS // 2:
            plant.log_queue.clear()
            plant.set_real([vr["m"]], [50.0])
            plant.set_string([vr["actuation"]], ["direct-forces"])
            plant.set_real([vr["z"]], [123.0])  # an output
            errors = [msg.msg for msg in plant.log_queue if msg.status >= 3]
            assert errors == [
                "QuadBiplane: m = 50.0 refused: m is a fixed parameter, set only until initialization ends; "
                "it stays 2.0",
                "QuadBiplane: actuation = 'direct-forces' refused: actuation is a fixed parameter, set only until "
                "initialization ends; it stays 'thrust'",
                "QuadBiplane: z = 123.0 refused: z is an output; it stays " + repr(plant.values["z"]),
            ]
            assert plant.get_real([vr["m"]]) == [M] and plant.get_string([vr["actuation"]]) == ["thrust"]
        assert plant.do_step(k * H, H)
        z.append(plant.get_real([vr["z"]])[0])
    t = H * np.arange(1, STEPS + 1)
    np.testing.assert_allclose(z, _z(t), rtol=1e-9, atol=1e-12)  # still 2 kg (50 kg would fall: z > 0)


def test_through_fmi_a_fixed_parameter_after_initialization_is_fmi2_error_and_kept(
    fmu_dir: Path, tmp_path: Path
) -> None:
    path = fmu_dir / "QuadBiplane.fmu"
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path), str(tmp_path)),
        modelIdentifier="QuadBiplane",
        instanceName="m50",
    )
    _LOGS["m50"] = []
    fmu.instantiate(callbacks=logging_callbacks(_LOGS["m50"]))
    fmu.setReal([vr["rho"]], [0.0])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["m"]], [M])  # allowed in initialization mode
    fmu.exitInitializationMode()
    fmu.setReal([vr["T_upper"], vr["T_lower"]], [T, T])
    z = []
    for k in range(STEPS):
        if k == STEPS // 2:
            for setter, name, value in ((fmu.setReal, "m", 50.0), (fmu.setString, "actuation", "direct-forces")):
                with pytest.raises(FMICallException) as info:
                    setter([vr[name]], [value])
                assert info.value.status == 3  # fmi2Error, not fmi2OK
                assert any(
                    f"{name} = {value!r} refused: {name} is a fixed parameter" in text for _, text in _LOGS["m50"]
                )
            assert fmu.getReal([vr["m"]]) == [M] and fmu.getString([vr["actuation"]]) == [b"thrust"]
        fmu.doStep(k * H, H)
        z.append(fmu.getReal([vr["z"]])[0])
    np.testing.assert_allclose(z, _z(H * np.arange(1, STEPS + 1)), rtol=1e-9, atol=1e-12)
    fmu.terminate()
    fmu.freeInstance()
