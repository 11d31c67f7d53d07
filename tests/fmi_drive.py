"""Drive one built FMU through fmpy alone (no master): the helper of the tests of Wind, Sensors and Motors."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.core.fmi import forget_callbacks, logging_callbacks


class Driven:
    """An instantiated co-simulation FMU with its variables by name; ``log`` holds its messages."""

    def __init__(self, path: Path, workdir: Path, name: str) -> None:
        md = read_model_description(str(path))
        unzip = extract(str(path), unzipdir=str(workdir / name))
        self.fmu = FMU2Slave(
            guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name
        )
        self.vars = {v.name: v for v in md.modelVariables}
        self.log: list[tuple[str, str]] = []  # (status, text) of every message of the instance
        self._callbacks = logging_callbacks(self.log)  # kept alive with the instance
        self.fmu.instantiate(callbacks=self._callbacks)

    def set(self, values: Mapping[str, float | int | str]) -> None:
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Enumeration":  # by item name (an unknown name goes as a String, for the FMU to refuse)
                items = {item.name: int(item.value) for item in v.declaredType.items}
                if isinstance(value, str) and value in items:
                    self.fmu.setInteger([v.valueReference], [items[value]])
                elif isinstance(value, str):
                    self.fmu.setString([v.valueReference], [value])
                else:
                    self.fmu.setInteger([v.valueReference], [int(value)])
            elif v.type == "String":
                self.fmu.setString([v.valueReference], [str(value)])
            elif v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(value)])
            else:
                self.fmu.setReal([v.valueReference], [float(value)])

    def get(self, names: Sequence[str]) -> list[float]:
        return list(self.fmu.getReal([self.vars[n].valueReference for n in names]))

    def start(self, parameters: Mapping[str, float | int | str], start_time: float = 0.0) -> None:
        self.set(parameters)
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def free(self, terminate: bool = True) -> None:
        if terminate:
            self.fmu.terminate()
        self.fmu.freeInstance()
        forget_callbacks(self._callbacks)


def run(
    path: Path,
    workdir: Path,
    parameters: Mapping[str, float | int | str],
    outputs: Sequence[str],
    steps: int,
    h: float,
    inputs: Mapping[str, Sequence[float]] | None = None,
) -> dict[str, np.ndarray]:
    """Outputs at ``t_k = k h``, k = 0..steps-1, with ``inputs[name][k]`` set at ``t_k`` before reading them."""
    fmu = Driven(path, workdir, f"{path.stem}_{len(list(workdir.iterdir()))}")
    fmu.start(parameters)
    rows = []
    for k in range(steps):
        if inputs:
            fmu.set({name: series[k] for name, series in inputs.items()})
        rows.append(fmu.get(outputs))
        fmu.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
    fmu.free()
    table = np.array(rows)
    return {name: table[:, i] for i, name in enumerate(outputs)}


def refusal(path: Path, workdir: Path, parameters: Mapping[str, float | int | str]) -> list[str]:
    """The error messages of an FMU that refuses ``parameters`` at exitInitializationMode with fmi2Error."""
    from fmpy.fmi1 import FMICallException

    fmu = Driven(path, workdir, f"bad_{path.stem}")
    fmu.set(parameters)
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    try:
        fmu.fmu.exitInitializationMode()
    except FMICallException as exc:
        if exc.status != 3:
            raise AssertionError(f"status {exc.status}, not fmi2Error (3)") from None
    else:
        raise AssertionError(f"{path.stem} accepted {dict(parameters)}")
    fmu.free(terminate=False)
    return [text for status, text in fmu.log if status == "error"]
