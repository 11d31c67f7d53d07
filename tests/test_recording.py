"""Recording thins the table, never the run: --output-interval and --record, a system file's "recording", a
campaign's trajectory interval, and the kernel's memory bound in cells (issue #24)."""

from __future__ import annotations

import ast
import hashlib
import json
import re
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from cosim import runner
from cosim.campaign.spec import SpecError, parse_spec
from cosim.campaign.tasks import Task, run_task
from cosim.cli import main
from cosim.core import grid
from cosim.core.errors import SystemDescriptionError
from cosim.core.grid import TimeGrid
from cosim.core.kernel import Kernel
from cosim.core.results import Results
from cosim.core.selection import Recording
from cosim.core.stepper import CallFailed, Stepper
from cosim.core.system import read
from cosim.core.variables import Interface, Variable
from cosim.paper.columns import FIGURE_COLUMNS, METRIC_COLUMNS

VA = ["--scenario", "state-tracking", "--law", "mrac-pp", "--stop-time", "0.5", "--step", "0.001"]


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_an_output_interval_thins_results_csv_and_leaves_every_metric_to_the_bit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """V.A, 0.5 s at 1 ms with --output-interval 0.01: 51 rows (t_0 and each 10th step, the last among them), the
    columns asked and those the metrics and figures read, each value the full run's; metrics.json the full run's."""
    out = tmp_path / "thin"
    argv = ["simulate", *VA, "--engine", "inprocess", "--output-interval", "0.01", "--record", "controller.e_*"]
    assert main([*argv, "--out", str(out)]) == 0
    run = runner.prepare(scenario="state-tracking", law="mrac-pp", stop_time=0.5, step=0.001)
    full = runner.simulate(run, Path("."), engine="inprocess")
    written = json.loads((out / "metrics.json").read_text())
    expected = json.loads(json.dumps(runner.run_metrics(run, full)))  # what metrics.json holds without the option
    assert written["run"].pop("recording") == {"output_interval": 0.01, "record": ["controller.e_*"]}
    written.pop("wall_time_s"), expected.pop("wall_time_s")
    assert written == expected and written["L2_error"] is not None and written["bound_ratio_max"] is not None

    thin = Results.read_csv(out / "results.csv")
    np.testing.assert_array_equal(thin.time, full.time[::10])
    assert len(thin.time) == 51 and thin.time[-1] == 0.5
    wanted = {c for c in full.columns if c.startswith("controller.e_")}
    wanted |= set(METRIC_COLUMNS) | set(FIGURE_COLUMNS) | set(runner.LAST_SECONDS_COLUMNS)
    assert list(thin.columns) == [c for c in full.columns if c in wanted]  # the kernel's order, nothing else
    assert "plant.vx" not in thin.columns and "controller.h_e" not in thin.columns
    for name, values in thin.columns.items():
        np.testing.assert_array_equal(values, full[name][::10], err_msg=name)
    units = (out / "units.csv").read_text().splitlines()
    assert len(units) == 2 + len(thin.columns)  # header, time, one line per recorded column


