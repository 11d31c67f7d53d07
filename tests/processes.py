"""Processes the tests start (dask schedulers and workers, each in a session of its own)."""

from __future__ import annotations

import os
import signal
import subprocess


def kill_group(proc: subprocess.Popen) -> None:
    """SIGKILL ``proc``'s process group (a worker and its nanny, or a scheduler) and reap it; gone already is fine."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()
