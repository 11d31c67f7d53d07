"""Set String parameter values into one FMU through fmpy, in a process of its own, and print what it logged.

usage: python tests/strings_probe.py FMU_PATH UNZIP_DIR MODEL_IDENTIFIER < cases.json

``cases.json`` is a list of ``[parameter name, value]``. For each case a fresh instance gets the value
(fmi2SetString), is initialized (fmi2SetupExperiment, fmi2Enter/ExitInitializationMode) and freed. The
output is one JSON list, one entry per case: ``[name, value, statuses, log]``, where ``statuses`` are the
FMI statuses of the calls (0 for success) and ``log`` the ``[level, text]`` messages the FMU logged
through the project's callbacks (fmpy's native proxy formats them: ``%s`` with the text). Run in a child
process so that a crash in C code shows as the child's exit status instead of killing the test run.
"""

from __future__ import annotations

import json
import sys

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from cosim.core.fmi import logging_callbacks

_LOGS: dict[str, list[tuple[str, str]]] = {}


def status_of(call, *args) -> int:  # noqa: ANN001
    """0 if the call succeeded, else its FMI status (FMICallException is the only failure expected)."""
    try:
        call(*args)
        return 0
    except FMICallException as exc:
        return exc.status


def main() -> None:
    fmu, unzip, ident = sys.argv[1:4]
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    out = []
    for k, (name, value) in enumerate(json.load(sys.stdin)):
        instance = f"probe{k}"
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=ident, instanceName=instance)
        _LOGS[instance] = []
        slave.instantiate(callbacks=logging_callbacks(_LOGS[instance]))
        statuses = [status_of(slave.setString, [vr[name]], [value])]
        calls = ((slave.setupExperiment, None, 0.0), (slave.enterInitializationMode,), (slave.exitInitializationMode,))
        for call in calls:
            statuses.append(status_of(*call))
            if statuses[-1]:
                break
        if 4 not in statuses:
            slave.freeInstance()
        out.append([name, value, statuses, _LOGS.pop(instance)])
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
