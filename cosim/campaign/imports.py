"""Everything the campaign package takes from the rest of ``cosim``, in one module.

Re-pointing the campaigns at a rearranged ``cosim`` is an edit of these imports only (the module is not named after the
co-simulation kernel, :mod:`cosim.core.kernel`, which it does not re-export): the rest of :mod:`cosim.campaign` imports
from here. The simulation itself is called in one function,
:func:`cosim.campaign.tasks.run_task` (``runner.prepare``, ``runner.simulate``, ``runner.run_metrics``).
"""

from __future__ import annotations

from .. import paper as scenarios
from .. import runner
from ..core.errors import FmuError, TailsitterError
from ..core.grid import TimeGrid
from ..core.results import Results
from ..core.system import System, fmu_filename, split_name
from ..loop.disturbances import COMPONENTS as DISTURBANCE_COMPONENTS
from ..loop.disturbances import WIND_MODES, Disturbances
from ..loop.systems import closed_loop
from ..paper.metrics import l2_norm
from ..paper.plotting import DEG, new_figure, save
from ..paper.scenario import PRESETS
from ..provenance import builds_needed, code_digest, fmu_build_hash, package_versions, record, source_hashes

#: The keys of a campaign's ``disturbances`` table (the optional components' names).
DISTURBANCE_KEYS = tuple(DISTURBANCE_COMPONENTS)

__all__ = [
    "DEG",
    "builds_needed",
    "DISTURBANCE_KEYS",
    "Disturbances",
    "WIND_MODES",
    "PRESETS",
    "FmuError",
    "Results",
    "System",
    "TailsitterError",
    "closed_loop",
    "code_digest",
    "fmu_build_hash",
    "fmu_filename",
    "l2_norm",
    "new_figure",
    "package_versions",
    "record",
    "runner",
    "save",
    "scenarios",
    "source_hashes",
    "split_name",
    "TimeGrid",
]
