"""The FMUs this project builds: one entry per model folder under ``fmus/``."""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from ..common.ports import Port


@dataclass(frozen=True)
class FmuSpec:
    """One buildable FMU.

    Attributes:
        model_identifier: FMI model identifier, also the slave class name in ``fmus/<package>/slave.py``.
        package: Sub-package of :mod:`fmus` holding the model (``plant``, ``controller``...).
        description: One line for ``modelDescription.xml``.
        stop_time, step_size: Default experiment written into the model description: one the FMU runs
            alone, with its start values, to the end.
        alone: What that default experiment shows (for its documentation).
        variable_step: ``canHandleVariableCommunicationStepSize`` (FMI 2.0 section 4.3.1): False for a model
            whose default output needs the length of the coming step in advance.
    """

    model_identifier: str
    package: str
    description: str
    stop_time: float = 50.0
    step_size: float = 0.01
    variable_step: bool = True
    alone: str = ""

    def ports(self) -> tuple[Port, ...]:
        """The port declarations of the model (``fmus.<package>.ports.PORTS``)."""
        module = importlib.import_module(f"fmus.{self.package}.ports")
        return tuple(module.PORTS)


CATALOG: tuple[FmuSpec, ...] = (
    FmuSpec(
        "Reference",
        "reference",
        "User-defined reference trajectory of Sec. V (eqs 65, 67) or a CSV file",
        50.0,
        0.01,
        alone="alone it plays the Sec V.A trajectory (65) over its 50 s.",
    ),
    FmuSpec(
        "MRACController",
        "controller",
        "Baseline inversion (55, 56, 60), command pitch (58) and MRAC / MRAC for prescribed performance",
        0.1,
        0.001,
        alone="alone, its plant inputs held at hover and its reference at the origin, it holds its bound for "
        "0.1 s and no longer (nothing moves the plant it commands): connect it in the loop below.",
    ),
    FmuSpec(
        "ThrustAllocator",
        "allocator",
        "Thrust realization of the quad-biplane (62)-(64)",
        1.0,
        0.01,
        alone="alone it maps its held inputs to thrusts (a static map).",
    ),
    FmuSpec(
        "QuadBiplane",
        "plant",
        "Longitudinal dynamics of a quad-biplane tail-sitter (42)-(53)",
        5.0,
        0.001,
        alone="alone it hovers in still air on its start thrusts (m g / 2 per pair).",
    ),
    FmuSpec(
        "PDController",
        "pdcontroller",
        "Plain PD position and attitude controller with the ports of MRACController",
        1.0,
        0.01,
        alone="alone it outputs the hover forces for its held inputs.",
    ),
    FmuSpec(
        "Wind",
        "wind",
        "Steady wind, 1-cosine gust and Dryden turbulence (MIL-F-8785C) in the inertial frame",
        10.0,
        0.01,
        alone="alone it outputs its wind (none with the default mode).",
    ),
    FmuSpec(
        "Sensors",
        "sensors",
        "Bias, seeded Gaussian noise and delay on the plant's measured outputs",
        1.0,
        0.01,
        alone="alone it passes its held inputs through (no bias, noise or delay by default).",
    ),
    FmuSpec(
        "Motors",
        "motors",
        "Thrust saturation, rate limit and first-order lag of the two propeller pairs",
        1.0,
        0.001,
        variable_step=False,  # output = 'step-mean' (the default) is the mean over a step of known length
        alone="alone it passes its held commands through (no lag or limit by default).",
    ),
)


def find(model_identifier: str) -> FmuSpec:
    """The catalog entry of a model identifier."""
    for spec in CATALOG:
        if spec.model_identifier == model_identifier:
            return spec
    known = ", ".join(s.model_identifier for s in CATALOG)
    raise KeyError(f"unknown FMU {model_identifier!r}; known: {known}")
