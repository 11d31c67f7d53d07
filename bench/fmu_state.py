"""Size and cost of an FMU state (fmi2GetFMUstate / fmi2SetFMUstate / serialization), another commit against this tree.

``python bench/fmu_state.py [--commit 4a9d2cd] [--calls 200]`` runs, in child processes with each tree's own
``fmus/`` first on the path, every slave class of the catalog in process: initialization with the inputs of
tests/test_fmu_state.py, 20 steps of 10 ms, then ``--calls`` times ``_get_fmu_state`` and ``_set_fmu_state``
(what pythonfmu 0.7.0 calls for fmi2GetFMUstate and fmi2SetFMUstate) and the size of the serialized state
(``_fmu_state_to_bytes``, fmi2SerializeFMUstate). Prints microseconds per call (medians of 5 batches) and bytes.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import importlib, json, statistics, sys, time
from fmus.packaging.catalog import CATALOG
calls = int(sys.argv[1])
settings = {
    "QuadBiplane": {"T_upper": 10.0, "T_lower": 10.3, "vx0": 3.0, "theta0": 1.3},
    "ThrustAllocator": {"F_X": 3.0, "F_Z": 20.0, "M_y": 0.4, "theta_cmd": 1.4, "theta": 1.5},
    "Reference": {},
    "MRACController": {"law": "mrac-pp", "K_hat0_scale": 1.0, "theta": 1.5707963267948966, "z_user": -0.5,
                       "vz_user": -0.4, "x_user": 0.2},
    "PDController": {"x_user": 0.2, "z_user": -0.5, "vx": 0.1, "theta": 1.5},
}
out = {}
for spec in CATALOG:
    if spec.model_identifier not in settings:  # the disturbance FMUs, not in 4a9d2cd: compared where both have them
        continue
    cls = getattr(importlib.import_module(f"fmus.{spec.package}.slave"), spec.model_identifier)
    s = cls(instance_name="x")
    vr = {name: i for i, name in enumerate(s._names)}
    for name, value in settings[spec.model_identifier].items():
        (s.set_string if isinstance(value, str) else s.set_real)([vr[name]], [value])
    s.setup_experiment(0.0)
    s.exit_initialization_mode()
    outputs = [vr[p.name] for p in cls.PORTS if p.causality == "output" and p.kind == "Real"]
    for k in range(20):
        s.get_real(outputs)
        s.do_step(0.01 * k, 0.01)
    state = s._get_fmu_state()
    size = len(s._fmu_state_to_bytes(state))
    times = {}
    for name, call in (("get", s._get_fmu_state), ("set", lambda: s._set_fmu_state(state))):
        samples = []
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(calls):
                call()
            samples.append((time.perf_counter() - t0) / calls * 1e6)
        times[name] = statistics.median(samples)
    out[spec.model_identifier] = {"bytes": size, "get_us": times["get"], "set_us": times["set"]}
print(json.dumps(out))
"""


def child(tree: Path, calls: int) -> dict:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", CHILD, str(calls)], env=env, capture_output=True, text=True, cwd=tree)
    if out.returncode:
        raise SystemExit(out.stderr)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--commit", default="4a9d2cd")
    p.add_argument("--calls", type=int, default=200)
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="fmu_state_") as tmp:
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", args.commit, "fmus"], capture_output=True, check=True
        )
        subprocess.run(["tar", "-x", "-C", tmp], input=archive.stdout, check=True)
        old, new = child(Path(tmp), args.calls), child(ROOT, args.calls)
    print(f"FMU state: {args.commit} -> work tree (serialized bytes; us per _get_fmu_state / _set_fmu_state)")
    for name in (n for n in new if n in old):
        o, n = old[name], new[name]
        print(
            f"  {name:<16} {o['bytes']:>7} -> {n['bytes']:>6} B   get {o['get_us']:8.1f} -> {n['get_us']:6.1f} us"
            f"   set {o['set_us']:8.1f} -> {n['set_us']:6.1f} us"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
