"""The benchmark's floor is honest: the plain loop over the model code flies the FMU master's trajectory.

No timed assertion: the benchmark's figures are ratios of one run, reported, not tested.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cosim import runner
from cosim.bench.floor import columns, run_floor
from cosim.bench.suite import main, summarize, table
from cosim.core.master import simulate


@pytest.mark.parametrize("controller", [None, "PDController"])
def test_floor_equals_the_fmu_master_gauss_seidel(fmu_dir: Path, controller: str | None) -> None:
    """Sec V.A (MRAC-PP, reproduction preset) and the PD loop, 1 s at h = 0.005 s: every output to 1e-12."""
    if controller is None:
        run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=1.0)
    else:
        run = runner.prepare(system="closed-loop", controller=controller, step=0.005, stop_time=1.0)
    floor = run_floor(run.system, run.stop_time, run.step)
    master = simulate(run.system, fmu_dir, run.stop_time, run.step, coupling="gauss-seidel")
    assert floor.completed and master.completed
    assert list(floor.columns) == columns(run.system)
    assert [c for c in master.columns if c in floor.columns] == list(floor.columns)  # the models' own outputs
    np.testing.assert_array_equal(floor.time, master.time)
    for name in floor.columns:
        scale = max(1.0, float(np.max(np.abs(master[name]))))
        assert np.max(np.abs(floor[name] - master[name])) <= 1e-12 * scale, name


def test_floor_stops_where_the_master_stops(fmu_dir: Path) -> None:
    """The literal preset leaves its constraint set: both loops stop at the same step, with the same reason."""
    run = runner.prepare(scenario="state-tracking", law="mrac-pp", preset="literal", stop_time=2.0, step=0.01)
    floor = run_floor(run.system, run.stop_time, run.step)
    master = simulate(run.system, fmu_dir, run.stop_time, run.step)
    assert not floor.completed and not master.completed
    assert floor.time[-1] == master.time[-1]
    assert "h_e" in floor.stop_reason and "h_e" in master.stop_reason


def test_summary_ratios_and_table() -> None:
    cases = {
        "floor": {"wall_s": [1.0, 2.0, 3.0], "completed": True, "t_end": 10.0, "reason": "completed"},
        "master-gs": {"wall_s": [2.0, 2.4, 9.0], "completed": True, "t_end": 10.0, "reason": "completed"},
        "fmpy.ssp": {"wall_s": [0.1], "completed": False, "t_end": 0.0, "reason": "refused"},
        "libcosim": {"wall_s": [4.0, 4.8], "completed": True, "t_end": 10.0, "reason": "completed"},
    }
    block = summarize(cases, 10.0)
    assert block["fastest_peer"] == "libcosim"  # fmpy.ssp did not complete: it is not a peer to beat
    assert cases["master-gs"]["over_floor"] == pytest.approx(1.2)
    assert cases["master-gs"]["over_fastest_peer"] == pytest.approx(2.4 / 4.4)
    assert cases["floor"]["sim_s_per_wall_s"] == pytest.approx(5.0)
    text = table("t", block)
    assert "no, at 0 s" in text and "fmpy.ssp: refused" in text


def test_bench_cli_writes_the_json(fmu_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bench.json"
    args = ["--fmus", str(fmu_dir), "--json", str(out), "--runs", "1", "--stop-time", "0.05", "--no-scaling"]
    assert main([*args, "--same-process"]) == 0  # the default, a child per run, is tested below on two cases
    doc = json.loads(out.read_text())
    assert {"master_over_floor", "master_over_fastest_peer"} <= set(doc)
    assert not doc["isolated"]
    va = doc["loops"]["V.A"]["cases"]
    assert set(va) == {"bare", "floor", "inprocess", "master-gs", "master-jacobi", "fmpy.ssp", "libcosim", "ecos"}
    h = doc["loops"]["V.A"]["step"]
    assert va["floor"]["us_per_step"] == pytest.approx(va["floor"]["median_s"] / (0.05 / h) * 1e6)
    assert va["master-gs"]["completed"] and va["libcosim"]["completed"] and va["ecos"]["completed"]
    assert not va["fmpy.ssp"]["completed"]  # its inputs are 0.0 over the first step: the controller refuses it
    assert doc["loops"]["PD"]["cases"]["fmpy.ssp"]["completed"]
    fmi = doc["fmi_floor"]
    for name, c in fmi["components"].items():  # the empty FMUs have the ports the master exchanges
        r = fmi["per_call_us"]["pythonfmu"][name]
        assert (r["n_in"], r["n_out"]) == (len(c["inputs"]), len(c["outputs"]))
        assert (r["set_real"] == r["set_real"]) == bool(c["inputs"])  # timed only where the master sets
        assert r["do_step"] > 0.0 and r["get_real"] > 0.0
    cost = fmi["per_step_us"]["pythonfmu"]
    assert fmi["master_overhead_over_pythonfmu"] == pytest.approx(fmi["master_overhead_us_per_step"] / cost)
    for case in ("bare", "floor", "inprocess", "master-gs"):  # our engines time their loop too; the peers do not
        c = va[case]
        assert len(c["loop_s"]) == 1 and 0.0 < c["loop_s"][0] < c["wall_s"][0]
        assert c["loop_us_per_step"] == pytest.approx(c["loop_s"][0] / (0.05 / h) * 1e6)
        assert c["setup_s"] == pytest.approx(c["wall_s"][0] - c["loop_s"][0])
    assert "loop_s" not in va["libcosim"] and va["libcosim"]["loop_us_per_step"] is None
    loop = va["master-gs"]["loop_us_per_step"] - va["floor"]["loop_us_per_step"]
    assert fmi["master_loop_overhead_us_per_step"] == pytest.approx(loop)
    transport = va["master-gs"]["loop_us_per_step"] - va["inprocess"]["loop_us_per_step"]
    assert fmi["transport_loop_over_pythonfmu"] == pytest.approx(transport / cost)
    out = capsys.readouterr().out
    assert "master/floor" in out and "FMI floor" in out


def test_master_makes_the_counted_fmi_calls_per_step(fmu_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The calls per step the FMI floor is priced at are the master's: one fmi2Set<Kind> per connected kind (none
    to the reference, which has no inputs), one fmi2DoStep, one fmi2Get<Kind> per kind of output, per FMU."""
    from cosim.bench.fmi_cost import loop_ports
    from cosim.core.fmi import FmiStepper

    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=0.1)
    loop = loop_ports(run.system, fmu_dir)
    assert loop["reference"]["inputs"] == [] and loop["reference"]["calls"] == 2
    assert loop["plant"]["inputs"] == ["T_upper", "T_lower"]  # the wind inputs are not connected in V.A
    counts: dict[str, int] = {}
    instantiate = FmiStepper.instantiate

    def counting(self: FmiStepper) -> None:  # every C function the step uses, wrapped to count its calls
        instantiate(self)

        def count(f):  # noqa: ANN001, ANN202
            def call(*args):  # noqa: ANN002, ANN202
                counts[self.name] = counts.get(self.name, 0) + 1
                return f(*args)

            return call

        self._setters = [(k, count(f), *rest) for k, f, *rest in self._setters]
        self._getters = [(k, count(f), *rest) for k, f, *rest in self._getters]
        self._do_step = count(self._do_step)

    monkeypatch.setattr(FmiStepper, "instantiate", counting)
    totals = []
    for stop in (0.05, 0.1):  # 10 and 20 steps of 5 ms: the difference is what 10 steps cost
        counts.clear()
        assert simulate(run.system, fmu_dir, stop, run.step, coupling="gauss-seidel").completed
        totals.append(dict(counts))
    steps = round(0.05 / run.step)
    assert {n: (totals[1][n] - totals[0][n]) / steps for n in loop} == {n: c["calls"] for n, c in loop.items()}


