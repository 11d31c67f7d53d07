"""A results.csv that cannot be written: the run ends with every step it computed and a cause naming the file.

The disk fills up for real: RLIMIT_FSIZE caps the size of any file this process writes (SIGXFSZ ignored, so a
write past the cap fails with EFBIG, after a partial write, as on a full disk), whatever the writer's code.
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from cosim import runner
from cosim.core.results import CsvStream, Results, ResultsWriteError

#: The first chunk of 200 rows of the open-loop plant fits (about 44 kB with its header), the second does not.
CAP = 60_000


def _cap_file_size(nbytes: int) -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))


@contextmanager
def file_size_cap(nbytes: int) -> Iterator[None]:
    old, handler = resource.getrlimit(resource.RLIMIT_FSIZE), signal.getsignal(signal.SIGXFSZ)
    _cap_file_size(nbytes)
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old)
        signal.signal(signal.SIGXFSZ, handler)


def _open_on(path: Path) -> list[str]:
    """The file descriptors of this process open on ``path``."""
    fds = Path("/proc/self/fd")
    return [fd.name for fd in fds.iterdir() if os.path.realpath(fd) == str(path.resolve())]


def _open_loop_run(stream: Path | None = None):  # noqa: ANN202 - Results
    run = runner.prepare(system="open-loop", stop_time=0.5, step=0.001)
    with runner.make_kernel(run.system, Path("none"), engine="inprocess") as kernel:
        return kernel.run(0.5, 0.001, stream=stream)


def test_a_full_disk_mid_run_keeps_every_step_and_names_the_file(tmp_path: Path) -> None:
    whole = _open_loop_run()
    path = tmp_path / "results.csv"
    with file_size_cap(CAP):
        r = _open_loop_run(stream=path)
    assert not r.completed and r.stop.kind == "write-failed"
    assert r.stop_reason == (
        f"write-failed: {path}: File too large at t = 0.399 s (the results hold every step; the file rows up to "
        "t = 0.199 s)"
    )
    assert r.stop.detail == f"{path}: File too large" and r.stop.time == 0.399
    assert len(r.time) == 400  # every step computed, up to the row whose write failed
    for name, values in r.columns.items():
        np.testing.assert_array_equal(values, whole[name][:400], err_msg=name)
    assert _open_on(path) == []  # the file is closed
    assert path.read_bytes().endswith(b"\n")  # cut back to its last whole row
    back = Results.read_csv(path)
    assert len(back.time) == 200 and back.time[-1] == 0.199
    np.testing.assert_array_equal(back["plant.z"], r["plant.z"][:200])


def test_close_closes_the_file_when_its_last_write_fails(tmp_path: Path) -> None:
    path = tmp_path / "results.csv"
    stream = CsvStream(path, ["a"], {}, {})
    header = path.read_bytes()
    stream.append(0.0, [1.0])
    with file_size_cap(len(header) + 4), pytest.raises(OSError, match="File too large"):
        stream.close()  # the row "0.0,1.0\n" is 8 bytes: 4 of them fit
    assert _open_on(path) == []
    assert path.read_bytes() == header == b"time,a\r\n"


def test_a_header_that_cannot_be_written_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "results.csv"
    path.symlink_to("/dev/full")
    with pytest.raises(ResultsWriteError) as info:
        CsvStream(path, ["a"], {}, {})
    assert str(info.value) == f"cannot write {path}: No space left on device"
    assert _open_on(path) == []


def test_simulate_exits_3_with_the_write_failure_and_writes_the_metrics(tmp_path: Path) -> None:
    out = tmp_path / "r"
    proc = subprocess.run(
        [sys.executable, "-m", "cosim.cli", "simulate", "--engine", "inprocess", "--stop-time", "0.5",
         "--step", "0.001", "--out", str(out)],
        capture_output=True, text=True, cwd=tmp_path, timeout=120, preexec_fn=lambda: _cap_file_size(CAP),
    )  # fmt: skip
    assert proc.returncode == 3, proc.stderr
    line = f"tailsitter: write-failed: {out / 'results.csv'}: File too large at t = 0.399 s"
    assert proc.stderr.startswith(line) and "Traceback" not in proc.stderr, proc.stderr
    import json

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["completed"] is False and metrics["final_time"] == 0.399
    assert metrics["stop_reason"].startswith(f"write-failed: {out / 'results.csv'}")
