"""Random, extreme and non-finite parameters and inputs through FMI: a result or fmi2Error, never worse."""

from __future__ import annotations

import itertools
import json
import math
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmi_drive import Driven
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strings_probe import status_of

from cosim.core.fmi import logging_callbacks
from fmus.common.state_format import MAX_BYTES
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
            # a choice's text is no item; a file with the default named trajectory is refused before it is looked up
            assert " is not one of " in errors[0] or " reads no file; " in errors[0], errors[0][:300]
        else:
            assert errors[0] == _fmpy_cut(head), (errors[0][:100], len(errors[0]))


def test_the_cli_reports_a_trajectory_file_with_percent_signs_in_one_line(fmu_dir: Path, tmp_path: Path) -> None:
    """`simulate --set reference.trajectory=csv --set reference.trajectory_file=runs/100%s.csv`: the one-line error,
    the name as typed, exit 2: the CLI's for a relative path (not in the working directory), the FMU's own (through
    its C logger) for an absolute one."""
    for name in ("runs/100%s.csv", "runs/100%.csv", "%n%n%n%n.csv"):
        for value, says in (
            (name, f"--set reference.trajectory_file={name}: no such file in the working directory {tmp_path}"),
            (str(tmp_path / name), f"trajectory_file = {str(tmp_path / name)!r} is not an existing file; allowed: "),
        ):
            proc = subprocess.run(
                [sys.executable, "-m", "cosim.cli", "simulate", "--system", "closed-loop", "--fmus", str(fmu_dir)]
                + ["--stop-time", "0.02", "--out", str(tmp_path / "out"), "--set", "reference.trajectory=csv"]
                + ["--set", f"reference.trajectory_file={value}"],
                capture_output=True,
                text=True,
                cwd=tmp_path,
                timeout=300,
            )
            lines = proc.stderr.strip().splitlines()
            assert proc.returncode == 2 and len(lines) == 1, (proc.returncode, proc.stderr[-2000:])
            assert lines[0].startswith("tailsitter: error: ") and "Traceback" not in proc.stderr
            assert says in lines[0], lines[0]


# ------------------------------------------------------------------ hostile FMU states (fmi2DeSerializeFMUstate)
STEP = 0.01
#: Inputs that move the controller's state (its gains, reference and transient models).
CONTROLLER = {"law": "mrac-pp", "theta": 1.5707963267948966, "z_user": -0.5, "vz_user": -0.4, "x_user": 0.2}


