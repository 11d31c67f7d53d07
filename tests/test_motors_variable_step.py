"""Motors under a varying communication step: 'state' exact for any step, 'step-mean' flagged honestly."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmi_drive import Driven

TAU, C, T0 = 0.02, 10.0, 0.0  # lag [s], the step command [N] from a thrust of 0 N
STEPS = [0.001, 0.005] * 20  # alternating 1 ms and 5 ms


def _drive(fmu_dir: Path, tmp_path: Path, output: str) -> tuple[list[float], list[float], list[tuple[str, str]]]:
    """(t_k, T_upper(t_k)) with the command 0 at t_0, then 10 N from t_1, over the alternating steps."""
    fmu = Driven(fmu_dir / "Motors.fmu", tmp_path, f"motors_{output}")
    fmu.start({"tau": TAU, "output": output})
    times, values, t = [], [], 0.0
    for k, h in enumerate(STEPS):
        fmu.set({"T_upper_cmd": T0 if k == 0 else C, "T_lower_cmd": T0})
        times.append(t)
        values.append(fmu.get(["T_upper"])[0])
        fmu.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    log = list(fmu.log)
    fmu.free()
    return times, values, log


def test_state_output_is_the_closed_form_at_every_point_of_a_varying_step(fmu_dir: Path, tmp_path: Path) -> None:
    """T(t_k) = C - (C - T0) exp(-(t_k - t_1) / tau) for t_k >= t_1, whatever the steps' lengths."""
    times, values, log = _drive(fmu_dir, tmp_path, "state")
    t1 = times[1]
    for t, v in zip(times[1:], values[1:], strict=True):
        assert v == pytest.approx(C - (C - T0) * math.exp(-(t - t1) / TAU), rel=1e-12, abs=1e-12)
    assert not [text for status, text in log if status == "warning"]


def test_step_mean_says_once_that_it_needs_a_fixed_step_and_the_flag_says_so(fmu_dir: Path, tmp_path: Path) -> None:
    _, _, log = _drive(fmu_dir, tmp_path, "step-mean")
    warnings = [text for status, text in log if status == "warning"]
    assert len(warnings) == 1 and "needs a fixed communication step" in warnings[0], warnings
    with zipfile.ZipFile(fmu_dir / "Motors.fmu") as z:
        cs = ET.fromstring(z.read("modelDescription.xml")).find("CoSimulation")
    assert cs.get("canHandleVariableCommunicationStepSize") == "false"
