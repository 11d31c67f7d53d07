"""The compiled hot path and the same source run as Python fly the same trajectories, to the bit (issue #26).

Each case runs in two child processes, one with the compiled hot modules (the default) and one with
``TAILSITTER_NATIVE=0`` (every hot module run as Python, :mod:`fmus.common.native`), and compares a digest of
every recorded column's bytes (NaNs made one NaN: their sign bit differs between C and Python and carries no
value; a diverging classical MRAC run ends on them), the stop and its time. The compiled child must have run
every hot module it loaded compiled, or the comparison would be of Python with itself.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import hashlib, json, sys
import numpy as np
from cosim import runner
from cosim.bench import floor
from fmus.common import native
case = json.loads(sys.argv[1])
run = runner.prepare(scenario=case["scenario"], law=case["law"], preset=case["preset"], stop_time=case["stop"],
                     step=case["step"])
if case["engine"] == "floor":
    res = floor.run_floor(run.system, run.stop_time, run.step)
else:
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        res = runner.simulate(run, tmp, engine="inprocess")
h = hashlib.sha256(np.ascontiguousarray(res.time).tobytes())
for c in sorted(res.columns):
    v = np.array(res[c], dtype=float)
    v[np.isnan(v)] = np.nan  # one NaN: C's 0 * inf is -nan where Python's is nan, and a NaN's sign is no value
    h.update(c.encode() + v.tobytes())
print(json.dumps({"digest": h.hexdigest(), "steps": len(res.time) - 1, "t_end": float(res.time[-1]),
                  "cause": str(res.stop_reason), "status": native.STATUS}))
"""

#: (scenario, law, preset, stop time [s], step [s], engine)
CASES = {
    "va-mrac-pp-floor": ("state-tracking", "mrac-pp", "reproduction", 4.0, 0.001, "floor"),
    "va-mrac-inprocess": ("state-tracking", "mrac", "reproduction", 4.0, 0.001, "inprocess"),
    "va-payload-inprocess": ("state-tracking", "mrac-pp", "payload", 4.0, 0.001, "inprocess"),
    "vb-mrac-pp-output-inprocess": ("output-tracking", "mrac-pp-output", "reproduction", 12.0, 0.001, "inprocess"),
    "vb-extended-inprocess": ("output-tracking", "mrac-pp-output", "extended", 4.0, 0.001, "inprocess"),
}


def _child(case: tuple, native: bool) -> dict:
    scenario, law, preset, stop, step, engine = case
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    env.pop("TAILSITTER_NATIVE", None)
    if not native:
        env["TAILSITTER_NATIVE"] = "0"
    arg = json.dumps(dict(scenario=scenario, law=law, preset=preset, stop=stop, step=step, engine=engine))
    out = subprocess.run([sys.executable, "-c", CHILD, arg], env=env, capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("name", sorted(CASES))
def test_compiled_equals_python(name: str) -> None:
    compiled, python = _child(CASES[name], True), _child(CASES[name], False)
    assert compiled["status"], "no hot module was loaded"
    assert set(compiled["status"].values()) == {"compiled"}, compiled["status"]
    assert set(python["status"].values()) == {"TAILSITTER_NATIVE=0"}, python["status"]
    for key in ("steps", "t_end", "cause"):
        assert compiled[key] == python[key], key
    assert compiled["digest"] == python["digest"]
