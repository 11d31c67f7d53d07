"""``tailsitter ... | head``: a reader that goes away is no error of ours (no traceback, no bug line)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# stdout is a pipe whose reader is gone: the first write raises BrokenPipeError (Python ignores SIGPIPE)
CHILD = (
    "import os, sys; r, w = os.pipe(); os.close(r); os.dup2(w, 1); "
    "from cosim.cli import main; sys.exit(main(['host-env']))"
)


def test_a_closed_stdout_exits_141_quietly() -> None:
    done = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 141, done.stderr
    assert "Traceback" not in done.stderr and "internal error" not in done.stderr, done.stderr