class _Payload:
    """A pickle that creates ``marker`` when it is unpickled (what pickle.loads of a state did: code ran)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):  # noqa: ANN204
        return (Path.touch, (self.marker,))


def _driven(fmu_dir: Path, workdir: Path, ident: str, name: str, parameters: dict) -> Driven:
    d = Driven(fmu_dir / f"{ident}.fmu", workdir, name)
    d.start(parameters)
    return d


def _steps(d: Driven, k0: int, n: int) -> bytes:
    """The outputs after each of n steps from step k0, as bytes (equal bytes: equal to the bit)."""
    outputs = [v.name for v in d.vars.values() if v.causality == "output" and v.type == "Real"]
    rows = []
    for k in range(k0, k0 + n):
        d.fmu.doStep(k * STEP, STEP)
        rows.extend(d.get(outputs))
    return np.array(rows).tobytes()


def _serialized(d: Driven) -> bytes:
    state = d.fmu.getFMUstate()
    blob = d.fmu.serializeFMUstate(state)
    d.fmu.freeFMUstate(state)
    return bytes(blob)


def _hostile(controller: bytes, plant: bytes, marker: Path) -> dict[str, tuple[bytes, str]]:
    """Blobs a host may hand the controller, and what its refusal says."""
    doc = json.loads(controller)
    version, build, typed = dict(doc, version=2), dict(doc, build="ts_controller_0000000000"), json.loads(controller)
    typed["state"]["values"]["x"] = "12.5"
    return {
        "truncated": (controller[: len(controller) // 2], "the blob is not JSON ("),
        "one byte": (
            controller[:1],
            "the blob is not JSON (Expecting property name enclosed in double quotes at byte 1)",
        ),
        "empty": (b"", "the blob is not JSON (Expecting value at byte 0)"),
        "oversized": (
            b" " * (MAX_BYTES + 1),
            f"the blob has {MAX_BYTES + 1} bytes, more than the limit of {MAX_BYTES}",
        ),
        "random bytes": (bytes(range(7, 256, 3)), "the blob is not UTF-8 text (byte "),
        "wrong version": (json.dumps(version).encode(), "the blob is of format version 2; this FMU reads 1"),
        "the plant's state": (plant, "the blob is a state of 'QuadBiplane', not of MRACController"),
        "another build": (json.dumps(build).encode(), "a state moves only between builds of the same sources"),
        "a pickle": (pickle.dumps(_Payload(marker)), "the blob is a pickle (the format of earlier builds)"),
        "a protocol-0 pickle": (f"cpathlib\nPath\n(S'{marker}'\ntR.".encode(), "the blob is not JSON"),
        "NaN in JSON": (controller.replace(b'"x":', b'"x":NaN,"_":', 1), "NaN is not JSON"),
        "deep": (b"[" * 100_000, "the blob nests values too deep"),
        "a string for a Real": (json.dumps(typed).encode(), "the state's x = '12.5' is not a Real"),
    }


def test_hostile_state_blobs_give_fmi2_error_and_the_run_goes_on(fmu_dir: Path, tmp_path: Path) -> None:
    """Each blob: fmi2DeSerializeFMUstate fails with fmi2Error and says why; no code runs; the run continues.

    The controller steps between the refusals: its 20 steps after them are the bytes of an undisturbed run.
    pythonfmu deserializes on the FMU's class, not an instance: with one live instance of the FMU in the process
    the refusal is at fmi2DeSerializeFMUstate; with others alive (an earlier test's, a host's second one) the
    blob is held refused and fmi2SetFMUstate refuses it with the same reason (fmus/common/fmu_state.py).
    """
    plant = _driven(fmu_dir, tmp_path, "QuadBiplane", "plant", {"T_upper": 10.0, "vx0": 3.0})
    _steps(plant, 0, 5)
    plant_blob = _serialized(plant)
    plant.free()
    calm = _driven(fmu_dir, tmp_path, "MRACController", "calm", CONTROLLER)
    _steps(calm, 0, 10)
    blob = _serialized(calm)
    expected = _steps(calm, 10, 20)
    calm.free()
    marker = tmp_path / "pickle-ran"
    c = _driven(fmu_dir, tmp_path, "MRACController", "c", CONTROLLER)
    try:
        _steps(c, 0, 10)
        for case, (hostile, reason) in _hostile(blob, plant_blob, marker).items():
            with pytest.raises(FMICallException) as info:
                state = c.fmu.deSerializeFMUstate(hostile)
                try:  # held refused: the instance refuses it when it is set
                    c.fmu.setFMUstate(state)
                finally:
                    c.fmu.freeFMUstate(state)
            assert info.value.status == 3, case  # fmi2Error, not fmi2Fatal
            errors = [text for level, text in c.log if level == "error"]
            assert errors[-1].startswith("MRACController: fmi2"), (case, errors[-1:])
            assert "refused: " in errors[-1], (case, errors[-1:])
            assert reason in errors[-1], (case, errors[-1])
            assert "\n" not in errors[-1]
            c.log.clear()
        assert not marker.exists()  # the pickle's code never ran
        assert _steps(c, 10, 20) == expected
    finally:
        c.free()


def test_a_state_that_does_not_fit_the_model_is_refused_when_set_and_the_run_goes_on(
    fmu_dir: Path, tmp_path: Path
) -> None:
    """A well-formed blob whose model state is not the controller's shape (44 gains): fmi2SetFMUstate refuses it."""
    twin = _driven(fmu_dir, tmp_path, "MRACController", "twin", CONTROLLER)
    _steps(twin, 0, 10)
    expected = _steps(twin, 10, 5)
    twin.free()
    c = _driven(fmu_dir, tmp_path, "MRACController", "c", CONTROLLER)
    try:
        _steps(c, 0, 10)
        doc = json.loads(_serialized(c))
        doc["state"]["model"]["controller"]["k"].pop()
        state = c.fmu.deSerializeFMUstate(json.dumps(doc).encode())  # the format and values are fine
        with pytest.raises(FMICallException) as info:
            c.fmu.setFMUstate(state)
        assert info.value.status == 3
        assert [text for level, text in c.log if level == "error"] == [
            "MRACController: fmi2SetFMUstate refused: model['controller']['k']: expected a list of 45 items; "
            "the instance keeps its state"
        ]
        c.fmu.freeFMUstate(state)
        assert _steps(c, 10, 5) == expected
    finally:
        c.free()


