"""The models keep the trajectories of commit 7d95a65, the first with the compiled hot path (issue #26).

Reference data: tests/data/baseline_7d95a65.npz, written by ``python bench/baseline_trajectories.py --commit
7d95a65 --out tests/data/baseline_7d95a65.npz`` from that commit's own fmus/ and cosim/ (git archive, run in a
child process, its hot modules as Python: they give the compiled modules' bits, tests/test_native_paths.py); it
holds every recorded signal at every 25th (V.A) / 100th (V.B) / 200th (V.B diagnostic) step and at the last 20
steps, with each signal's range over the whole run. Covered here:

- the parts (the plant's RK4 step with thrusts and with direct forces, the allocation (62)-(64), the reference
  trajectories, the estimated aerodynamics): identical to the bit;
- Sec V.A (mrac-pp, reproduction preset, 0-50 s at 5 ms, the floor), Sec V.B (mrac-pp-output, reproduction
  preset, 1 ms, to its stop at 11.51 s, the in-process engine) and the V.B ideal-actuation diagnostic over
  0-20 s: the same number of steps, the same stop, and every signal within 1e-9 of its range
  (max |new - old| / (max - min of old), the range taken at least 1e-12: a signal that holds only round-off,
  such as e_q at hover, +-3e-16, is measured against that floor). alpha and gamma are compared on the circle
  where the speed is above 1e-12 m/s (``baseline_trajectories.deviation``): at hover the velocity is round-off
  (1e-32 m/s, within 1e-9 of its range like every signal) and alpha its atan2: 0, +pi or -pi.

The one re-baseline of issue #26. Until 7d95a65 the reference was commit 4a9d2cd's code (before issue #12). The
compiled path moved it in two ways: ``math.hypot`` became ``sqrt(x*x + y*y)`` (CPython's hypot is not the C
library's), and the controller's held step adds in loops where numpy's BLAS summed in its own order. Measured
against 4a9d2cd's trajectories by the same rule: va5 1.6e-10 of a range (K_norm), vb1 1.3e-9 (T_lower; the same
11510 steps and the same stop, h_e = -12.1145), vbi 1.7e-8 (e_tilde[1]; the V.B loop is unstable and grows its
round-off), the allocation 39 of 800 outputs 1 or 2 ulp apart. ``python bench/floor_speedup.py`` still prints
each case's distance to 4a9d2cd's code run live.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim import runner
from cosim.bench.floor import run_floor

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "baseline_7d95a65.npz"
TOLERANCE = 1e-9

sys.path.insert(0, str(ROOT / "bench"))
import baseline_trajectories as gen  # noqa: E402

FLOOR = gen.FLOOR

pytestmark = pytest.mark.skipif(
    not DATA.exists(), reason=f"{DATA} missing: run bench/baseline_trajectories.py --commit 7d95a65"
)


@pytest.fixture(scope="module")
def baseline() -> dict[str, np.ndarray]:
    with np.load(DATA) as f:
        return {k: f[k] for k in f.files}


def _meta(baseline: dict[str, np.ndarray]) -> dict:
    return json.loads(str(baseline["meta"]))


def test_unchanged_arithmetic_is_identical_to_the_bit(baseline: dict[str, np.ndarray], tmp_path: Path) -> None:
    out = tmp_path / "parts.npz"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    subprocess.run(
        [sys.executable, "-c", gen.PARTS_CHILD, str(out), str(_meta(baseline)["seed"])], env=env, cwd=ROOT, check=True
    )
    with np.load(out) as now:
        names = [k.removeprefix("parts/") for k in baseline if k.startswith("parts/")]
        assert sorted(names) == sorted(now.files)
        for name in names:
            np.testing.assert_array_equal(now[name], baseline[f"parts/{name}"], err_msg=name)


def _run(name: str) -> object:
    scenario, law, step, stop, engine, diagnostic, _ = gen.RUNS[name]
    run = runner.prepare(scenario=scenario, law=law, stop_time=stop, step=step, diagnostic=diagnostic)
    if engine == "floor":
        return run_floor(run.system, run.stop_time, run.step)
    return runner.simulate(run, Path("."), engine="inprocess")


@pytest.mark.parametrize("name", list(gen.RUNS))
def test_every_signal_stays_within_1e_9_of_its_range(baseline: dict[str, np.ndarray], name: str) -> None:
    meta = _meta(baseline)["runs"][name]
    res = _run(name)
    assert len(res.time) - 1 == meta["steps"], "the run stops at another step"
    assert res.completed == meta["completed"]
    if not res.completed:
        assert res.stop_reason == meta["reason"]
    rows = baseline[f"{name}/rows"]
    np.testing.assert_array_equal(res.time[rows], baseline[f"{name}/time"])
    assert list(res.columns) == meta["columns"]
    worst = {}
    v_old = gen.speed({c: baseline[f"{name}/{c}"] for c in ("plant.vx", "plant.vz")})
    for c in meta["columns"]:
        scale = max(float(baseline[f"{name}/range/{c}"]), FLOOR)
        worst[c] = gen.deviation(c, baseline[f"{name}/{c}"], res[c][rows], scale, v_old)
    bad = {c: d for c, d in worst.items() if not d <= TOLERANCE}
    assert not bad, f"{name}: signals beyond {TOLERANCE:g} of their range: {bad}"
    moved = [c for c in meta["columns"] if float(baseline[f"{name}/range/{c}"]) > 1.0]
    assert moved, "the run does not move: the comparison would prove nothing"