def test_compare_thins_every_laws_results_csv_and_keeps_its_metrics(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    argv = ["compare", "--laws", "mrac", "mrac-pp", "--stop-time", "0.1", "--step", "0.001", "--engine", "inprocess"]
    assert main([*argv, "--output-interval", "0.02", "--record", "plant.v*", "--out", str(out)]) == 0
    assert (
        "Each law's results.csv: a row every 0.02 s and the last; the columns plant.v*, and those needed"
        in (out / "comparison.md").read_text()
    )
    for law in ("mrac", "mrac-pp"):
        thin = Results.read_csv(out / law / "results.csv")
        assert list(thin.time) == list(TimeGrid(0.0, 0.1, 0.001).times[::20])
        assert {"plant.vx", "plant.vz", "controller.eMe"} <= set(thin.columns) and "plant.q" not in thin.columns
        run = runner.prepare(scenario="state-tracking", law=law, stop_time=0.1, step=0.001)
        full = runner.run_metrics(run, runner.simulate(run, Path("."), engine="inprocess"))
        written = json.loads((out / law / "metrics.json").read_text())
        keys = ("L2_error", "Linf_error", "bound_ratio_max", "peak_thrust", "lowest_altitude", "final_time")
        assert [written[k] for k in keys] == [full[k] for k in keys] and written["L2_error"] is not None


class Counter(Stepper):
    """A unit with an output of each FMI 2.0 type that refuses its step from ``fail_at`` on (FMI 2.0 section 4.2.3)."""

    def __init__(self, name: str, fail_at: float) -> None:
        kinds = {"clock": "Real", "count": "Integer", "even": "Boolean", "label": "String", "mode": "Enumeration"}
        items = (("slow", 1), ("fast", 2))
        variables = {
            n: Variable(n, i, t, "output", items=items if t == "Enumeration" else ())
            for i, (n, t) in enumerate(kinds.items())
        }
        self._declare(Interface(name, variables, {}))
        self.fail_at, self.t, self.k = fail_at, 0.0, 0

    def instantiate(self) -> None:
        self.t, self.k = 0.0, 0

    def set_value(self, var: Variable, value: object) -> None: ...
    def setup_experiment(self, start_time: float, stop_time: float) -> None: ...
    def enter_initialization(self) -> None: ...
    def exit_initialization(self) -> None: ...
    def write_inputs(self) -> None: ...
    def close(self) -> None: ...

    def read_outputs(self) -> None:
        self.out["Real"][0] = self.t
        self.out["Integer"][:] = [self.k, 1 + self.k % 2]
        self.out["Boolean"][0] = self.k % 2 == 0
        self.out["String"][0] = f"n,{self.k}"  # a comma: quoted in CSV

    def do_step(self, t: float, h: float) -> bool:
        if t >= self.fail_at - 1e-12:
            raise CallFailed(self.name, "fmi2DoStep", 3, f"no step from t = {t:g} s")
        self.t, self.k = t + h, self.k + 1
        return True


def test_a_stopped_run_keeps_its_last_row_and_every_type_thins(tmp_path: Path) -> None:
    """A unit refuses its step at t = 0.55 s: with DT = 0.2 s at h = 0.05 s the rows are 0, 0.2, 0.4 and the last,
    0.55; Integer, Boolean, String and Enumeration columns keep their values and types, in CSV too."""

    def run(recording: Recording | None, stream: Path | None = None) -> Results:
        with Kernel({"a": Counter("a", 0.55)}, []) as kernel:
            return kernel.run(1.0, 0.05, stream=stream, recording=recording)

    full = run(None)
    path = tmp_path / "results.csv"
    thin = run(Recording(0.2, ("a.[a-c]*", "a.even", "a.label", "a.mode")), path)
    assert thin.stop.kind == full.stop.kind == "refused" and thin.stop_reason == full.stop_reason
    assert list(thin.time) == [0.0, 0.2, 0.4, 0.55] and full.time[-1] == 0.55
    assert list(thin.columns) == ["a.clock", "a.count", "a.even", "a.label", "a.mode"]
    for name, values in thin.columns.items():
        assert values.dtype == full[name].dtype, name
        np.testing.assert_array_equal(values, full[name][[0, 4, 8, 11]], err_msg=name)
    assert list(thin["a.label"]) == ["n,0", "n,4", "n,8", "n,11"] and thin.types["a.mode"] == "Enumeration"
    back = Results.read_csv(path)
    np.testing.assert_array_equal(back.time, thin.time)
    for name, values in thin.columns.items():
        np.testing.assert_array_equal(back[name], values, err_msg=name)
    assert thin.every_step is not None and len(thin.every_step.time) == 12 and thin.every_step.columns == {}


def test_bad_recording_options_are_one_line_naming_the_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["simulate", *VA, "--engine", "inprocess", "--out", str(tmp_path / "x")]
    assert main([*base, "--output-interval", "0.0015"]) == 2
    assert _one_line_error(capsys) == (
        "tailsitter: error: --output-interval = 0.0015 s: must be a positive multiple of the step, 0.001 s "
        "(to 1e-09 relative), such as 0.001 or 0.01 s"
    )
    assert main([*base, "--record", "plnt.*"]) == 2
    assert _one_line_error(capsys) == (
        "tailsitter: error: --record 'plnt.*': matches no output of the system (patterns are over "
        "<component>.<variable>, such as plant.* or controller.e_*; components: reference, plant, controller, "
        "allocator)"
    )
    assert main([*base, "--record", "plant.\x1b[2J"]) == 2
    assert _one_line_error(capsys).startswith("tailsitter: error: --record 'plant.\\x1b[2J': a pattern is a non-empty")
    assert not (tmp_path / "x" / "results.csv").exists()


def test_a_system_files_recording_is_read_checked_and_yields_to_the_options(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "open-loop").write_text("not a system file")  # a built-in's name is the built-in, as load() reads it
    assert runner.prepare(system="open-loop", step=0.01, recording=Recording(0.02)).recording == Recording(0.02)
    path = tmp_path / "loop.json"
    recording = {"output_interval": 0.02, "record": ["plant.x"]}
    path.write_text(json.dumps({"system": "closed-loop", "recording": recording}))
    file_only = runner.prepare(system=str(path), stop_time=0.1, step=0.001)
    assert (file_only.recording.interval, file_only.recording.patterns) == (0.02, ("plant.x",))
    options = runner.prepare(system=str(path), stop_time=0.1, step=0.001, recording=Recording(patterns=("plant.z",)))
    assert (options.recording.interval, options.recording.patterns) == (0.02, ("plant.z",))
    with pytest.raises(SystemDescriptionError) as bad:
        runner.prepare(system=str(path), stop_time=0.1, step=0.003)
    assert str(bad.value) == (
        f"{path}: recording.output_interval = 0.02 s: must be a positive multiple of the step, 0.003 s (to 1e-09 "
        "relative), such as 0.003 or 0.03 s"
    )
    cases = {
        '{"output_intervall": 0.02}': "recording: output_intervall: unknown key (did you mean 'output_interval'? "
        "known: output_interval, record)",
        '{"record": "plant.*"}': "recording.record: must be a list of patterns such as \"plant.*\", not 'plant.*'",
        '{"output_interval": true}': "recording.output_interval: must be a number of seconds > 0, not true",
        "[0.01]": 'recording: must be an object such as {"output_interval": 0.01, "record": ["plant.*"]}, not [0.01]',
    }
    for table, message in cases.items():
        path.write_text(f'{{"components": {{"plant": "QuadBiplane"}}, "connections": [], "recording": {table}}}')
        with pytest.raises(SystemDescriptionError) as exc:
            read(path)
        assert str(exc.value) == f"loop: {message}"


def test_the_memory_bound_counts_the_cells_recorded(monkeypatch: pytest.MonkeyPatch) -> None:
    """5 s at 1 us: 5e6 points, under the bound as points, but the plant's 11 columns make 6e7 values."""
    run = runner.prepare(system="open-loop", stop_time=5.0, step=1e-6)
    with runner.make_kernel(run.system, Path("none"), engine="inprocess") as kernel:
        columns = len(kernel.columns)
        with pytest.raises(SystemDescriptionError) as exc:
            kernel.selection(None, TimeGrid(0.0, 5.0, 1e-6))
        assert str(exc.value) == (
            f"5 s with a step of 1e-06 s record 5000001 rows of {columns} columns: "
            f"{5000001 * (1 + columns):.3g} values, more than 5e+07; take a larger step or a shorter run, or record "
            "fewer rows or columns (--output-interval, --record)"
        )
        one = kernel.selection(Recording(patterns=("plant.z",)), TimeGrid(0.0, 5.0, 1e-6))
        assert one.columns == ("plant.z",)
        small = TimeGrid(0.0, 0.1, 0.001)  # 101 points
        monkeypatch.setattr(grid, "MAX_CELLS", 101 + 12 * 2 + 101 * 1)  # times, 12 rows of 2, z at every step
        thinned = kernel.selection(Recording(0.01, ("plant.z", "plant.x"), every_step=("plant.z",)), small)
        assert (thinned.every, thinned.rows(small.n), thinned.every_step) == (10, 12, ("plant.z",))
        too_many = r"record 12 rows of 3 columns and 1 at every step: 238 values"
        with pytest.raises(SystemDescriptionError, match=too_many):
            kernel.selection(Recording(0.01, ("plant.[xz]", "plant.vx"), every_step=("plant.z",)), small)


def test_the_figures_columns_are_all_kept() -> None:
    """Every ``<component>.<variable>`` the figures name is recorded whatever --record says."""
    root = Path(__file__).resolve().parents[1] / "cosim" / "paper"
    named = set()
    for module in ("figures.py", "plotting.py", "metrics.py"):
        for node in ast.walk(ast.parse((root / module).read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                if re.fullmatch(r"(plant|controller|allocator|reference)\.[A-Za-z_][A-Za-z0-9_]*", node.value):
                    named.add(node.value)
    assert named and named <= set(FIGURE_COLUMNS) | set(METRIC_COLUMNS) | set(runner.LAST_SECONDS_COLUMNS)


SPEC = {
    "campaign": {"scenario": "state-tracking", "laws": ["mrac-pp"], "samples": 1, "seed": 1, "sampler": "random"},
    "parameters": {"plant.m": {"distribution": "uniform", "scale": "relative", "low": 0.9, "high": 1.1}},
}


def _spec(**campaign: object) -> dict:
    data = json.loads(json.dumps(SPEC))
    data["campaign"].update(campaign)
    return data


def test_a_campaigns_trajectory_interval_and_points_are_one_rule(tmp_path: Path) -> None:
    plain = parse_spec(_spec(trajectory_points=50))
    content = asdict(plain)
    content.pop("source"), content.pop("trajectory_interval")
    assert plain.digest() == hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()  # as before
    spec = parse_spec(_spec(trajectory_interval=0.05, step=0.005))
    assert spec.trajectory_interval == 0.05 and spec.digest() != parse_spec(_spec(step=0.005)).digest()
    with pytest.raises(SpecError) as both:
        parse_spec(_spec(trajectory_interval=0.05, trajectory_points=10))
    assert str(both.value) == (
        "campaign.toml: campaign.trajectory_interval: give trajectory_interval or trajectory_points, not both"
    )
    with pytest.raises(SpecError) as odd:
        parse_spec(_spec(trajectory_interval=0.0125))  # the scenario's step: 5 ms
    assert str(odd.value) == (
        "campaign.toml: campaign.trajectory_interval = 0.0125 s: must be a positive multiple of the step, 0.005 s "
        "(to 1e-09 relative), such as 0.005 or 0.05 s"
    )
    from cosim.campaign.spec import load_spec

    (tmp_path / "base.toml").write_text("[campaign]\ntrajectory_points = 500\n")
    (tmp_path / "child.toml").write_text(
        '[campaign]\nbase = "base.toml"\nscenario = "state-tracking"\nlaws = ["mrac-pp"]\nsamples = 1\nseed = 1\n'
        'sampler = "random"\ntrajectory_interval = 0.1\n'
    )
    child = load_spec(tmp_path / "child.toml")  # this file's interval replaces the base's points
    assert (child.trajectory_interval, child.trajectory_points) == (0.1, 200)

    by_points = run_task(Task(-1, "mrac-pp", "state-tracking", "reproduction", (), stop_time=0.5, points=50))
    assert list(by_points.trajectory["time"]) == list(TimeGrid(0.0, 0.5, 0.005).times[::2])
    stopped = Task(-1, "mrac-pp", "state-tracking", "reproduction", (("plant.C_la", 1e3),), stop_time=0.5, interval=0.1)
    r = run_task(stopped)  # the plant refuses its step at 0.115 s: the trajectory keeps that last row
    assert (r.row["completed"], r.row["stop_category"], r.row["final_time"]) == (False, "refused:plant", 0.115)
    assert list(r.trajectory["time"]) == list(TimeGrid(0.0, 0.5, 0.005).times[[0, 20, 23]])
    assert np.isfinite(r.trajectory["z"]).all() and r.trajectory["eMe"].size == 3
