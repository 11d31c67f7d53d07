"""Every FMU in a C host (tests/c_host/fmi_host.c, compiled here with gcc): a process with no Python.

With ``tailsitter build --embed-python`` the FMUs run in a C host started with an empty environment:
no LD_PRELOAD, no PYTHONHOME, no PYTHONPATH. Without it they need ``tailsitter host-env``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from host_stress import (
    STEPS,
    H,
    compile_host,
    container_runs,
    host_args,
    host_runs,
    outputs_of,
    plain_and_embedded,
    summary,
)

from cosim.core.master import simulate
from cosim.core.system import System
from cosim.interop.hostenv import HELPER, embedded_runtime
from fmus.packaging import CATALOG


@pytest.fixture(scope="module")
def host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("gcc") is None and shutil.which("cc") is None:
        pytest.skip("no C compiler")
    return compile_host(tmp_path_factory.mktemp("c_host") / "fmi_host")


@pytest.fixture(scope="module")
def embedded(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("embedded")
    plain_and_embedded(fmu_dir, out)
    return out


def run_host(host: Path, fmu: Path, workdir: Path, env: dict[str, str], prefix: list[str] | None = None):  # noqa: ANN201
    proc = subprocess.run(
        [*(prefix or []), str(host), *host_args(fmu, workdir)], capture_output=True, text=True, env=env, timeout=120
    )
    return proc, [v.name for v in outputs_of(read_model_description(str(fmu)))]


def rows_of(stdout: str, ident: str, cycle: int = 0) -> np.ndarray:
    """The host's lines "<ident> <cycle> t v1 v2 ..." of one FMU and cycle, as an array of [t, v1, ...]."""
    rows = [line.split()[2:] for line in stdout.splitlines() if line.startswith(f"{ident} {cycle} ")]
    return np.array([[float(x) for x in row] for row in rows])


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
def test_an_embedded_fmu_runs_in_a_c_host_with_an_empty_environment(
    spec, host: Path, embedded: Path, tmp_path: Path
) -> None:  # noqa: ANN001
    fmu = embedded / f"{spec.model_identifier}.fmu"
    assert embedded_runtime(fmu)["home"] == sys.base_prefix
    proc, names = run_host(host, fmu, tmp_path, env={})  # no LD_PRELOAD, no PYTHON*, not even PATH
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    assert "python before dlopen: no" in lines and "libpython mapped before dlopen: no" in lines
    assert "libpython mapped after the run: yes" in lines and lines[-1] == "ok"
    rows = rows_of(proc.stdout, spec.model_identifier)
    assert rows.shape == (STEPS, 1 + len(names))
    # The same FMU alone in the master (a Python host), inputs and parameters at their start values.
    before = dict(os.environ)
    alone = simulate(System({"fmu": str(fmu)}, [], {}, "alone"), tmp_path, STEPS * H, H)
    child = subprocess.run(["env"], capture_output=True, text=True).stdout  # the process's real environment
    assert "PYTHONHOME=" not in child or "PYTHONHOME" in before  # the helper left the Python host alone
    for j, name in enumerate(names):
        np.testing.assert_allclose(rows[:, 1 + j], alone[f"fmu.{name}"][1:], rtol=0, atol=1e-12, err_msg=name)


def test_a_plain_fmu_fails_in_a_c_host_and_runs_with_host_env(host: Path, fmu_dir: Path, tmp_path: Path) -> None:
    fmu = fmu_dir / "MRACController.fmu"
    with zipfile.ZipFile(fmu) as zf:
        assert not any(n.endswith(HELPER) for n in zf.namelist())
    proc, _ = run_host(host, fmu, tmp_path / "plain", env={})
    # the status shim loads (no Python symbols); pythonfmu's binary behind it does not, and
    # fmi2Instantiate says why through the FMI logger
    assert proc.returncode == 3 and "undefined symbol: _Py_NoneStruct" in proc.stdout + proc.stderr
    # `tailsitter host-env -- TOOL` starts the tool with LD_PRELOAD, PYTHONHOME and PYTHONPATH.
    prefix = [sys.executable, "-m", "cosim.cli", "host-env", "--"]
    proc, _ = run_host(host, fmu, tmp_path / "env", env={"PATH": "/usr/bin:/bin"}, prefix=prefix)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    assert proc.stdout.splitlines()[-1] == "ok"


def test_host_env_prints_the_environment(capsys) -> None:  # noqa: ANN001
    from cosim.cli import main

    assert main(["host-env"]) == 0
    out = capsys.readouterr().out
    assert "export LD_PRELOAD=" in out and f"export PYTHONHOME='{sys.base_prefix}'" in out
    assert main(["host-env", "--no-preload"]) == 0
    assert "LD_PRELOAD" not in capsys.readouterr().out


def _assert_said_why(proc: subprocess.CompletedProcess[str], ident: str, why: str) -> None:
    # 134 would be the host's abort on a NULL category: the shim names the standard's category instead
    assert proc.returncode == 3, (proc.returncode, proc.stderr[-3000:])
    assert f"{ident}: fmi2Instantiate failed" in proc.stderr
    fatal = [line for line in proc.stderr.splitlines() if line.startswith(f"[logStatusFatal] {ident} (status 4): ")]
    assert fatal and why in proc.stderr, proc.stderr[-3000:]


#: The models that import numpy (the allocator's and the PD controller's maths are plain floats).
NUMPY_MODELS = ("Reference", "MRACController", "QuadBiplane")


