"""`tailsitter container`: the closed loop as one FMU, run by `fmpy simulate`, equals the master."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.util import read_csv

from cosim.cli import main
from cosim.core.master import simulate
from cosim.interop.container import DEFAULT_OUTPUTS
from cosim.loop.systems import closed_loop

HOLDING = {"controller.law": "mrac-pp", "controller.K_hat0_scale": 1.0}


def test_the_container_in_fmpy_simulate_equals_the_master(fmu_dir: Path, tmp_path: Path) -> None:
    loop = tmp_path / "loop.fmu"
    sets = [x for k, v in HOLDING.items() for x in ("--set", f"{k}={v}")]
    argv = ["container", "--system", "closed-loop", "--fmus", str(fmu_dir), "--step", "0.01", *sets]
    assert main([*argv, "--out", str(loop)]) == 0
    md = read_model_description(str(loop))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs == [p for _, p in DEFAULT_OUTPUTS]  # reference trajectory, thrusts, states
    assert md.coSimulation is not None and md.fmiVersion == "2.0"
    csv = tmp_path / "loop.csv"
    fmpy = Path(sys.executable).parent / "fmpy"
    cmd = [str(fmpy), "simulate", str(loop), "--stop-time", "0.5", "--output-interval", "0.01"]
    # One OpenBLAS thread: with scipy's thread pool alive when the container unloads its FMUs, the process
    # aborts at exit after the run in about 4 runs of 10 (cosim/interop/hostenv.py, item 4).
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.run([*cmd, "--output-file", str(csv)], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = read_csv(str(csv))
    master = simulate(closed_loop().with_parameters(HOLDING), fmu_dir, 0.5, 0.01, coupling="jacobi")
    assert master.completed and len(rows) == len(master.time) == 51
    np.testing.assert_allclose(rows["time"], master.time, rtol=0, atol=1e-12)
    for comp, port in DEFAULT_OUTPUTS:
        np.testing.assert_allclose(rows[port], master[f"{comp}.{port}"], rtol=1e-12, atol=1e-12, err_msg=port)
    assert abs(rows["z"][-1]) > 0.05  # the loop really moved
