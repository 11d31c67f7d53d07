"""`tailsitter compare` keeps what it computed: each run's folder as it ends, a refused law recorded and the
others run, Ctrl-C ending the whole command with the runs so far, and no verdict on a run cut short."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim import compare, runner
from cosim.core.errors import TailsitterError
from cosim.core.results import Results
from cosim.core.stops import StopCause
from cosim.paper.claims import output_tracking_claims, state_tracking_claims

CLI = [sys.executable, "-m", "cosim.cli", "compare", "--engine", "inprocess"]
#: MRACController refuses K_g(t0) = K_e at initialization under the PP law only (Thm III.1).
K_G_EQUALS_K_E = "Thm III.1 requires K_g(t0) != K_e"


def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def test_a_refused_law_is_recorded_and_the_other_laws_run(tmp_path: Path) -> None:
    args = ["--stop-time", "0.05", "--laws", "mrac", "mrac-pp", "--set", "controller.K_g0_scale=1.0", "--out", "c"]
    p = subprocess.run([*CLI, *args], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith("tailsitter: error: mrac-pp refused: controller (MRACController) initialization failed")
    assert K_G_EQUALS_K_E in last and last.endswith("the other laws' results and the comparison are in c/")
    out = tmp_path / "c"
    mrac = _json(out / "mrac" / "metrics.json")
    assert mrac["complete"] is True and mrac["final_time"] == 0.05
    assert mrac["cut_short"] == "ran to --stop-time 0.05 s, before the scenario's 50 s"  # no verdict on 0.05 s
    assert len(Results.read_csv(out / "mrac" / "results.csv").time) == 51
    pp = _json(out / "mrac-pp" / "metrics.json")
    assert pp["complete"] is False and K_G_EQUALS_K_E in pp["refused"] and pp["final_time"] is None
    assert not (out / "mrac-pp" / "results.csv").exists()
    summary = _json(out / "comparison.json")
    assert summary["cut_short"] == {"mrac-pp": f"refused: {pp['refused']}", "mrac": mrac["cut_short"]}
    first = summary["claims"][0]
    assert first["verdict"] == "undecided" and first["evidence"].startswith("undecided, MRAC-PP was refused: ")
    text = (out / "comparison.md").read_text()
    assert f"- mrac-pp: **refused**: {pp['refused']}" in text and p.stdout == text + "\n"
    assert [x.name for x in out.rglob(".*")] == []  # no temporary file is left


def _rows(path: Path) -> int:
    return path.read_bytes().count(b"\n") if path.exists() else 0


def test_ctrl_c_ends_the_whole_compare_and_keeps_the_runs_so_far(tmp_path: Path) -> None:
    """SIGINT in the first law: exit 130, its partial run kept and labelled, the second law not run, the claims on
    them undecided; an earlier comparison's files in the folder are gone before the first run ends."""
    out = tmp_path / "c"
    for stale in (out / "comparison.json", out / "mrac" / "metrics.json", out / "mrac-pp" / "metrics.json"):
        stale.parent.mkdir(parents=True, exist_ok=True)
        stale.write_text('{"complete": true}\n')
    args = ["--stop-time", "20", "--laws", "mrac-pp", "mrac", "--out", "c"]
    proc = subprocess.Popen([*CLI, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    deadline = time.monotonic() + 120
    while _rows(out / "mrac-pp" / "results.csv") < 600:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    assert not (out / "comparison.json").exists() and not (out / "mrac-pp" / "metrics.json").exists()
    assert not (out / "mrac" / "metrics.json").exists()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in stderr, stderr
    assert "running state-tracking mrac (" not in stderr  # the second law never started
    pp = _json(out / "mrac-pp" / "metrics.json")
    t_end = pp["final_time"]
    said = f"tailsitter: interrupted by SIGINT at t = {t_end:.6g} s; the comparison of the runs so far is in c/"
    assert said in stderr
    assert pp["complete"] is False and pp["stop"]["kind"] == "interrupted" and 0.5 < t_end < 20.0
    assert pp["cut_short"] == f"interrupted by SIGINT at t = {t_end:.6g} s"
    assert Results.read_csv(out / "mrac-pp" / "results.csv").time[-1] == t_end  # every row, streamed
    assert not (out / "mrac" / "metrics.json").exists()
    summary = _json(out / "comparison.json")
    assert summary["metrics"]["mrac"]["cut_short"] == "not run: the command was interrupted (SIGINT) before it"
    verdicts = [c["verdict"] for c in summary["claims"]]
    assert verdicts == ["undecided"] * 5
    assert summary["claims"][0]["evidence"].startswith(
        f"undecided, MRAC-PP was interrupted by SIGINT at t = {t_end:.4g} s"
    )
    text = (out / "comparison.md").read_text()
    assert stdout == text + "\n" and "**partial results** in mrac-pp/ (metrics.json: complete false)" in text
    assert "- mrac: **not run: the command was interrupted (SIGINT) before it**" in text
    assert (out / "last_seconds.png").exists()  # the partial run's figures, labelled by its stop


# --------------------------------------------------------------- claims on the records
PP_SO_FAR = {"completed": False, "final_time": 5.45, "bound_violated": False, "bound_ratio_max": 0.4}
MRAC_DONE = {"completed": True, "final_time": 50.0, "bound_violated": True, "bound_ratio_max": 3.0}
INTERRUPTED = {"cut_short": "interrupted by SIGINT at t = 5.45 s", "stop": {"kind": "interrupted"}}


def test_a_run_cut_short_decides_no_claim_it_does_not_show() -> None:
    pp = {**PP_SO_FAR, **INTERRUPTED, "L2_error": 1.0, "Linf_error": 2.0, "below_ground_in_flight": False}
    mrac = {**MRAC_DONE, "L2_error": 3.0, "Linf_error": 4.0, "below_ground_in_flight": True}
    claims = state_tracking_claims(mrac, pp)
    assert [c.holds for c in claims] == [None, None, None, True, None]
    assert (
        claims[0]
        .line()
        .startswith(
            "- MRAC-PP keeps e^T M e below its bound over the whole run: **undecided** (undecided, MRAC-PP was "
            "interrupted by SIGINT at t = 5.45 s: MRAC-PP stopped at t = 5.45 s"
        )
    )
    # what it shows stays a fact: a bound left, or a flight below the ground, before the interrupt
    assert state_tracking_claims(mrac, {**pp, "bound_violated": True})[0].holds is False
    assert state_tracking_claims(mrac, {**pp, "below_ground_in_flight": True})[4].holds is False
    # the same run ended by its own flight (no cut_short) is judged on the flight it made, as before
    flown = {k: v for k, v in pp.items() if k not in INTERRUPTED}
    assert state_tracking_claims(mrac, flown)[0].holds is False


def test_output_claims_on_a_classical_run_cut_short_are_undecided() -> None:
    stopped = {"completed": False, "final_time": 0.08, "stop_reason": "|plant.q| = 51 exceeded the limit 50"}
    pp = {"completed": False, "final_time": 11.0, "bound_violated": True, "peak_thrust": 30.0}
    assert output_tracking_claims(stopped, pp)[1].holds is True  # its own flight: it could not be completed
    cut = output_tracking_claims({**stopped, **INTERRUPTED}, pp)[1]
    assert cut.holds is None and cut.evidence.startswith("undecided, classical was interrupted by SIGINT")
    assert output_tracking_claims(stopped, pp)[0].holds is False  # the PP bound was left


def test_only_the_scenarios_runaway_limits_are_the_flights_own_end() -> None:
    run = runner.prepare(scenario="output-tracking", law="mrac-output")
    assert run.scenario is not None and run.scenario.limits["plant.q"] == 50.0
    ours = StopCause("limit", "|plant.q| exceeded", 0.08, "plant", "plant.q", value=51.0, limit=50.0)
    assert compare.cut_short(run, ours) is None
    user = StopCause("limit", "|plant.z| exceeded", 0.08, "plant", "plant.z", value=0.2, limit=0.1)
    assert compare.cut_short(run, user) == (
        "stopped by the command's limit |plant.z| <= 0.1, not a runaway limit of the scenario"
    )
    assert compare.cut_short(run, StopCause("write-failed", "write-failed: r.csv: disk full")) == (
        "write-failed: r.csv: disk full"
    )


@pytest.mark.parametrize("law", ["../x", "a/b", ".hidden", ""])
def test_a_law_names_a_folder_inside_the_comparison(law: str, tmp_path: Path) -> None:
    with pytest.raises(TailsitterError, match="a law's name must be a plain name"):
        compare.law_dir(tmp_path, law)


def test_a_folder_that_cannot_be_written_is_one_line_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from cosim.cli import main

    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "mrac").write_text("a file where the law's folder goes\n")
    code = main(["compare", "--engine", "inprocess", "--stop-time", "0.05", "--out", str(tmp_path / "c")])
    err = capsys.readouterr().err
    said = f"tailsitter: error: --out {tmp_path / 'c'}: cannot write the comparison folder (Not a directory)\n"
    assert code == 2 and err == said


def test_a_results_file_that_cannot_be_created_stops_compare_keeping_the_laws_before(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Not a refusal of the law: one line naming the file, exit 2, the first law's folder whole, no comparison."""
    from cosim.cli import main
    from cosim.core.results import ResultsWriteError

    simulate = runner.simulate

    def second_cannot_write(run, fmu_dir, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        if run.law == "mrac-pp":
            raise ResultsWriteError(f"cannot write {args[4]}: Read-only file system")
        return simulate(run, fmu_dir, *args, **kwargs)

    monkeypatch.setattr(runner, "simulate", second_cannot_write)
    out = tmp_path / "c"
    code = main(["compare", "--engine", "inprocess", "--stop-time", "0.05", "--out", str(out)])
    err = capsys.readouterr().err.splitlines()
    said = f"tailsitter: error: cannot write {out / 'mrac-pp' / 'results.csv'}: Read-only file system"
    assert code == 2 and err[-1] == said
    assert _json(out / "mrac" / "metrics.json")["complete"] is True
    assert not (out / "mrac-pp" / "metrics.json").exists() and not (out / "comparison.json").exists()
