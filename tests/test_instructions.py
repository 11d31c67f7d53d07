"""bench/instructions.py counts what runs between its two marks, deterministically and in proportion to the work."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import instructions  # noqa: E402

#: A child with the bench's marks around n iterations of a fixed piece of work; it also calls getppid before
#: the first mark, as an import that runs ldconfig does in the real children.
WORK = """
import os, sys
n = int(sys.argv[1])
os.getppid()
sum(range(50))
os.getppid(), os.getppid()
for _ in range(n):
    sum(range(100))
os.getppid(), os.getppid()
"""


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_the_count_between_the_marks_is_the_marked_work(tmp_path: Path) -> None:
    """Twice the iterations, twice the instructions (the loop's fixed cost is a few hundred instructions
    against 2 000 per iteration); the same run counted twice, the same count: what lets the bench compare
    engines on a noisy machine."""
    from concurrent.futures import ThreadPoolExecutor

    runs = (("2000", "a"), ("2000", "b"), ("4000", "c"))
    with ThreadPoolExecutor(len(runs)) as pool:  # three children under callgrind side by side
        one, again, two = pool.map(lambda r: instructions._count(WORK, [r[0]], tmp_path / f"{r[1]}.cg"), runs)
    assert one > 2000 * 1000  # sum(range(100)) is well over a thousand instructions
    assert abs(again - one) <= 1e-3 * one
    assert two / one == pytest.approx(2.0, rel=0.01)


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_a_child_without_two_marks_is_refused(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="do not show two marks"):
        instructions._count("import os\nos.getppid()\n", [], tmp_path / "d.cg")
