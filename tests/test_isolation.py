"""FMUs run on their own: without the project installed, and beside other builds of themselves."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import textwrap
import venv
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fmus.controller.parameters import ControllerParams
from fmus.controller.state_tracking import StateTrackingController
from fmus.packaging import CATALOG, build_fmu, find
from fmus.packaging.stage import FMUS_ROOT

ONE_SUBSTEP = """

def substeps(h, h_max):
    \"\"\"Another version of the shared helper: one substep, whatever h_max.\"\"\"
    return 1
"""

#: Plant inputs held at hover, gains that hold the weight, a command 5 cm ahead (x_ref leaves x_p: the gains move).
HOVER = {"theta": math.pi / 2, "K_hat0_scale": 1.0, "x_user": 0.05}


def _controller(path: Path, name: str, workdir: Path) -> FMU2Slave:
    md = read_model_description(str(path))
    unzip = extract(str(path), unzipdir=str(workdir / name))
    fmu = FMU2Slave(
        guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name
    )
    fmu.instantiate()
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setReal([vrs[k] for k in HOVER], list(HOVER.values()))
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.vrs = vrs  # type: ignore[attr-defined]
    return fmu


def _gains_in_process(steps: int, h: float) -> float:
    """K_norm after ``steps`` held steps of the installed controller at hover (the FMUs' inputs)."""
    ctrl = StateTrackingController(ControllerParams.from_values({"K_hat0_scale": 1.0}))
    plant, reference = [0.0, 0.0, 0.0, 0.0, math.pi / 2, 0.0], [0.05, 0.0, 0.0, 0.0, 0.0, 0.0]
    for k in range(steps):
        ctrl.outputs(k * h, plant, reference)
        ctrl.advance(k * h, h)
    return ctrl.outputs(steps * h, plant, reference)["K_norm"]


def test_two_builds_with_different_shared_helpers_run_side_by_side(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A controller built with another fmus/common/integrate.substeps (one RK4 substep per step) and the project's
    (ten of h_max_ctrl = 1 ms in a 10 ms step), in one process: each flies its own code."""
    tree = tmp_path / "fmus"
    shutil.copytree(FMUS_ROOT, tree, ignore=shutil.ignore_patterns("__pycache__", "*.so", "*.so.json"))
    helper = tree / "common" / "integrate.py"
    helper.write_text(helper.read_text() + ONE_SUBSTEP)
    spec = find("MRACController")
    other_fmu = build_fmu(spec, tmp_path / "other", root=tree)
    own_fmu = build_fmu(spec, tmp_path / "own")
    steps, h = 50, 0.01
    # Load the other build first: the first one loaded must not win.
    other = _controller(other_fmu, "other", tmp_path)
    own = _controller(own_fmu, "own", tmp_path)
    try:
        for k in range(steps):
            for f in (other, own):
                f.getReal([f.vrs["F_X"]])  # the outputs at t_k: what the step holds
                f.doStep(k * h, h)
        k_other, k_own = (f.getReal([f.vrs["K_norm"]])[0] for f in (other, own))
    finally:
        for f in (other, own):
            f.terminate()
            f.freeInstance()
    assert k_own == _gains_in_process(steps, h)
    monkeypatch.setattr("fmus.controller.state_tracking.substeps", lambda h, h_max: 1)
    assert k_other == _gains_in_process(steps, h)
    assert k_other != k_own  # the two codes differ where the test looks


#: What pip prints when it cannot reach an index (offline machine), as opposed to a real install failure.
OFFLINE = re.compile(
    r"Failed to establish a new connection|Network is unreachable|Temporary failure in name resolution|"
    r"No matching distribution found|Could not find a version that satisfies"
)


def _locked(name: str) -> str:
    """The version of ``name`` in requirements.lock."""
    lock = (FMUS_ROOT.parent / "requirements.lock").read_text()
    match = re.search(rf"^{re.escape(name)}==(\S+)", lock, re.MULTILINE)
    assert match, f"{name} is not in requirements.lock"
    return match.group(1)


SCRIPT = textwrap.dedent(
    """
    import importlib.util, json, sys
    import numpy as np
    from fmpy import simulate_fmu
    out = {"fmus_importable": importlib.util.find_spec("fmus") is not None,
           "cosim_importable": importlib.util.find_spec("cosim") is not None}
    # the controller alone, its plant inputs held at hover, with gains that hold the weight
    start = {"MRACController": {"theta": 1.5707963267948966, "K_hat0_scale": 1.0}}
    for path in sys.argv[1:]:
        name = path.rsplit("/", 1)[-1][:-4]
        r = simulate_fmu(path, stop_time=1.0, step_size=0.01, output_interval=0.01, start_values=start.get(name, {}))
        out[path] = {name: float(r[name][-1]) for name in r.dtype.names}
    # an output-tracking law: its M~ must come from the shipped data, cvxpy is not there to solve (33)
    out["cvxpy_importable"] = importlib.util.find_spec("cvxpy") is not None
    ctrl = next(p for p in sys.argv[1:] if p.endswith("MRACController.fmu"))
    from fmpy import read_model_description
    (law,) = [v for v in read_model_description(ctrl).modelVariables if v.name == "law"]
    item = next(int(i.value) for i in law.declaredType.items if i.name == "mrac-pp-output")
    r = simulate_fmu(ctrl, stop_time=0.1, step_size=0.01, output_interval=0.01,
                     start_values={"law": item, "theta": 1.5707963267948966})
    out["output_law"] = {"time": float(r["time"][-1]), "eMe": float(r["eMe"][-1]), "bound": float(r["eMe_bound"][-1])}
    print(json.dumps(out))
    """
)


@pytest.mark.slow
def test_fmus_run_in_a_fresh_venv_with_only_their_dependencies(fmu_dir: Path, tmp_path: Path) -> None:
    """A venv with only fmpy, pythonfmu, numpy and scipy (the project not installed) runs every FMU alone."""
    env_dir = tmp_path / "venv"
    LOCKED = [f"{n}=={_locked(n)}" for n in ("fmpy", "pythonfmu", "numpy", "scipy")]
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / "bin" / "python"
    pip = subprocess.run(
        [str(python), "-m", "pip", "install", "-q", *LOCKED],
        capture_output=True,
        text=True,
    )
    if pip.returncode and OFFLINE.search(pip.stderr):
        pytest.skip(f"the package index is unreachable (this test installs {' '.join(LOCKED)}): {pip.stderr[-300:]}")
    assert pip.returncode == 0, pip.stderr[-2000:]
    paths = [str(fmu_dir / f"{s.model_identifier}.fmu") for s in CATALOG]
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    proc = subprocess.run(
        [str(python), "-c", SCRIPT, *paths], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out.pop("fmus_importable") is False
    assert out.pop("cosim_importable") is False
    assert out.pop("cvxpy_importable") is False
    output_law = out.pop("output_law")  # initialized without cvxpy (the shipped M~), and ran inside its bound
    assert output_law["time"] == pytest.approx(0.1) and 0.0 < output_law["eMe"] < output_law["bound"]
    plant = out[str(fmu_dir / "QuadBiplane.fmu")]
    assert abs(plant["z"]) < 1e-9 and abs(plant["theta"] - np.pi / 2) < 1e-12  # hovers on its start thrusts
    reference = out[str(fmu_dir / "Reference.fmu")]
    assert reference["z_user"] == pytest.approx(-0.4)  # (65) at t = 1 s
    assert set(out) == set(paths)
    assert all(row["time"] == pytest.approx(1.0) for row in out.values())  # every FMU ran the whole second