def test_with_two_instances_a_refused_blob_fails_when_set(fmu_dir: Path, tmp_path: Path) -> None:
    """pythonfmu deserializes on the FMU's class: with two live instances the refusal comes at fmi2SetFMUstate.

    The FMU cannot tell which instance asked, so it tells neither; serialized, the refused state is empty.
    """
    a = _driven(fmu_dir, tmp_path, "Reference", "a", {})
    b = _driven(fmu_dir, tmp_path, "Reference", "b", {})
    try:
        state = a.fmu.deSerializeFMUstate(b"not a state")
        with pytest.raises(FMICallException) as info:
            a.fmu.setFMUstate(state)
        assert info.value.status == 3
        assert [text for level, text in a.log if level == "error"] == [
            "Reference: fmi2SetFMUstate refused: the blob is not JSON (Expecting value at byte 0); "
            "the instance keeps its state"
        ]
        assert not [text for level, text in b.log if level == "error"]  # never told to the other instance
        assert a.fmu.serializeFMUstate(state) == b""
        a.fmu.freeFMUstate(state)
        a.fmu.doStep(0.0, STEP)
    finally:
        b.free()
        a.free()


def _trajectory(d: Driven, item: str) -> None:
    """Set the Reference's Enumeration ``trajectory`` as a host does: fmi2SetInteger of the item's value."""
    variable = d.vars["trajectory"]
    value = next(int(i.value) for i in variable.declaredType.items if i.name == item)
    d.fmu.setInteger([variable.valueReference], [value])


@pytest.fixture(scope="module")
def reference(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201 - (Driven, blob)
    d = Driven(fmu_dir / "Reference.fmu", tmp_path_factory.mktemp("ref"), "fuzzed")
    _trajectory(d, "output-tracking")
    d.start({})
    _steps(d, 0, 3)
    yield d, _serialized(d)
    d.free()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_and_mutated_blobs_never_make_the_fmu_fail_worse_than_fmi2_error(reference, data) -> None:  # noqa: ANN001
    """Random bytes are refused (fmi2Error); a valid blob cut or with a byte changed is refused or restored.

    Either way the instance steps on (fmi2OK): never fmi2Fatal, never a crash.
    """
    d, blob = reference
    kind = data.draw(st.sampled_from(["random", "cut", "byte"]))
    if kind == "random":
        hostile = data.draw(st.binary(max_size=300))
    elif kind == "cut":
        hostile = blob[: data.draw(st.integers(0, len(blob) - 1))]
    else:
        at = data.draw(st.integers(0, len(blob) - 1))
        hostile = blob[:at] + bytes([data.draw(st.integers(0, 255))]) + blob[at + 1 :]
    d.log.clear()
    statuses = [status_of(d.fmu.deSerializeFMUstate, hostile)]
    if statuses[0] == 0:
        state = d.fmu.deSerializeFMUstate(hostile)
        statuses.append(status_of(d.fmu.setFMUstate, state))
        d.fmu.freeFMUstate(state)
    else:
        assert [level for level, _ in d.log] == ["error"], d.log
    if len(statuses) == 2 and statuses[1] == 3:  # refused when set: said as errors, the state kept
        assert {level for level, _ in d.log} == {"error"}, d.log
        assert any(text.endswith("the instance keeps its state") for _, text in d.log), d.log
    if kind in ("random", "cut") and hostile != blob:  # refused, at deserialize or (other instances alive) at set
        assert 3 in statuses or hostile.strip() == blob.strip(), (hostile[:80], d.log)
    assert set(statuses) <= {0, 3}, (statuses, d.log)
    assert status_of(d.fmu.doStep, 1.0, STEP) == 0, d.log


# ------------------------------------------------------------------ the trajectory file, through the FMU
def test_the_reference_fmu_reads_a_relative_path_in_its_resources_only(
    fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """traj.csv in the host's working directory is not read; ../ out of the resources is refused (fmi2Error)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "traj.csv").write_text("time,x_user,z_user\n0,0,0\n10,5,-1\n")
    for spec, says in (
        ("traj.csv", "is not a file in the FMU's resources folder"),
        ("../../traj.csv", "leads out of the FMU's resources folder"),
    ):
        d = Driven(fmu_dir / "Reference.fmu", tmp_path / "unzip", "ref")
        _trajectory(d, "csv")
        d.set({"trajectory_file": spec})
        d.fmu.setupExperiment(startTime=0.0)
        d.fmu.enterInitializationMode()
        assert status_of(d.fmu.exitInitializationMode) == 3
        errors = [text for level, text in d.log if level == "error"]
        assert errors and errors[0].startswith(f"Reference: trajectory_file = {spec!r} {says}"), errors
        d.free(terminate=False)
