#!/usr/bin/env bash
# The long proof that the FMUs leave their hosts cleanly (README "C and C++ hosts"), about 30 min on 2 busy cores:
# tests/c_host/fmi_host.c, returning from main, runs each of the five FMUs 50 times plain (under
# `tailsitter host-env`'s variables) and 50 times embedded (`--embed-python`, empty environment), and all
# five in one process 10 times each way, with instantiate/free cycles and dlclose; then `fmpy simulate`
# of `tailsitter container` 20 times without OPENBLAS_NUM_THREADS. Prints one line per kind of run, the
# count of exit status 0; exits non-zero if any run did not exit 0. The suite's short version:
# tests/test_c_host.py. Options: --runs N, --container-runs N, --fmus DIR (default: build afresh).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! setup=$(bash scripts/setup.sh 2>&1); then
  echo "$setup" >&2
  exit 1
fi
unset OPENBLAS_NUM_THREADS
exec .venv/bin/python tests/host_stress.py "$@"
