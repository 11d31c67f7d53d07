"""The campaign report on synthetic task files (no simulation): the nominal run's values, an unfinished folder,
the quantiles of completed and stopped runs apart, and the spec errors' grammar."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cosim.campaign import figures
from cosim.campaign.report import render, summarize, write_report
from cosim.campaign.sampling import NOMINAL_ID, nominal_values
from cosim.campaign.spec import SpecError, parse_spec
from cosim.campaign.store import RESULTS, ROW_FIELDS, TRAJECTORIES, CampaignStore
from cosim.campaign.tables import PARTIAL_RESULTS, PARTIAL_TRAJECTORIES, load_tables, partial_count
from cosim.campaign.tasks import TRAJECTORY, TaskResult
from cosim.campaign.validate import catalog_ports, validate_spec
from cosim.cli import main
from fmus.common.ports import PARAMETER, Port

#: Sec. V.A in light Dryden turbulence whose W20 is sampled over a range that excludes the preset's 7.72 m/s.
WIND = {
    "campaign": {
        "scenario": "state-tracking",
        "laws": ["mrac-pp", "mrac"],
        "samples": 3,
        "seed": 4,
        "sampler": "sobol",
        "stop_time": 2.0,
        "trajectory_points": 4,
        "disturbances": {"wind": "dryden"},
    },
    "parameters": {"wind.W20": {"distribution": "uniform", "scale": "absolute", "low": 0.3, "high": 2.5}},
}
SPEC_TEXT = """[campaign]
scenario = "state-tracking"
laws = ["mrac-pp", "mrac"]
samples = 3
seed = 4
sampler = "sobol"
stop_time = 2.0
trajectory_points = 4
disturbances = { wind = "dryden" }

[parameters."wind.W20"]
distribution = "uniform"
scale = "absolute"
low = 0.3
high = 2.5
"""


def test_the_nominal_run_flies_the_centre_of_each_distribution() -> None:
    """W20 sampled over 0.3-2.5 m/s while the Dryden preset's is 7.72: the nominal run flew 7.72, outside every
    sample; it now flies the range's midpoint. Relative parameters take the centre's factor of the model's value."""
    data = json.loads(json.dumps(WIND))
    data["parameters"].update(
        {
            "plant.C_la": {"distribution": "uniform", "scale": "relative", "low": 0.8, "high": 1.4},
            "plant.rho": {"distribution": "loguniform", "scale": "relative", "low": 0.5, "high": 2.0},
            "plant.m": {
                "distribution": "truncnormal",
                "scale": "relative",
                "mean": 1.02,
                "sd": 0.05,
                "low": 0.9,
                "high": 1.1,
            },
            "wind.gust_start": {"distribution": "normal", "scale": "absolute", "mean": 3.0, "sd": 0.1},
            "wind.seed": {"distribution": "seed"},
        }
    )
    spec = parse_spec(data)
    model = validate_spec(spec)
    assert model["wind.W20"] == 7.72  # the range excludes the model's value
    values = nominal_values(spec, model)
    assert list(values) == [p.name for p in spec.parameters]
    assert values["wind.W20"] == 1.4 and 0.3 <= values["wind.W20"] <= 2.5
    assert values["plant.C_la"] == pytest.approx(1.1 * model["plant.C_la"], rel=1e-15)
    assert values["plant.rho"] == pytest.approx(model["plant.rho"], rel=1e-15)  # sqrt(0.5 * 2) = 1
    assert values["plant.m"] == pytest.approx(1.02 * model["plant.m"], rel=1e-15)
    assert values["wind.gust_start"] == 3.0
    assert values["wind.seed"] == model["wind.seed"] == 0  # a seed is not a dimension: the model's own


def _with_ports(fmu: str) -> tuple[Port, ...]:
    """The catalog's ports, the plant with an Integer ``seed`` and a ``local`` variable."""
    ports = catalog_ports(fmu)
    if fmu == "QuadBiplane.fmu":
        ports += (
            Port("seed", PARAMETER, "1", "noise seed", 0, "Integer", (), 1, 2**31 - 1),
            Port("work", "local", "1", "a local", 0.0),
        )
    return ports


