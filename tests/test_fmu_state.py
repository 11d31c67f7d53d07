"""FMU state: get/set and serialize/deserialize give bit-identical continuations, for every FMU."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fmus.packaging import CATALOG

#: Inputs and parameters that make each model's state move.
SETTINGS = {
    "QuadBiplane": {"T_upper": 10.0, "T_lower": 10.3, "vx0": 3.0, "theta0": 1.3},
    "ThrustAllocator": {"F_X": 3.0, "F_Z": 20.0, "M_y": 0.4, "theta_cmd": 1.4, "theta": 1.5},
    "Reference": {},
    "MRACController": {
        "law": "mrac-pp",
        "K_hat0_scale": 1.0,
        "theta": 1.5707963267948966,
        "z_user": -0.5,
        "vz_user": -0.4,
        "x_user": 0.2,
    },
    "PDController": {"x_user": 0.2, "z_user": -0.5, "vx": 0.1, "theta": 1.5},
    "Wind": {"W20": 15.0, "gust_amplitude": 2.0, "gust_start": 0.2, "gust_shape": "pulse"},
    "Sensors": {"noise_x": 0.1, "noise_q": 0.01, "bias_z": 0.5, "x_true": 1.0},
    "Motors": {"tau": 0.03, "T_max": 12.0, "T_upper_cmd": 15.0},  # constant commands: at equilibrium
}
H = 0.01


class Instance:
    def __init__(self, path: Path, workdir: Path, name: str, **extra: float | str) -> None:
        md = read_model_description(str(path))
        self.md = md
        unzip = extract(str(path), unzipdir=str(workdir / name))
        self.fmu = FMU2Slave(
            guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name
        )
        self.vrs = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
        self.outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.fmu.instantiate()
        self.initialize(**extra)

    def initialize(self, **extra: float | str) -> None:
        settings = {**SETTINGS[self.md.coSimulation.modelIdentifier], **extra}
        for key, value in settings.items():
            vr, kind = self.vrs[key]
            if kind in ("String", "Enumeration"):
                self.fmu.setString([vr], [value])
            else:
                self.fmu.setReal([vr], [value])
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def run(self, k0: int, n: int) -> np.ndarray:
        rows = []
        for k in range(k0, k0 + n):
            self.fmu.doStep(k * H, H)
            rows.append(self.fmu.getReal(self.outputs))
        return np.array(rows)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
def test_state_round_trips_are_bit_identical(fmu_dir: Path, tmp_path: Path, spec) -> None:
    path = fmu_dir / f"{spec.model_identifier}.fmu"
    md = read_model_description(str(path))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    a = Instance(path, tmp_path, "a")
    b = Instance(path, tmp_path, "b")
    try:
        a.run(0, 20)
        state = a.fmu.getFMUstate()
        first = a.run(20, 30)
        a.fmu.setFMUstate(state)
        again = a.run(20, 30)
        np.testing.assert_array_equal(first, again)
        blob = a.fmu.serializeFMUstate(state)
        a.fmu.freeFMUstate(state)
        fresh = b.fmu.deSerializeFMUstate(blob)
        b.fmu.setFMUstate(fresh)
        moved = b.run(20, 30)
        np.testing.assert_array_equal(first, moved)
        b.fmu.freeFMUstate(fresh)
        # stateless, or (Motors) at equilibrium with constant commands: the outputs follow the inputs
        if spec.model_identifier not in ("ThrustAllocator", "PDController", "Motors"):
            assert np.max(np.abs(first[-1] - first[0])) > 0, "the state did not move: the test would prove nothing"
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
def test_reset_and_reinstantiation_repeat_the_first_run_to_the_bit(fmu_dir: Path, tmp_path: Path, spec) -> None:
    path = fmu_dir / f"{spec.model_identifier}.fmu"
    a = Instance(path, tmp_path, "a")
    first = a.run(0, 40)
    a.fmu.reset()
    a.initialize()
    np.testing.assert_array_equal(a.run(0, 40), first)
    a.close()
    again = Instance(path, tmp_path, "again")
    np.testing.assert_array_equal(again.run(0, 40), first)
    again.close()


def test_instances_with_different_parameters_run_side_by_side(fmu_dir: Path, tmp_path: Path) -> None:
    path = fmu_dir / "QuadBiplane.fmu"
    solo = {}
    for m in (2.0, 3.0):
        inst = Instance(path, tmp_path, f"solo{m}")
        inst.fmu.reset()
        inst.initialize(m=m)
        solo[m] = inst.run(0, 50)
        inst.close()
    light, heavy = Instance(path, tmp_path, "light"), Instance(path, tmp_path, "heavy")
    light.fmu.reset()
    light.initialize(m=2.0)
    heavy.fmu.reset()
    heavy.initialize(m=3.0)
    rows = {2.0: [], 3.0: []}
    for k in range(50):
        for m, inst in ((2.0, light), (3.0, heavy)):
            rows[m].extend(inst.run(k, 1))
    light.close()
    heavy.close()
    np.testing.assert_array_equal(np.array(rows[2.0]), solo[2.0])
    np.testing.assert_array_equal(np.array(rows[3.0]), solo[3.0])
    assert np.max(np.abs(solo[2.0] - solo[3.0])) > 1e-3


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
def test_state_is_the_models_evolving_state_and_small(spec) -> None:
    """What a state holds: the port values, the adapter's flags and the model's declared state, nothing built.

    4a9d2cd deep-copied every attribute a model added (the controller's design matrices, ~22 kB serialized);
    each model now declares its evolving state (model_state): plant state and wind, reference clock, controller
    gains and reference/transient model states, nothing for the stateless models. The disturbance FMUs (wind,
    sensors, motors) declare none yet and keep the deep copy (their turbulence and noise streams, ~10 kB).
    Serialized, parameters still at their start values are left out (and restored from the declarations).
    """
    import importlib

    cls = getattr(importlib.import_module(f"fmus.{spec.package}.slave"), spec.model_identifier)
    s = cls(instance_name="x")
    vr = {name: i for i, name in enumerate(s._names)}
    for name, value in SETTINGS[spec.model_identifier].items():
        (s.set_string if isinstance(value, str) else s.set_real)([vr[name]], [value])
    s.setup_experiment(0.0)
    s.exit_initialization_mode()
    outputs = [vr[p.name] for p in cls.PORTS if p.causality == "output" and p.kind == "Real"]
    for k in range(20):
        s.get_real(outputs)
        s.do_step(k * H, H)
    state = s._get_fmu_state()
    assert state.owner == (spec.model_identifier, "fmus") and state.values == s.values
    assert state.adapter == {"_dirty": True, "_ready": True, "_initialized": True, "start_time": 0.0, "refusal": None}
    expected = {
        "QuadBiplane": lambda m: isinstance(m, list) and len(m) == 8,  # x_p and the wind of the last step
        "Reference": lambda m: isinstance(m, float) and m == pytest.approx(20 * H),
        "ThrustAllocator": lambda m: m is None,
        "PDController": lambda m: m is None,
        "MRACController": lambda m: (
            set(m) == {"controller", "time"}
            and {k: len(v) for k, v in m["controller"].items() if isinstance(v, list)}
            == {"x_ref": 6, "e_tr": 6, "k": 45}
        ),
    }
    #: Models that declare no state: every attribute they added, deep-copied (PortSlave.model_state's default).
    copied = {"Wind": {"field", "time"}, "Sensors": {"model"}, "Motors": {"motors"}}
    if spec.model_identifier in copied:
        added = {k for k in vars(s) if k not in s._fixed_attributes}
        assert set(state.model) == added and copied[spec.model_identifier] <= added
    else:
        assert expected[spec.model_identifier](state.model), state.model
    blob = s._fmu_state_to_bytes(state)
    if spec.model_identifier not in copied:  # the design matrices (~22 kB) are not in it
        assert len(blob) < 4096, f"{len(blob)} bytes"  # JSON: repr of ~120 floats for the controller, 2.1 kB
    # the serialized state restores every port value, and continues as the original
    assert s._fmu_state_from_bytes(blob).values == state.values
    after = []
    for k in range(20, 25):
        after.append(s.get_real(outputs))
        s.do_step(k * H, H)
    s._set_fmu_state(s._fmu_state_from_bytes(blob))
    again = []
    for k in range(20, 25):
        again.append(s.get_real(outputs))
        s.do_step(k * H, H)
    assert again == after


def _bits(rows: np.ndarray) -> bytes:
    return np.ascontiguousarray(rows, dtype=np.float64).tobytes()


@pytest.mark.parametrize(
    ("ident", "extra"),
    [("MRACController", {"law": law}) for law in ("mrac", "mrac-pp", "mrac-output", "mrac-pp-output")]
    + [("QuadBiplane", {})],
    ids=["mrac", "mrac-pp", "mrac-output", "mrac-pp-output", "plant"],
)
def test_a_deserialized_state_continues_the_run_to_the_bit(fmu_dir: Path, tmp_path: Path, ident: str, extra) -> None:  # noqa: ANN001
    """Serialized at step 10, deserialized into a fresh instance: its next 20 steps are the uninterrupted run's bytes.

    The controller under each of its laws (state laws (7)-(8), (23), (29)-(30); output laws), and the plant.
    """
    path = fmu_dir / f"{ident}.fmu"
    a = Instance(path, tmp_path, "a", **extra)
    a.run(0, 10)  # 0.3 s in all: the output laws leave the constraint set at 0.39 s with these inputs
    state = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(state)
    a.fmu.freeFMUstate(state)
    first = a.run(10, 20)
    a.close()
    b = Instance(path, tmp_path, "b", **extra)  # the one live instance: a refusal would be fmi2Error here
    b.run(0, 3)  # elsewhere in its own run
    restored = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(restored)
    b.fmu.freeFMUstate(restored)
    again = b.run(10, 20)
    b.close()
    assert _bits(again) == _bits(first)
    assert np.max(np.abs(first[-1] - first[0])) > 0, "the state did not move: the test would prove nothing"
