#!/usr/bin/env bash
# Show that the V.B numbers do not depend on the SDP solver build: two venvs that differ in cvxpy and Clarabel
# (A: requirements.lock; B: the lock with cvxpy 1.8.2 and Clarabel 0.10.0) give the same M~ bits and the same
# V.B reproduction trajectory to the bit. Each venv's own LMI solve is reported beside (on one machine it
# may or may not differ: what moves it is the solver build and the BLAS kernel, docs/dependencies.md).
#
#   bash scripts/solver_independence.sh [STOP_TIME]      (default 11.6 s: the V.B run to its stop at 11.51 s)
#
# About 3 minutes: two venvs (pip's cache off) and a 1 ms V.B run in each. Exit status 0 iff they agree.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
STOP=${1:-11.6}
WORK=$(mktemp -d -t tailsitter-solvers-XXXXXX)
trap 'rm -rf "$WORK"' EXIT
export PIP_NO_CACHE_DIR=1 OPENBLAS_NUM_THREADS=1
# The lock without cvxpy and clarabel (each entry is its pin line and its indented hash lines).
awk '/^[a-z]/{skip = ($0 ~ /^(cvxpy|clarabel)==/)} !skip' requirements.lock > "$WORK/rest.lock"
for v in A B; do
  "$PYTHON" -m venv "$WORK/$v"
  if [ "$v" = A ]; then
    "$WORK/$v/bin/python" -m pip install -q --require-hashes --no-deps -r requirements.lock
  else
    "$WORK/$v/bin/python" -m pip install -q --require-hashes --no-deps -r "$WORK/rest.lock"
    "$WORK/$v/bin/python" -m pip install -q --no-deps cvxpy==1.8.2 clarabel==0.10.0
  fi
done
cat > "$WORK/probe.py" <<'PY'
import hashlib, json, sys
from importlib import metadata
from pathlib import Path

import numpy as np

from cosim import runner
from fmus.controller.extended_design import build_design
from fmus.controller.lmi import solve_lmi
from fmus.controller.output_parameters import OutputParams

def digest(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()[:16]

run = runner.prepare(scenario="output-tracking", law="mrac-pp-output", stop_time=float(sys.argv[1]), step=0.001)
design = build_design(OutputParams.from_values(run.system.parameters["controller"]))
own = solve_lmi(design.A_ref)
res = runner.simulate(run, Path(sys.argv[2]), engine="inprocess")
print(json.dumps({
    "versions": {k: metadata.version(k) for k in ("cvxpy", "clarabel", "numpy", "scipy")},
    "M_origin": design.M_origin,
    "M_used": digest(design.M),
    "M_own_solve": digest(own.M),
    "own_condition": own.condition,
    "own_gap": own.gap,
    "trajectory": digest(res.time, *(res[c] for c in res.columns)),
    "steps": len(res.time) - 1,
    "stop": res.stop_reason,
}))
PY
for v in A B; do
  mkdir -p "$WORK/out$v"
  PYTHONPATH="$PWD" "$WORK/$v/bin/python" "$WORK/probe.py" "$STOP" "$WORK/out$v" | tail -1 > "$WORK/$v.json"
done
"$PYTHON" - "$WORK/A.json" "$WORK/B.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for key in a:
    same = "same" if a[key] == b[key] else "DIFFERENT"
    print(f"{key:13s} {same:9s} A: {a[key]}\n{'':23s} B: {b[key]}")
ok = all(a[k] == b[k] for k in ("M_used", "trajectory", "steps", "stop"))
print("the V.B run is independent of the solver build" if ok else "the V.B run DEPENDS on the solver build")
sys.exit(0 if ok else 1)
PY
