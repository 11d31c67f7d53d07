"""``python -m cosim.bench``: the benchmark (:mod:`cosim.bench.suite`)."""

import sys

from .suite import main

sys.exit(main())