@pytest.mark.parametrize("ident", NUMPY_MODELS)
def test_a_model_without_numpy_says_why_to_a_host_that_rejects_null(
    ident: str, host: Path, embedded: Path, tmp_path: Path
) -> None:
    """numpy cannot be imported: pythonfmu logs its fatal error with category NULL; the shim names the category.

    The test host aborts (status 134) on a NULL category, instance name or message, as hosts that print them do.
    """
    fake = tmp_path / "hidden" / "numpy"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('raise ImportError("numpy is hidden by the test")\n')
    fmu = embedded / f"{ident}.fmu"
    paths = [str(fake.parent), *embedded_runtime(fmu)["paths"]]
    proc, _ = run_host(host, fmu, tmp_path, env={"PYTHONPATH": os.pathsep.join(paths)})
    _assert_said_why(proc, ident, "numpy is hidden by the test")


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
def test_a_model_that_cannot_start_says_why_to_a_host_that_rejects_null(
    spec, host: Path, embedded: Path, tmp_path: Path
) -> None:  # noqa: ANN001
    """The model's module fails to import (the unzipped FMU's entry module is broken here): the same NULL path."""
    args = host_args(embedded / f"{spec.model_identifier}.fmu", tmp_path)
    resources = tmp_path / spec.model_identifier / "resources"
    entry = resources / f"{(resources / 'slavemodule.txt').read_text().strip()}.py"
    entry.write_text('raise ImportError("the model is broken by the test")\n' + entry.read_text())
    proc = subprocess.run([str(host), *args], capture_output=True, text=True, env={}, timeout=120)
    _assert_said_why(proc, spec.model_identifier, "the model is broken by the test")


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
def test_a_resource_uri_that_points_nowhere_is_refused_with_a_reason(
    spec, host: Path, embedded: Path, tmp_path: Path
) -> None:  # noqa: ANN001
    """pythonfmu 0.7.0 calls a NULL class when it finds no model there (segfault); the shim checks first."""
    args = host_args(embedded / f"{spec.model_identifier}.fmu", tmp_path)
    refused = {
        (tmp_path / "nowhere").as_uri(): "there is no readable slavemodule.txt",
        "file:relative/path": "it is not a file URI of an absolute local path",
        "http://example.org/resources": "it is not a file URI of an absolute local path",
        "file://server/share/resources": "it is not a file URI of an absolute local path",
    }
    for uri, why in refused.items():
        args[3] = uri
        proc = subprocess.run([str(host), *args], capture_output=True, text=True, env={}, timeout=120)
        _assert_said_why(proc, spec.model_identifier, f"cannot use the resource location {uri}: {why}")


def test_resource_uris_with_escapes_and_other_file_forms_work(host: Path, embedded: Path, tmp_path: Path) -> None:
    """A folder named "run (2) é ü": %28, %C3%A9 (Path.as_uri, fmpy) crashed pythonfmu, which decodes only %20."""
    folder = tmp_path / "run (2) é ü"
    args = host_args(embedded / "ThrustAllocator.fmu", folder)
    resources = folder / "ThrustAllocator" / "resources"
    expected = None
    for uri in (resources.as_uri(), "file://localhost" + str(resources), "file:" + str(resources), str(resources)):
        args[3] = uri
        proc = subprocess.run([str(host), *args], capture_output=True, text=True, env={}, timeout=120)
        assert proc.returncode == 0, (uri, proc.stderr[-2000:])
        rows = rows_of(proc.stdout, "ThrustAllocator")
        assert rows.shape[0] == STEPS
        expected = rows if expected is None else expected
        np.testing.assert_array_equal(rows, expected)


def test_hostile_strings_reach_a_c_host_verbatim_and_whole(host: Path, embedded: Path, tmp_path: Path) -> None:
    """%s, %n, non-ASCII and 100 kB values of a String parameter: the refusal arrives whole, byte for byte."""
    from test_fuzz_fmus import HOSTILE

    fmu = embedded / "MRACController.fmu"
    for k, value in enumerate(HOSTILE):
        args = host_args(fmu, tmp_path / str(k), strings={"law": value})
        proc = subprocess.run([str(host), *args], capture_output=True, env={}, timeout=120)
        assert proc.returncode == 3, (proc.returncode, proc.stderr[-2000:])  # refused at initialization, alive
        err = proc.stderr.decode("utf-8")
        head = f"[logStatusError] MRACController (status 3): MRACController: law = {value!r} is not one of 'mrac-pp'"
        assert head in err, err[:300]
        assert "MRACController: fmi2ExitInitializationMode failed with status 3" in err


def test_every_fmu_leaves_a_c_host_that_returns_from_main_with_exit_status_0(
    host: Path, fmu_dir: Path, embedded: Path, tmp_path: Path
) -> None:
    """The short version of scripts/host_stress.sh: each FMU twice, plain and embedded, and all five at once.

    The host returns from main: every atexit handler and library destructor runs. Before the status shim
    released pythonfmu's interpreter owner first (fmus/packaging/python_lifetime.c), MRACController aborted
    there ("free(): corrupted unsorted chunks", status 134) in about half the runs (25 and 23 of 50).
    """
    results = host_runs(host, plain_and_embedded(fmu_dir, embedded), tmp_path, runs=2)
    assert len(results) == 2 * (len(CATALOG) + 1)
    assert all(rc == 0 for runs in results.values() for rc, _ in runs), "\n".join(summary(results))


def test_fmpy_simulate_of_the_container_exits_0_with_openblas_threads(fmu_dir: Path, tmp_path: Path) -> None:
    """`fmpy simulate` of `tailsitter container` without OPENBLAS_NUM_THREADS: exit 0 (20 runs in the script)."""
    from cosim.cli import main

    loop = tmp_path / "loop.fmu"
    assert main(["container", "--fmus", str(fmu_dir), "--out", str(loop)]) == 0
    results = container_runs(loop, 2, tmp_path)
    assert all(rc == 0 for rc, _ in results), results
