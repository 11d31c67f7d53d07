"""Run the FMUs in the C test host (tests/c_host/fmi_host.c) and in `fmpy simulate` of the container, many times.

The helpers here serve tests/test_c_host.py (a short version of the stress runs in the suite) and
scripts/host_stress.sh (the long one: ``python tests/host_stress.py --runs 50 --container-runs 20``).
Every run must end with exit status 0: the host returns from main, so the exit-time destructors and atexit
handlers of every library run (where pythonfmu 0.7.0's binary corrupted the heap before the status shim
released its interpreter owner first: fmus/packaging/python_lifetime.c).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Iterable
from pathlib import Path

from fmpy import read_model_description

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "tests" / "c_host" / "fmi_host.c"
STEPS, H = 5, 0.01
#: How the runs vary the host: one instance; instantiate/free cycles; cycles, then dlclose of the binaries.
HOST_MODES = ((), ("--cycles", "3"), ("--cycles", "2", "--unload"))


def compile_host(out: Path) -> Path:
    """Compile the C test host into ``out`` (warnings are errors)."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        raise RuntimeError("no C compiler")
    flags = ["-O1", "-Wall", "-Wextra", "-Wformat=2", "-Werror"]
    subprocess.run([gcc, *flags, "-o", str(out), str(SOURCE), "-ldl"], check=True)
    return out


def outputs_of(md) -> list:  # noqa: ANN001
    """The Real outputs of a model description."""
    return [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


def host_args(fmu: Path, workdir: Path, steps: int = STEPS, strings: dict[str, str] | None = None) -> list[str]:
    """The host's arguments for one FMU (unzipped into ``workdir``): [--string VR=VALUE]... binary ... outputs."""
    md = read_model_description(str(fmu))
    ident = md.coSimulation.modelIdentifier
    unzip = workdir / ident
    if not unzip.exists():
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(unzip)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [a for name, value in (strings or {}).items() for a in ("--string", f"{vr[name]}={value}")]
    args += [str(unzip / "binaries" / "linux64" / f"{ident}.so"), ident, md.guid, (unzip / "resources").as_uri()]
    return args + [str(steps), repr(H), *(str(v.valueReference) for v in outputs_of(md))]


def _tail(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1][:200] if lines else ""


def host_runs(
    host: Path, kinds: dict[str, tuple[Path, dict[str, str]]], workdir: Path, runs: int
) -> dict[str, list[tuple[int, str]]]:
    """(exit status, last stderr line) of every run, by label.

    ``kinds`` maps a label to (folder of the five FMUs, the environment to start the host with). Each FMU
    runs ``runs`` times alone, and all five together in one process ``max(1, runs // 5)`` times, the host
    options cycling through HOST_MODES.
    """
    out: dict[str, list[tuple[int, str]]] = {}
    for k, (kind, (folder, env)) in enumerate(kinds.items()):
        fmus = sorted(folder.glob("*.fmu"))
        args = {fmu.stem: host_args(fmu, workdir / f"kind{k}") for fmu in fmus}
        together = [a for fmu in fmus for a in ("--and", *args[fmu.stem])][1:]
        jobs = [(f"{kind} {fmu.stem}", args[fmu.stem]) for fmu in fmus for _ in range(runs)]
        jobs += [(f"{kind} all {len(fmus)} in one process", together)] * max(1, runs // 5)
        for r, (label, fmu_args) in enumerate(jobs):
            cmd = [str(host), *HOST_MODES[r % len(HOST_MODES)], *fmu_args]
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
            status = proc.returncode
            if status == 0 and proc.stdout.splitlines()[-1:] != ["ok"]:
                status = -1  # exit 0 without finishing its run: counted as a failure
            out.setdefault(label, []).append((status, _tail(proc.stderr)))
    return out


def container_runs(loop: Path, runs: int, workdir: Path, stop_time: float = 0.5) -> list[tuple[int, str]]:
    """(exit status, last stderr line) of ``runs`` runs of `fmpy simulate` of a container FMU.

    OPENBLAS_NUM_THREADS is removed from the environment: scipy's OpenBLAS starts its thread pool.
    """
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    fmpy = Path(sys.executable).parent / "fmpy"
    cmd = [str(fmpy), "simulate", str(loop), "--stop-time", repr(stop_time), "--output-file", str(workdir / "c.csv")]
    results = []
    for _ in range(runs):
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
        results.append((proc.returncode, _tail(proc.stderr)))
    return results


def plain_and_embedded(fmu_dir: Path, embedded: Path) -> dict[str, tuple[Path, dict[str, str]]]:
    """The two ways to run the FMUs in a C host: plain ones under host-env's variables, embedded ones alone.

    ``embedded`` is the folder of the `--embed-python` copies; the missing ones are made there.
    """
    from cosim.interop.hostenv import embed_python, host_environment

    embedded.mkdir(parents=True, exist_ok=True)
    for fmu in sorted(fmu_dir.glob("*.fmu")):
        target = embedded / fmu.name
        if not target.exists():
            embed_python(shutil.copy(fmu, target))
    plain_env = {**host_environment(), "PATH": "/usr/bin:/bin"}  # what `tailsitter host-env --` starts with
    return {"plain (host-env)": (fmu_dir, plain_env), "embedded (empty environment)": (embedded, {})}


def summary(results: dict[str, Iterable[tuple[int, str]]]) -> list[str]:
    """One line per label: runs, how many exited 0, the other statuses and their last stderr line."""
    lines = []
    for label, runs in results.items():
        runs = list(runs)
        bad = [(rc, why) for rc, why in runs if rc != 0]
        text = f"{label:45s} {len(runs) - len(bad):3d}/{len(runs)} exit 0"
        if bad:
            kinds = sorted({f"{rc}: {why}" for rc, why in bad})
            text += f"  ({len(bad)} failed: " + "; ".join(kinds[:3]) + ")"
        lines.append(text)
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=50, help="C host runs of each FMU and kind (default 50)")
    parser.add_argument("--container-runs", type=int, default=20, help="fmpy simulate runs (default 20)")
    parser.add_argument("--fmus", type=Path, default=None, help="built FMUs (default: build them afresh)")
    args = parser.parse_args(argv)
    from fmus.packaging import build_all

    with tempfile.TemporaryDirectory(prefix="tailsitter_host_stress_") as tmp:
        work = Path(tmp)
        fmu_dir = args.fmus or work / "dist"
        if args.fmus is None:
            build_all(fmu_dir)
        host = compile_host(work / "fmi_host")
        results: dict[str, Iterable[tuple[int, str]]] = dict(
            host_runs(host, plain_and_embedded(fmu_dir, work / "embedded"), work / "unzipped", args.runs)
        )
        if args.container_runs:
            from cosim.cli import main as tailsitter

            loop = work / "loop.fmu"
            if tailsitter(["container", "--fmus", str(fmu_dir), "--out", str(loop)]) != 0:
                return 2
            results["fmpy simulate container (no OPENBLAS_NUM_THREADS)"] = container_runs(
                loop, args.container_runs, work
            )
        lines = summary(results)
        print("\n".join(lines))
        return 0 if all(rc == 0 for runs in results.values() for rc, _ in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