@pytest.mark.parametrize(
    ("name", "table", "message"),
    [
        ("plant.m", {"distribution": "seed"}, 'plant.m".distribution: seed needs an Integer variable; plant.m is Real'),
        (
            "plant.seed",
            {"distribution": "uniform", "scale": "absolute", "low": 1, "high": 9},
            'plant.seed".distribution: uniform needs a Real variable; plant.seed is Integer',
        ),
        (
            "plant.work",
            {"distribution": "uniform", "scale": "absolute", "low": 0, "high": 1},
            "QuadBiplane.fmu's work is a local, not a parameter or an unconnected input",
        ),
    ],
)
def test_spec_errors_use_the_right_article(name: str, table: dict, message: str) -> None:
    data = json.loads(json.dumps(WIND))
    data["parameters"] = {name: table}
    with pytest.raises(SpecError) as err:
        validate_spec(parse_spec(data), ports_of=_with_ports)
    assert message in str(err.value) and "\n" not in str(err.value)


def _result(sample_id: int, law: str, w20: float, completed: bool, value: float, stop: float = 2.0) -> TaskResult:
    """A synthetic task: every metric ``value``, a 4-interval trajectory up to ``stop``."""
    row: dict[str, object] = {"sample_id": sample_id, "law": law, "wind.W20": w20}
    row.update({n: value for n, _ in ROW_FIELDS})
    row.update(completed=completed, stop_category="completed" if completed else "refused:controller")
    row.update(stop_reason="", bound_violated=not completed, final_time=stop, code_digest="test")
    t = np.array([x for x in (0.0, 0.5, 1.0, 1.5, 2.0) if x <= stop])
    traj = {"time": t, **{k: value * (1 + t) for k in TRAJECTORY}}
    return TaskResult(row, traj)


def _store(out: Path) -> CampaignStore:
    store = CampaignStore(out, parse_spec(WIND))
    store.open(False, SPEC_TEXT, provenance={"code_digest": "test"})
    return store


def _tasks(w20_nominal: float) -> list[TaskResult]:
    """8 tasks: mrac-pp completes every run; mrac's sample 0 completes, 1 and 2 stop at 0.5 s."""
    out = [_result(NOMINAL_ID, "mrac-pp", w20_nominal, True, 0.5), _result(NOMINAL_ID, "mrac", w20_nominal, True, 5)]
    for i, w20 in enumerate((0.4, 1.3, 2.2)):
        out.append(_result(i, "mrac-pp", w20, True, 1.0 + i))
        out.append(_result(i, "mrac", w20, i == 0, 10.0 ** (i + 1), stop=2.0 if i == 0 else 0.5))
    return out


def _text(out: Path) -> str:
    """report.md's text without the figures (what write_report writes but for the figures' links)."""
    tables = load_tables(out)
    summaries = [summarize(tables.rows, law, ["wind.W20"]) for law in tables.spec.laws]
    return render(tables, summaries, [], validate_spec(tables.spec))


