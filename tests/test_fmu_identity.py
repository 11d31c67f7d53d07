"""What a third-party tool reads first: identity attributes, and start values that parse and are accepted."""

from __future__ import annotations

import math
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fmus.packaging import CATALOG, build_fmu, find
from fmus.packaging.build import GUID_NAMESPACE, project_version
from fmus.packaging.stage import sources_digest


def _root(path: Path) -> ET.Element:
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
def test_every_real_start_value_reads_back_to_the_models_default(fmu_dir: Path, spec) -> None:
    """strtod and float() of each written start give a finite double equal to the port's default."""
    root = _root(fmu_dir / f"{spec.model_identifier}.fmu")
    ports = {p.name: p for p in spec.ports()}
    checked = 0
    for sv in root.iter("ScalarVariable"):
        real = sv.find("Real")
        if real is None or real.get("start") is None:
            continue
        value = float(real.get("start"))
        assert math.isfinite(value), (sv.get("name"), real.get("start"))
        assert value == float(ports[sv.get("name")].start), sv.get("name")
        checked += 1
    assert checked == sum(1 for p in ports.values() if p.kind == "Real" and p.causality != "output")


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
def test_setting_every_start_value_from_the_xml_is_accepted(fmu_dir: Path, spec, tmp_path: Path) -> None:
    """A tool that applies the XML's start values (fmi2SetReal of each) initializes the FMU without error."""
    path = fmu_dir / f"{spec.model_identifier}.fmu"
    md = read_model_description(str(path))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path), unzipdir=str(tmp_path / "x")),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="starts",
    )
    fmu.instantiate()
    try:
        reals = [v for v in md.modelVariables if v.type == "Real" and v.start is not None]
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([v.valueReference for v in reals], [float(v.start) for v in reals])
        fmu.exitInitializationMode()
        fmu.terminate()
    finally:
        fmu.freeInstance()


def test_identity_attributes_name_the_project_and_the_guid_follows_the_sources(fmu_dir: Path, tmp_path: Path) -> None:
    for spec in CATALOG:
        root = _root(fmu_dir / f"{spec.model_identifier}.fmu")
        digest = sources_digest(spec)
        assert root.get("guid") == "{" + str(uuid.uuid5(GUID_NAMESPACE, f"{spec.model_identifier}/{digest}")) + "}"
        assert root.get("version") == project_version()
        assert root.get("generationTool").startswith(f"tailsitter-mrac {project_version()} (PythonFMU ")
        assert "tailsitter-mrac" in root.get("author") and "Copyright" in root.get("copyright")
        assert root.get("license").startswith("MIT")
        with zipfile.ZipFile(fmu_dir / f"{spec.model_identifier}.fmu") as z:
            assert "MIT License" in z.read("documentation/licenses/LICENSE.txt").decode()
    # the same sources built again: the same GUID (pythonfmu's uuid1 differed at every build)
    again = build_fmu(find("Motors"), tmp_path)
    assert _root(again).get("guid") == _root(fmu_dir / "Motors.fmu").get("guid")


MISSING_CHILD = """
import json, sys
class Block:  # the host's Python without scipy
    def find_spec(self, name, path=None, target=None):
        if name == "scipy" or name.startswith("scipy."):
            raise ImportError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, Block())
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from cosim.core.fmi import logging_callbacks
md = read_model_description(sys.argv[1])
log = []
callbacks = logging_callbacks(log)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="missing")
try:
    fmu.instantiate(callbacks=callbacks)
    print(json.dumps({"instantiated": True, "log": log}))
except Exception:
    print(json.dumps({"instantiated": False, "log": log}))
"""


def test_a_host_without_scipy_is_told_which_package_in_which_python(fmu_dir: Path) -> None:
    import json
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", MISSING_CHILD, str(fmu_dir / "MRACController.fmu")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["instantiated"] is False
    fatal = [text for status, text in result["log"] if status == "fatal"]
    assert len(fatal) == 1, result["log"]
    assert "needs the Python package 'scipy'" in fatal[0] and sys.prefix in fatal[0]


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
def test_each_fmu_runs_its_own_default_experiment_alone(fmu_dir: Path, spec) -> None:
    """A tool that simulates the FMU as shipped (its DefaultExperiment, its start values) reaches the end."""
    from fmpy import simulate_fmu

    path = fmu_dir / f"{spec.model_identifier}.fmu"
    experiment = read_model_description(str(path)).defaultExperiment
    assert (float(experiment.stopTime), float(experiment.stepSize)) == (spec.stop_time, spec.step_size)
    result = simulate_fmu(str(path))
    assert result["time"][-1] == pytest.approx(spec.stop_time)
    with zipfile.ZipFile(path) as z:
        page = z.read("documentation/index.html").decode()
    for port in spec.ports():  # every port documented, with its unit
        assert f"<td>{port.name}</td>" in page or f"<code>{port.name}</code>" in page, port.name
