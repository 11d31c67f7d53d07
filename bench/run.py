"""Benchmark of the co-simulation master (issue #6): ``python bench/run.py [--fmus DIR] [--json FILE]``.

The same as ``tailsitter bench``: the Sec V.A loop (and the PD loop) on the floor (the models' own code in a
plain Python loop), on the master (Gauss-Seidel, Jacobi) and in fmpy.ssp, libcosim and ecos, interleaved in
one process; a table on stdout and the JSON file. The logic is in :mod:`cosim.bench`.
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # OpenBLAS threads race pythonfmu at exit

from cosim.bench.suite import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
