"""The paper's scenarios (Sec. V.A and V.B), their presets, metrics, figures and the comparison with the paper.

:mod:`.scenario` holds the classes (scenario, preset, deviation, diagnostic); :mod:`.state_tracking` and
:mod:`.output_tracking` the two scenarios of Sec. V; this module the registry.
"""

from __future__ import annotations

from ..core.errors import TailsitterError
from .output_tracking import OUTPUT_TRACKING
from .scenario import PRESETS, Deviation, Diagnostic, Scenario, Value
from .state_tracking import STATE_TRACKING

SCENARIOS: dict[str, Scenario] = {STATE_TRACKING.name: STATE_TRACKING, OUTPUT_TRACKING.name: OUTPUT_TRACKING}


def get(name: str) -> Scenario:
    """A scenario by name."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise TailsitterError(f"scenario {name!r} is not one of {', '.join(SCENARIOS)}") from None


__all__ = ["PRESETS", "SCENARIOS", "Deviation", "Diagnostic", "Scenario", "Value", "get"]
