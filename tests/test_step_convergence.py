"""The converged comparison (issue #12): compare's default step, and first-order convergence in the step.

The loop is a zero-order-hold sampled-data system: the controller's output is held over each communication
step h, so its metrics differ from the continuous-time system's by O(h) (docs/step-convergence.md). The long
study is scripts/step_convergence.py; here a few seconds of flight check the order itself.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from cosim import paper, runner
from cosim.compare import report
from cosim.paper import figures

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "step-convergence.md"


def _documented_steps() -> dict[str, float]:
    """The compare steps docs/step-convergence.md states, per scenario: "`<scenario>`: compare step N ms"."""
    found = re.findall(r"`(state-tracking|output-tracking)`: compare step ([0-9.]+) ms", DOC.read_text())
    return {name: float(ms) / 1000 for name, ms in found}


@pytest.mark.parametrize("name", ["state-tracking", "output-tracking"])
def test_compare_uses_the_documented_converged_step(name: str) -> None:
    steps = _documented_steps()
    assert name in steps, f"docs/step-convergence.md states no compare step for {name}"
    scenario = paper.get(name)
    assert scenario.converged_step == pytest.approx(steps[name], rel=1e-12)
    out = subprocess.run(
        [sys.executable, "-m", "cosim.cli", "compare", "--scenario", name, "--engine", "inprocess", "--dry-run"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=True,
    ).stdout
    assert f"steps of {steps[name]:g} s" in out, out


def test_the_sampled_data_step_is_labelled(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """--sampled-data runs at the scenario's autopilot step and says so in the report and the figure titles."""
    scenario = paper.get("state-tracking")
    assert scenario.step > scenario.converged_step
    assert "200 Hz sampled-data autopilot" in scenario.step_note(scenario.step)
    assert scenario.step_note(scenario.converged_step) == ""
    runs = {law: runner.prepare(scenario="state-tracking", law=law, stop_time=0.05) for law in scenario.laws}
    assert all(r.step == scenario.step for r in runs.values())
    results = {law: runner.simulate(r, ROOT / "dist", engine="inprocess") for law, r in runs.items()}
    titles: list[str] = []
    save = figures.save

    def keep_title(fig, path):  # noqa: ANN001, ANN202 - the figure module's save, recording the title
        if fig is not None:
            titles.append(fig.get_suptitle())
        return save(fig, path)

    monkeypatch.setattr(figures, "save", keep_title)
    text = report(runs, results, tmp_path)
    assert "**Sampled-data autopilot at 200 Hz**" in text
    assert "200 Hz sampled-data autopilot" in text.splitlines()[0]  # the title
    assert len(titles) == 5 and all("200 Hz sampled-data autopilot" in t for t in titles), titles


def _early_metrics(h: float, seconds: float = 2.0) -> dict:
    run = runner.prepare(scenario="state-tracking", law="mrac-pp", step=h, stop_time=seconds)
    res = runner.simulate(run, ROOT / "dist", engine="inprocess")
    assert res.completed
    return runner.run_metrics(run, res)


def test_halving_the_step_converges_at_first_order() -> None:
    """Sec V.A, MRAC-PP, 0-2 s at h, h/2, h/4: each halving changes the metrics in the same direction and by
    half as much as the previous one (a ratio of successive differences of 2: first order in h, the order of
    a zero-order hold), so m(h) - m(0) ~ 2 (m(h) - m(h/2))."""
    h = 0.005
    m = [_early_metrics(h / 2**k) for k in range(3)]
    for key in ("L2_error", "Linf_error", "bound_ratio_max"):
        d1, d2 = m[0][key] - m[1][key], m[1][key] - m[2][key]
        assert d1 * d2 > 0, (key, d1, d2)  # monotone in h
        assert 1.7 < d1 / d2 < 2.3, (key, d1 / d2)  # 2 for first order, 4 for second
        # The 5 ms sampled-data run differs from the limit by > 1 %: what makes 5 ms not the converged step.
        assert abs(2 * d1) > 0.01 * abs(m[2][key]), (key, d1, m[2][key])