def test_an_unfinished_folder_gets_a_labelled_report_and_no_results_parquet(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    """5 of 8 tasks: report.md and the figures say "5 of 8 tasks (incomplete)", the rows so far go to
    results.partial.parquet (its metadata says 5 of 8), and the partial results.parquet an earlier report
    wrote is removed; once every task is done the whole tables replace the partial ones."""
    out = tmp_path / "c"
    store = _store(out)
    tasks = _tasks(1.4)
    for r in tasks[:3]:
        store.write(r)
    store.consolidate()  # what campaign-report did on an unfinished folder: a partial results.parquet
    for r in tasks[3:5]:
        store.write(r)
    titles: list[str] = []  # each figure's title; not rendered (a PNG takes a second; test_campaign_figures)
    monkeypatch.setattr(figures, "save", lambda fig, path: (titles.append(fig._suptitle.get_text()), Path(path))[1])
    assert main(["campaign-report", str(out)]) == 0  # the CLI: exit 0, the report of what is there
    assert capsys.readouterr().out.strip() == f"{out / 'report.md'} ({len(titles)} figures in {out}/figures)"
    report = out / "report.md"
    assert not (out / RESULTS).exists() and not (out / TRAJECTORIES).exists()
    partial = pd.read_parquet(out / PARTIAL_RESULTS)
    assert len(partial) == 5 and partial_count(out / PARTIAL_RESULTS) == (5, 8)
    assert partial_count(out / PARTIAL_TRAJECTORIES) == (5, 8)
    assert len(pd.read_parquet(out / PARTIAL_TRAJECTORIES)) == 5 * 5
    text = report.read_text()
    assert text.startswith("# Campaign: state-tracking (reproduction), 3 samples per law - 5 of 8 tasks (incomplete)")
    assert "**Incomplete: 5 of 8 tasks done**" in text
    for heading in ("The bound", "Metrics", "Which uncertainty breaks the bound"):
        assert f"## {heading} - 5 of 8 tasks (incomplete)\n" in text
    assert "removed results.parquet and trajectories.parquet: they held 3 of 8 tasks" in text
    assert len(titles) == 4 and all("5 of 8 tasks (incomplete)" in t for t in titles)  # envelopes, ECDFs, 2 laws

    for r in tasks[5:]:
        store.write(r)
    titles.clear()
    text = write_report(out)[0].read_text()
    assert len(pd.read_parquet(out / RESULTS)) == 8 and partial_count(out / RESULTS) is None
    assert not (out / PARTIAL_RESULTS).exists() and not (out / PARTIAL_TRAJECTORIES).exists()
    assert "incomplete" not in text.lower() and len(titles) == 4 and not any("incomplete" in t for t in titles)
    assert load_tables(out).complete


def test_a_whole_table_whose_task_files_are_gone_is_kept(tmp_path: Path) -> None:
    """A results.parquet holding rows that tasks/ no longer has is not a partial table to remove: kept, said."""
    out = tmp_path / "c"
    store = _store(out)
    for r in _tasks(1.4):
        store.write(r)
    store.consolidate()
    next(store.tasks_dir.glob("s000002__mrac.parquet")).unlink()
    tables = load_tables(out)
    assert tables.label == "7 of 8 tasks (incomplete)"
    assert len(pd.read_parquet(out / RESULTS)) == 8
    assert tables.notes[0] == "results.parquet holds rows that tasks/ does not: left as it is, not used"


def test_quantiles_keep_completed_and_stopped_runs_apart(tmp_path: Path) -> None:
    """mrac: one run completed (metrics 10, over 2 s), two stopped at 0.5 s (100 and 1000): pooled, the median
    was 100; now the completed row has n = 1 and median 10, the stopped row n = 2 and median 550."""
    out = tmp_path / "c"
    store = _store(out)
    for r in _tasks(1.4):
        store.write(r)
    rows = load_tables(out).rows
    s = summarize(rows, "mrac", ["wind.W20"])
    assert s.quantiles["L2_error"][2] == 10.0 and s.stopped_quantiles["L2_error"][2] == 550.0
    assert s.counts["L2_error"] == (1, 2) and s.flights == ([2.0], [0.5, 0.5])
    text = _text(out)
    table = text.split("**L2_error**")[1].split("**")[0]
    assert "| law | runs | n | flight | q5 | q25 | q50 | q75 | q95 | nominal |" in table
    assert "| mrac | completed | 1 | 2 s | 10 | 10 | 10 | 10 | 10 | 5 |" in table
    assert "| mrac | stopped | 2 | 0.5 s | 145 | 325 | 550 | 775 | 955 | - |" in table
    assert "| mrac-pp | completed | 3 | 2 s | 1.1 | 1.5 | 2 | 2.5 | 2.9 | 0.5 |" in table
    assert "| mrac-pp | stopped | 0 | - | - | - | - | - | - | - |" in table


@pytest.mark.parametrize(("w20", "flown"), [(1.4, "| 1.4 |"), (7.72, "| 7.72 (**outside** the sampled [0.3, 2.5]) |")])
def test_the_report_says_which_values_the_nominal_run_flew(tmp_path: Path, w20: float, flown: str) -> None:
    out = tmp_path / "c"
    store = _store(out)
    for r in _tasks(w20):
        store.write(r)
    text = _text(out)
    line = next(x for x in text.splitlines() if x.startswith("| wind.W20 |"))
    assert line == f"| wind.W20 | uniform (absolute: low 0.3, high 2.5) | 7.72 | midpoint of [low, high] | 1.4 {flown}"


def test_campaign_report_of_no_folder_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["campaign-report", str(tmp_path / "none")]) == 2
    assert capsys.readouterr().err.strip() == f"tailsitter: error: {tmp_path / 'none'}: no such campaign folder"
    (tmp_path / "empty").mkdir()
    assert main(["campaign-report", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"tailsitter: error: {tmp_path / 'empty'} is not a campaign folder (no spec.toml): "
        "run `tailsitter campaign` first"
    )
