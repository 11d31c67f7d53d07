"""Shared fixtures: the project's FMUs are built once per test session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from fmus.packaging import build_all

# Subprocesses the tests start (CLI runs, hosts) use one BLAS thread, as scripts/test.sh does.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# The FMUs the tests build carry their hot modules compiled for this interpreter only (empty: this one): each other
# CPython found would add a compile per module and build on a machine whose cache is cold.
# tests/test_native_build.py builds for every CPython found, as `tailsitter build` does.
os.environ.setdefault("TAILSITTER_NATIVE_PYTHONS", "")


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with every FMU of the catalog, built and validated by `fmus.packaging.build_all`."""
    out = tmp_path_factory.mktemp("dist")
    build_all(out)
    return out


def scenario_run(fmu_dir: Path, scenario: str, law: str):  # noqa: ANN201 - (Run, Results, metrics)
    """A paper scenario's run under its reproduction preset and default step, through FMI, with its metrics."""
    from cosim import runner

    run = runner.prepare(scenario=scenario, law=law)
    results = runner.simulate(run, fmu_dir)
    return run, results, runner.run_metrics(run, results)
