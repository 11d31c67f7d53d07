"""The optional components of the loop: off by default to the bit, wired as declared, one option each.

docs/design.md section 10.
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest

from cosim import runner
from cosim.cli import main
from cosim.core.errors import SystemDescriptionError
from cosim.core.results import Results
from cosim.core.system import Connection, System, to_json
from cosim.loop.disturbances import PRESETS, Disturbances
from cosim.loop.inprocess import InProcessMaster
from cosim.loop.systems import closed_loop, closed_loop_ideal, insert, load, open_loop
from fmus.motors.lag import Motor, MotorSpec
from fmus.plant.dynamics import PlantParameters, aero
from fmus.sensors.measurement import CHANNELS, SensorModel, SensorSpec

ALL = Disturbances("dryden", True, True)
STATE = ("x", "z", "vx", "vz", "theta", "q")
PAIRS = ("T_upper", "T_lower")


def _bits(values) -> bytes:  # noqa: ANN001
    return b"".join(struct.pack("<d", float(v)) for v in np.ravel(values))


def _links(system) -> set[tuple[str, str]]:  # noqa: ANN001
    return {(f"{c.src}.{c.src_port}", f"{c.dst}.{c.dst_port}") for c in system.connections}


# ------------------------------------------------------------------ off by default
def test_off_by_default_the_loop_is_design_section_1() -> None:
    loop = closed_loop()
    assert set(loop.components) == {"reference", "controller", "allocator", "plant"}
    links = _links(loop)
    assert not [link for link in links if link[1] in ("plant.w_x", "plant.w_z")]  # the wind inputs keep 0
    assert {("plant.x", "controller.x"), ("plant.theta", "allocator.theta")} <= links
    assert {("allocator.T_upper", "plant.T_upper"), ("allocator.T_lower", "plant.T_lower")} <= links
    assert _links(closed_loop(Disturbances())) == links and loop.parameters == {}
    for law in ("mrac", "mrac-pp"):
        plain = runner.prepare(scenario="state-tracking", law=law)
        explicit = runner.prepare(scenario="state-tracking", law=law, disturbances=Disturbances())
        assert plain.system == explicit.system and plain.label == explicit.label
        assert set(plain.system.components) == set(loop.components)


def test_compare_with_identity_components_equals_compare_without_them_to_the_bit(tmp_path: Path) -> None:
    """`compare --scenario state-tracking` with the options off, and with all three on at identity: same numbers."""
    base = ["compare", "--scenario", "state-tracking", "--engine", "inprocess", "--stop-time", "0.5"]
    assert main([*base, "--out", str(tmp_path / "off")]) == 0
    identity = {
        "wind.steady_x": 0.0,
        **{f"sensors.noise_{c}": 0.0 for c in CHANNELS},
        "motors.tau": 0.0,
        "motors.T_min": -1.7976931348623157e308,
        "motors.T_max": 1.7976931348623157e308,
    }
    sets = [x for k, v in identity.items() for x in ("--set", f"{k}={v!r}")]
    on = [*base, "--wind", "steady", "--sensors", "--motors", *sets, "--out", str(tmp_path / "on")]
    assert main(on) == 0
    for law in ("mrac", "mrac-pp"):
        off = Results.read_csv(tmp_path / "off" / law / "results.csv")
        with_them = Results.read_csv(tmp_path / "on" / law / "results.csv")
        assert len(off.time) > 50 and _bits(off.time) == _bits(with_them.time)
        assert set(off.columns) < set(with_them.columns)
        for name in off.columns:
            assert _bits(off[name]) == _bits(with_them[name]), (law, name)
        m_off = json.loads((tmp_path / "off" / law / "metrics.json").read_text())
        m_on = json.loads((tmp_path / "on" / law / "metrics.json").read_text())
        assert "disturbances" not in m_off["run"] and m_on["run"]["disturbances"] == ALL.to_json() | {"wind": "steady"}
        for key in ("L2_error", "Linf_error", "bound_ratio_max", "peak_thrust", "final_time"):
            assert m_off[key] == m_on[key], (law, key)
    text = (tmp_path / "on" / "comparison.md").read_text()
    assert "Disturbances (docs/design.md section 10, docs/disturbances.md): wind steady, sensors, motors." in text
    assert "Disturbances" not in (tmp_path / "off" / "comparison.md").read_text()


# ------------------------------------------------------------------ wiring
def test_all_three_are_wired_as_design_10_says() -> None:
    loop = closed_loop(ALL)
    assert {k: loop.components[k] for k in ("wind", "sensors", "motors")} == {
        "wind": "Wind.fmu",
        "sensors": "Sensors.fmu",
        "motors": "Motors.fmu",
    }
    links = _links(loop)
    assert {("wind.w_x", "plant.w_x"), ("wind.w_z", "plant.w_z")} <= links
    for c in STATE:
        assert (f"plant.{c}", f"sensors.{c}_true") in links and (f"sensors.{c}", f"controller.{c}") in links
    assert ("sensors.theta", "allocator.theta") in links  # the autopilot's allocator sees the measurement too
    for p in PAIRS:
        assert (f"allocator.{p}", f"motors.{p}_cmd") in links and (f"motors.{p}", f"plant.{p}") in links
    # nothing bypasses them: the plant feeds only the sensors, only the motors feed the plant's thrusts
    assert {dst.partition(".")[0] for src, dst in links if src.startswith("plant.")} == {"sensors"}
    assert {src for src, dst in links if dst in ("plant.T_upper", "plant.T_lower")} == {
        "motors.T_upper",
        "motors.T_lower",
    }
    inputs = [c.dst + "." + c.dst_port for c in loop.connections]
    assert len(inputs) == len(set(inputs))  # no input connected twice
    assert len(loop.connections) == len(closed_loop().connections) + 2 + 6 + 2
    assert loop.parameters["wind"] == PRESETS["wind dryden"] and loop.parameters["motors"] == PRESETS["motors"]
    assert loop.parameters["sensors"]["noise_theta"] == pytest.approx(math.radians(0.5))
    # Gauss-Seidel order by the declared feedthrough: plant, sensors, controller, allocator, motors (the wind and
    # the plant have none: the wind of t_k reaches the plant before its step from t_k, checked in the loop below)
    order = InProcessMaster(loop).order
    assert order.index("plant") < order.index("sensors") < order.index("controller")
    assert order.index("controller") < order.index("allocator") < order.index("motors")


def test_each_alone_and_in_other_systems() -> None:
    assert set(closed_loop(Disturbances(wind="gust")).components) == {*closed_loop().components, "wind"}
    only_motors = _links(closed_loop(Disturbances(motors=True)))
    assert ("plant.x", "controller.x") in only_motors and ("motors.T_upper", "plant.T_upper") in only_motors
    ideal = insert(closed_loop_ideal(), Disturbances("steady", True))  # the diagnostic takes wind and sensors
    assert ("sensors.x", "controller.x") in _links(ideal) and ("wind.w_x", "plant.w_x") in _links(ideal)
    with pytest.raises(SystemDescriptionError, match="motors need a connection into each of plant.T_upper"):
        insert(closed_loop_ideal(), Disturbances(motors=True))
    assert _links(insert(open_loop(), Disturbances("steady"))) == {("wind.w_x", "plant.w_x"), ("wind.w_z", "plant.w_z")}
    with pytest.raises(SystemDescriptionError, match="already has a component 'wind'"):
        insert(closed_loop(Disturbances("steady")), Disturbances("gust"))
    with pytest.raises(SystemDescriptionError, match='need the connections listed, not "auto"'):
        insert(System(dict(closed_loop().components), None, {}, "auto"), Disturbances("dryden"))
    with pytest.raises(SystemDescriptionError, match="wind = 'hurricane' is not one of steady, gust, dryden"):
        Disturbances("hurricane")


def test_in_the_loop_each_component_acts_where_it_is_declared() -> None:
    """1 s of Sec V.A, all three on: the controller sees the measurement, the plant the lagged thrust and the air."""
    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=1.0, disturbances=ALL)
    r = runner.simulate(run, Path("."), engine="inprocess")
    assert r.completed and len(r.time) == 201
    n = len(r.time)
    # sensors: the recorded measurement is SensorModel of the true plant state (the preset's noise, seed 0) ...
    spec = SensorSpec(sigma=tuple(float(PRESETS["sensors"][f"noise_{c}"]) for c in CHANNELS))
    model, measured = SensorModel(spec), []
    for k in range(n):
        y = tuple(float(r[f"plant.{c}"][k]) for c in CHANNELS)
        measured.append(model.output(y))
        model.step(y)
    for i, c in enumerate(CHANNELS):
        assert _bits(r[f"sensors.{c}"]) == _bits([m[i] for m in measured]), c
    # ... and the controller's error is that of the measurement, not of the truth
    x_ref = r["controller.x_ref"]
    np.testing.assert_allclose(r["controller.e_x"], r["sensors.x"] - x_ref, rtol=0, atol=1e-12)
    assert np.max(np.abs(r["controller.e_x"] - (r["plant.x"] - x_ref))) > 0.02
    # motors: the thrust the plant gets is the lag of the allocator's command, to the bit
    for p in PAIRS:
        motor, lagged = Motor(MotorSpec(**PRESETS["motors"])), []  # type: ignore[arg-type]
        for c in r[f"allocator.{p}"]:
            lagged.append(motor.output(float(c)))
            motor.step(float(c), run.step)
        assert _bits(r[f"motors.{p}"]) == _bits(lagged), p
        assert np.max(np.abs(r[f"motors.{p}"] - r[f"allocator.{p}"])) > 0.01
    # wind: the plant's drag at t_k is that of the airspeed over the step that led there
    p = PlantParameters.table1()
    for k in range(1, n, 20):
        state = np.array([r[f"plant.{c}"][k] for c in STATE])
        a = aero(state, p, (float(r["wind.w_x"][k - 1]), float(r["wind.w_z"][k - 1])))
        assert (r["plant.D"][k], r["plant.alpha"][k]) == (a.D, a.alpha)
    assert np.std(r["wind.w_z"]) > 0.05


# ------------------------------------------------------------------ system files and options
def test_a_system_file_turns_them_on_with_one_line(tmp_path: Path) -> None:
    short = tmp_path / "windy.json"
    short.write_text(
        json.dumps(
            {
                "system": "closed-loop",
                "disturbances": {"wind": "dryden", "sensors": True},
                "parameters": {"wind.W20": 15.43},
            }
        )
    )
    loaded = load(short)
    expected = closed_loop(Disturbances("dryden", True)).with_parameters({"wind.W20": 15.43})
    assert (loaded.components, _links(loaded), loaded.parameters) == (
        expected.components,
        _links(expected),
        expected.parameters,
    )
    full = to_json(closed_loop())  # a whole system file, plus the line
    full["disturbances"] = {"motors": True}
    full["parameters"] = {"motors.tau": 0.05, "plant.m": 2.1}
    path = tmp_path / "full.json"
    path.write_text(json.dumps(full))
    loaded = load(path)
    assert loaded.parameters["motors"]["tau"] == 0.05 and loaded.parameters["plant"] == {"m": 2.1}
    assert Connection("motors", "T_upper", "plant", "T_upper") in loaded.connections


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ({"system": "closed-loop", "disturbances": {"rain": True}}, "has no 'rain' (known: wind, sensors, motors)"),
        ({"system": "closed-loop", "disturbances": {"wind": "storm"}}, "wind = 'storm' is not one of"),
        ({"system": "closed-loop", "disturbances": {"sensors": "yes"}}, "sensors must be true or false"),
        ({"system": "closed-loop", "disturbances": ["wind"]}, '"disturbances" must be an object'),
        ({"system": "loop", "disturbances": {}}, "\"system\" = 'loop' is not one of closed-loop"),
        ({"system": "closed-loop", "components": {"plant": "QuadBiplane"}}, "drop 'components'"),
        ({"system": "closed-loop", "parameters": {"wind.W20": 1.0}}, "parameter wind.W20: no component 'wind'"),
        (
            {"components": {"plant": "QuadBiplane"}, "connections": "auto", "disturbances": {"wind": "gust"}},
            'need the connections listed, not "auto"',
        ),
    ],
)
def test_bad_system_files_fail_in_one_line(tmp_path: Path, content: dict, needle: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(content))
    with pytest.raises(SystemDescriptionError) as exc:
        load(path)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_the_options_on_the_command_line(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    argv = ["simulate", "--scenario", "state-tracking", "--engine", "inprocess", "--dry-run"]
    assert main([*argv, "--wind", "gust", "--sensors", "--motors", "--set", "wind.gust_amplitude=5"]) == 0
    out = capsys.readouterr().out
    assert "state-tracking mrac-pp (reproduction) + wind gust, sensors, motors: 7 components" in out
    run = runner.prepare(
        scenario="state-tracking", sets={"wind.gust_amplitude": "5"}, disturbances=Disturbances("gust")
    )
    assert run.system.parameters["wind"]["gust_amplitude"] == 5.0  # --set comes after the preset and wins
    assert run.system.parameters["wind"]["gust_start"] == PRESETS["wind gust"]["gust_start"]
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--wind", "hurricane"])
    assert exc.value.code == 2 and "invalid choice: 'hurricane'" in capsys.readouterr().err
    assert main(["simulate", "--system", "closed-loop-ideal", "--motors", "--dry-run", "--engine", "inprocess"]) == 2
    assert "motors need a connection into each of plant.T_upper" in capsys.readouterr().err
