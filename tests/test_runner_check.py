"""``--dry-run`` checks the stop rules the run would use: the ground rule comes from the loop layer (issue #27)."""

from __future__ import annotations

from pathlib import Path

from cosim import runner


def test_dry_run_with_stop_on_ground_builds_the_systems_ground_rule(tmp_path: Path) -> None:
    run = runner.prepare(scenario="state-tracking", stop_time=1.0, step=0.01)
    assert run.system.ground is not None  # the tail-sitter's rule, handed to the kernel by cosim.loop
    text = runner.check(run, tmp_path, "gauss-seidel", {}, "inprocess", True)
    assert text.endswith("ready"), text
