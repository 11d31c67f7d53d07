#!/usr/bin/env bash
# Run the suite against the newest versions pyproject.toml allows (not the lock) and report what changes.
#
#   bash scripts/newest.sh [pytest args...]
#
# Builds a throw-away venv (pip's cache off), installs the project with its test extra at the newest allowed
# versions, prints every package whose version differs from requirements.lock, then runs ruff and pytest
# in it. Exit status: pytest's. Use it before refreshing the lock (docs/dependencies.md).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
WORK=$(mktemp -d -t tailsitter-newest-XXXXXX)
trap 'rm -rf "$WORK"' EXIT
"$PYTHON" -m venv "$WORK/venv"
export PIP_NO_CACHE_DIR=1
"$WORK/venv/bin/python" -m pip install -q --upgrade --upgrade-strategy eager -e '.[test]'
"$WORK/venv/bin/python" -m pip freeze --exclude-editable > "$WORK/newest.txt"
echo "== versions that differ from requirements.lock (lock -> newest allowed)"
"$WORK/venv/bin/python" - requirements.lock "$WORK/newest.txt" <<'PY'
import re
import sys

def pins(path):
    out = {}
    for line in open(path):
        m = re.match(r"^([A-Za-z0-9_.\-]+)==([^\s;\\]+)", line)
        if m:
            out[re.sub(r"[-_.]+", "-", m.group(1)).lower()] = m.group(2)
    return out

lock, new = pins(sys.argv[1]), pins(sys.argv[2])
changed = 0
for name in sorted(set(lock) | set(new)):
    if lock.get(name) != new.get(name):
        changed += 1
        print(f"  {name}: {lock.get(name, '-')} -> {new.get(name, '-')}")
print(f"  {changed} package(s) differ" if changed else "  none: the lock is the newest allowed")
PY
echo "== the suite on the newest allowed versions"
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
"$WORK/venv/bin/ruff" check fmus cosim tests bench scripts || true
status=0
"$WORK/venv/bin/python" -m pytest -q "$@" || status=$?
echo "== newest allowed versions: pytest exit status $status (0: the lock can be refreshed, see docs/dependencies.md)"
exit $status
