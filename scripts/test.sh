#!/usr/bin/env bash
# Set up .venv and run the checks: ruff, then the whole test suite (it builds the FMUs itself).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# One BLAS thread: OpenBLAS's pool races with pythonfmu's interpreter thread at process exit.
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
.venv/bin/ruff check fmus cosim tests bench scripts research
.venv/bin/ruff format --check fmus cosim tests bench scripts research
.venv/bin/python -m pytest "$@"