def test_scaling_child_reports_rss(fmu_dir: Path) -> None:
    from cosim.bench.suite import scaling

    rows = scaling(fmu_dir, cases=("floor",), stops=(0.05,))
    assert rows[0]["completed"] and rows[0]["rows"] == 11 and rows[0]["peak_rss_mib"] > 10


@pytest.mark.parametrize("controller", [None, "PDController"])
def test_the_bare_loop_and_the_in_process_engine_fly_the_floor_to_the_bit(controller: str | None) -> None:
    """bare (no kernel), floor (kernel, the models' code), in process (kernel, the slave classes): one trajectory."""
    from cosim.bench.floor import run_bare
    from cosim.loop.inprocess import InProcessMaster

    if controller is None:
        run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=1.0)
    else:
        run = runner.prepare(system="closed-loop", controller=controller, step=0.005, stop_time=1.0)
    floor = run_floor(run.system, run.stop_time, run.step)
    bare = run_bare(run.system, run.stop_time, run.step)
    with InProcessMaster(run.system) as kernel:
        inproc = kernel.run(run.stop_time, run.step)
    assert floor.completed and bare.completed and inproc.completed
    assert list(bare.columns) == list(floor.columns)
    for name in floor.columns:
        np.testing.assert_array_equal(bare[name], floor[name], err_msg=name)
        np.testing.assert_array_equal(inproc[name], floor[name], err_msg=name)


def test_isolated_runs_are_timed_in_their_own_process(fmu_dir: Path, tmp_path: Path) -> None:
    """The bench's default: each run in a fresh child (cosim.bench.isolate), timed there, end to end and its loop;
    the child's outcome is the run's (the floor and the master fly 0.05 s of V.A; a broken SSP is reported)."""
    from cosim.bench.isolate import isolated_runners
    from cosim.bench.suite import summarize, time_cases

    runners = isolated_runners("V.A", ("floor", "master-gs", "libcosim"), 0.05, fmu_dir, tmp_path / "no.ssp", tmp_path)
    cases = time_cases(runners, 1, log=lambda s: None)
    for case in ("floor", "master-gs"):
        c = cases[case]
        assert c["completed"] and c["t_end"] == pytest.approx(0.05)
        assert 0.0 < c["loop_s"][0] < c["wall_s"][0] < 30.0  # the child's clock: the run, not the interpreter's start
    assert not cases["libcosim"]["completed"] and cases["libcosim"]["reason"]  # no SSP there: refused, not hidden
    block = summarize(cases, 0.05, 0.005)
    assert block["cases"]["master-gs"]["loop_us_per_step"] == pytest.approx(cases["master-gs"]["loop_s"][0] / 10 * 1e6)
