"""The columns the paper's metrics and figures read: what a run records whatever ``--record`` leaves out.

:func:`cosim.runner.recording_for` records them in every run that thins its table, and keeps
:data:`METRIC_COLUMNS` at every step in memory (:attr:`~cosim.core.results.Results.every_step`), so that the
metrics of a run with an output interval are those of the full run, to the bit.
"""

from __future__ import annotations

from .metrics import (
    EME,
    EME_BOUND,
    EME_BOUND_INNER,
    EME_BOUND_OUTER,
    EME_INNER,
    EME_OUTER,
    OUTPUT_ERROR_COLUMNS,
    STATE_ERROR_COLUMNS,
    T_LOWER,
    T_UPPER,
)

#: What :func:`.metrics.compute_metrics` reads: recorded, and kept at every step while the rows thin.
METRIC_COLUMNS = (
    *STATE_ERROR_COLUMNS,
    *OUTPUT_ERROR_COLUMNS,
    EME,
    EME_BOUND,
    EME_INNER,
    EME_OUTER,
    EME_BOUND_INNER,
    EME_BOUND_OUTER,
    "plant.z",
    T_UPPER,
    T_LOWER,
)
#: What the scenarios' figures draw (:mod:`.figures`, :mod:`.plotting`) besides: recorded whatever ``--record``.
FIGURE_COLUMNS = (
    "plant.x",
    "plant.theta",
    "reference.x_user",
    "reference.z_user",
    "controller.theta_cmd",
    "controller.u_outer_1",
    "controller.u_outer_2",
    "controller.u_inner",
    "controller.F_X",
    "controller.F_Z",
    "controller.M_y",
    "allocator.T_hat",
    "plant.L",
    "plant.D",
    "plant.M_a",
    "controller.L_hat",
    "controller.D_hat",
    "controller.M_hat",
)
