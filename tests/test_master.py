"""The fmpy master: same answer as the model code called directly, both couplings, clear errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.core.errors import SystemDescriptionError
from cosim.core.master import Master, simulate
from cosim.core.results import Results
from cosim.core.system import Connection, System, parse
from cosim.loop.systems import open_loop
from fmus.allocator.allocation import allocate
from fmus.plant.dynamics import PlantParameters, initial_state, step

F = {"F_X": 3.0, "F_Z": 21.0, "M_y": 0.02, "theta_cmd": 1.45}
H, STOP, H_MAX = 0.01, 3.0, 1e-3


def _plant_allocator() -> System:
    c = Connection
    conns = [
        c("allocator", "T_upper", "plant", "T_upper"),
        c("allocator", "T_lower", "plant", "T_lower"),
        c("plant", "theta", "allocator", "theta"),
    ]
    params = {"allocator": dict(F)}
    return System({"plant": "QuadBiplane.fmu", "allocator": "ThrustAllocator.fmu"}, conns, params, "pa")


def _direct(delay: int) -> np.ndarray:
    """The same loop with the model code called directly; ``delay`` steps of delay on theta (Jacobi: 1)."""
    p = PlantParameters.table1()
    theta_max = math.radians(35.0)
    x = initial_state(0.0, 0.0, 0.0, 0.0, math.pi / 2, 0.0)
    thetas = [x[4]]
    zs = [x[1]]
    for k in range(int(round(STOP / H))):
        theta_seen = thetas[max(0, k - delay)]
        tu, tl, _, _ = allocate(F["F_X"], F["F_Z"], F["M_y"], F["theta_cmd"], theta_seen, 0.5, theta_max)
        x = step(x, tu, tl, p, H, H_MAX)
        thetas.append(x[4])
        zs.append(x[1])
    return np.array(zs)


def test_gauss_seidel_loop_equals_the_model_code_called_directly(fmu_dir: Path) -> None:
    r = simulate(_plant_allocator(), fmu_dir, STOP, H)
    assert r.completed
    z = _direct(delay=0)
    assert abs(z[-1]) > 0.5  # the loop really moves
    np.testing.assert_allclose(r["plant.z"], z, rtol=0, atol=1e-12)


def test_jacobi_adds_one_step_of_delay_through_the_feedthrough_allocator(fmu_dir: Path) -> None:
    r = simulate(_plant_allocator(), fmu_dir, STOP, H, coupling="jacobi")
    np.testing.assert_allclose(r["plant.z"], _direct(delay=1), rtol=0, atol=1e-12)
    assert np.max(np.abs(r["plant.z"] - _direct(delay=0))) > 1e-6


def test_gauss_seidel_orders_by_declared_dependencies(fmu_dir: Path) -> None:
    with Master(_plant_allocator(), fmu_dir) as m:
        assert m.order == ["plant", "allocator"]


def test_open_loop_free_fall_through_the_master(fmu_dir: Path) -> None:
    system = open_loop().with_parameters({"plant.T_upper": 0.0, "plant.T_lower": 0.0, "plant.rho": 0.0})
    r = simulate(system, fmu_dir, 2.0, 0.05)
    np.testing.assert_allclose(r["plant.z"], 9.81 * r.time**2 / 2, rtol=0, atol=1e-10)
    assert r.units["plant.z"] == "m" and r.units["plant.theta"] == "rad"


def test_results_csv_round_trip(fmu_dir: Path, tmp_path: Path) -> None:
    r = simulate(_plant_allocator(), fmu_dir, 1.0, H)
    r.write_csv(tmp_path / "results.csv")
    back = Results.read_csv(tmp_path / "results.csv")
    assert list(back.columns) == list(r.columns)
    for name in r.columns:
        np.testing.assert_array_equal(back[name], r[name])
    assert back.units == r.units


def test_a_run_past_a_limit_stops_cleanly_and_keeps_its_results(fmu_dir: Path) -> None:
    system = open_loop().with_parameters({"plant.T_upper": 15.0, "plant.T_lower": 15.0})
    r = simulate(system, fmu_dir, 10.0, 0.01, max_abs={"plant.z": 1.0})
    assert not r.completed
    assert "plant.z" in r.stop_reason and "limit" in r.stop_reason
    assert abs(r["plant.z"][-1]) > 1.0 and np.all(np.abs(r["plant.z"][:-1]) <= 1.0)
    assert 0.5 < r.time[-1] < 10.0


def test_missing_port_is_named(fmu_dir: Path) -> None:
    system = parse(
        {
            "components": {"plant": "QuadBiplane", "allocator": "ThrustAllocator"},
            "connections": [["allocator.T_upperX", "plant.T_upper"]],
        }
    )
    with pytest.raises(SystemDescriptionError, match="has no variable 'T_upperX'"):
        Master(system, fmu_dir)


def test_output_to_output_is_refused(fmu_dir: Path) -> None:
    system = parse({"components": {"plant": "QuadBiplane", "b": "QuadBiplane"}, "connections": [["plant.z", "b.x"]]})
    with pytest.raises(SystemDescriptionError, match=r"b\.x is an output, not an input"):
        Master(system, fmu_dir)


def test_type_mismatch_is_named(fmu_dir: Path, tmp_path: Path) -> None:
    from pythonfmu import FmuBuilder

    src = tmp_path / "counter_source.py"
    src.write_text(
        "from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Integer\n"
        "class CounterSource(Fmi2Slave):\n"
        "    def __init__(self, **kw):\n"
        "        super().__init__(**kw)\n"
        "        self.n = 0\n"
        "        v = Integer('n', causality=Fmi2Causality.output, variability=Fmi2Variability.discrete)\n"
        "        self.register_variable(v)\n"
        "    def do_step(self, t, h):\n"
        "        self.n += 1\n"
        "        return True\n"
    )
    counter = FmuBuilder.build_FMU(src, dest=tmp_path, needsExecutionTool="false")
    system = parse(
        {
            "components": {"plant": "QuadBiplane", "counter": str(counter)},
            "connections": [["counter.n", "plant.T_upper"]],
        }
    )
    with pytest.raises(SystemDescriptionError, match="type mismatch, Integer output to Real input"):
        Master(system, fmu_dir)


def test_algebraic_loop_is_refused(fmu_dir: Path) -> None:
    system = parse(
        {
            "components": {"a": "ThrustAllocator", "b": "ThrustAllocator"},
            "connections": [["a.T_upper", "b.F_X"], ["b.T_upper", "a.F_X"]],
        }
    )
    with pytest.raises(SystemDescriptionError, match="algebraic loop"):
        Master(system, fmu_dir)


def test_unknown_parameter_and_connected_input_are_refused(fmu_dir: Path) -> None:
    with pytest.raises(SystemDescriptionError, match="has no variable 'mm'"):
        Master(open_loop().with_parameters({"plant.mm": 1.0}), fmu_dir)
    with pytest.raises(SystemDescriptionError, match="is connected from allocator.T_upper"):
        Master(_plant_allocator().with_parameters({"plant.T_upper": 1.0}), fmu_dir)


def test_auto_connection_matches_ports_by_name(fmu_dir: Path) -> None:
    system = parse({"components": {"plant": "QuadBiplane", "allocator": "ThrustAllocator"}, "connections": "auto"})
    with Master(system.with_parameters({f"allocator.{k}": v for k, v in F.items()}), fmu_dir) as m:
        got = {str(c) for c in m.connections}
    assert got == {str(c) for c in _plant_allocator().connections}


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_fmu_master_equals_in_process_master_to_the_bit(fmu_dir: Path, coupling: str) -> None:
    """Two masters, one through FMI (C, ctypes, pythonfmu) and one calling the slave classes directly."""
    from cosim.loop.inprocess import InProcessMaster

    fmi = simulate(_plant_allocator(), fmu_dir, STOP, H, coupling=coupling)
    direct = InProcessMaster(_plant_allocator(), coupling).run(STOP, H)
    assert list(fmi.columns) == list(direct.columns)
    for name in fmi.columns:
        np.testing.assert_array_equal(fmi[name], direct[name], err_msg=name)


def test_a_non_finite_input_is_refused_with_the_fmu_the_input_and_the_time(fmu_dir: Path) -> None:
    r = simulate(open_loop().with_parameters({"plant.T_upper": float("nan")}), fmu_dir, 1.0, 0.01)
    assert not r.completed
    assert r.stop_reason.startswith("plant refused the step at t = 0 s")
    assert "input T_upper = nan" in r.stop_reason and "not finite" in r.stop_reason


def test_stop_on_ground_stops_after_take_off_once_below_z_0(fmu_dir: Path) -> None:
    # start 1 m up (airborne) on thrusts below the weight: it sinks through z = 0
    system = open_loop().with_parameters({"plant.z0": -1.0, "plant.T_upper": 9.0, "plant.T_lower": 9.0})
    r = simulate(system, fmu_dir, 10.0, 0.01, stop_on_ground=True)
    assert not r.completed and r.stop_reason.startswith("hit the ground: plant.z = ")
    assert r["plant.z"][-1] > 0.0 and np.all(r["plant.z"][:-1] <= 0.0)
    free = simulate(system, fmu_dir, 10.0, 0.01)
    assert free.completed and free["plant.z"][-1] > 1.0  # without the rule it falls through z = 0


def test_runs_through_the_fmus_leave_the_hosts_sys_path_as_they_found_it(fmu_dir: Path) -> None:
    """pythonfmu puts each instance's resources folder first on sys.path and never takes it off: three V.A runs
    of 0.1 s used to leave 12 entries (4 FMUs x 3 runs), folders deleted with their runs, at the front of the
    path every later import searches. The master takes each freed instance's entry off (cosim.core.fmi); the
    runs still fly the same trajectory to the bit (the second and third reuse the modules the first imported)."""
    import sys

    from cosim import runner

    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=0.1)
    before = list(sys.path)
    first = simulate(run.system, fmu_dir, 0.1, run.step)
    for _ in range(2):
        again = simulate(run.system, fmu_dir, 0.1, run.step)
        assert sys.path == before
        assert again.completed and all(np.array_equal(again[c], first[c]) for c in first.columns)
