"""The optional components travel: the SSP archive holds them, three engines run them, the container exposes them."""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from cosim import runner
from cosim.cli import main
from cosim.core.master import simulate
from cosim.interop import engines
from cosim.interop.container import assembly
from cosim.interop.ssp import SSD, SSV
from cosim.loop.disturbances import PRESETS, Disturbances

ALL = Disturbances("dryden", True, True)
PD_STOP = 1.0


def _pd_loop():  # noqa: ANN202 - a System
    return runner.prepare(system="closed-loop", controller="PDController", step=0.01, disturbances=ALL).system


def test_ssp_export_and_three_engines_with_wind_sensors_and_motors(fmu_dir: Path, tmp_path: Path) -> None:
    ssp = tmp_path / "windy.ssp"
    argv = ["engines", "--system", "closed-loop", "--controller", "PDController", "--fmus", str(fmu_dir)]
    argv += ["--wind", "dryden", "--sensors", "--motors", "--step", "0.01", "--stop-time", str(PD_STOP)]
    assert main([*argv, "--ssp", str(ssp)]) == 0  # every engine agrees with the master (1e-9 relative)
    # the archive: the three components, their FMUs, their presets, the links of docs/design.md section 10
    ns = {"ssd": SSD, "ssv": SSV}
    with zipfile.ZipFile(ssp) as zf:
        names = set(zf.namelist())
        assert {"resources/Wind.fmu", "resources/Sensors.fmu", "resources/Motors.fmu"} <= names
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
        motors = ET.fromstring(zf.read("resources/motors.ssv"))
    elements = {c.get("name"): c.get("source") for c in root.findall(".//ssd:Component", ns)}
    assert elements["wind"] == "resources/Wind.fmu" and elements["motors"] == "resources/Motors.fmu"
    links = {
        (f"{c.get('startElement')}.{c.get('startConnector')}", f"{c.get('endElement')}.{c.get('endConnector')}")
        for c in root.findall(".//ssd:Connection", ns)
    }
    assert {("wind.w_x", "plant.w_x"), ("plant.x", "sensors.x_true"), ("sensors.x", "controller.x")} <= links
    assert {("allocator.T_upper", "motors.T_upper_cmd"), ("motors.T_upper", "plant.T_upper")} <= links
    assert not [link for link in links if link[0].startswith("plant.") and not link[1].startswith("sensors.")]
    values = {p.get("name"): float(p[0].get("value")) for p in motors.findall(".//ssv:Parameter", ns)}
    assert values == PRESETS["motors"]
    info = engines.read_ssp(ssp)
    assert info.parameters["wind"]["W20"] == ("Real", "7.72") and info.step == 0.01
    # the loop the engines agreed on is not the calm one: the wind and the sensors moved it, the motors lag
    calm = simulate(runner.prepare(system="closed-loop", controller="PDController").system, fmu_dir, PD_STOP, 0.01)
    windy = simulate(_pd_loop(), fmu_dir, PD_STOP, 0.01)
    assert np.max(np.abs(windy["plant.x"] - calm["plant.x"])) > 1e-3
    assert np.max(np.abs(windy["motors.T_upper"] - windy["allocator.T_upper"])) > 1e-3


def test_the_container_exposes_the_wind_and_the_realized_thrusts(fmu_dir: Path) -> None:
    description = assembly(_pd_loop(), fmu_dir, 0.01)
    outputs = {(c, p): name for c, p, name in description["output"]}
    assert outputs[("wind", "w_x")] == "w_x" and outputs[("wind", "w_z")] == "w_z"
    # the allocator's command and the motors' thrust share a port name: both kept, prefixed
    assert outputs[("allocator", "T_upper")] == "allocator_T_upper"
    assert outputs[("motors", "T_upper")] == "motors_T_upper"
    assert ["allocator", "T_lower", "motors", "T_lower_cmd"] in description["link"]
    assert ["wind", "W20", "7.72"] in description["start"]
