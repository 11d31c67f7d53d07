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
        stop_time, step_size: Default experiment written into the model description.
        variable_step: ``canHandleVariableCommunicationStepSize`` (FMI 2.0 section 4.3.1): False for a model
            whose default output needs the length of the coming step in advance.
    """

    model_identifier: str
    package: str
    description: str
    stop_time: float = 50.0
    step_size: float = 0.01
    variable_step: bool = True

    def ports(self) -> tuple[Port, ...]:
        """The port declarations of the model (``fmus.<package>.ports.PORTS``)."""
        module = importlib.import_module(f"fmus.{self.package}.ports")
        return tuple(module.PORTS)


CATALOG: tuple[FmuSpec, ...] = (
    FmuSpec("Reference", "reference", "User-defined reference trajectory of Sec. V (eqs 65, 67) or a CSV file"),
    FmuSpec(
        "MRACController",
        "controller",
        "Baseline inversion (55, 56, 60), command pitch (58) and MRAC / MRAC for prescribed performance",
    ),
    FmuSpec("ThrustAllocator", "allocator", "Thrust realization of the quad-biplane (62)-(64)"),
    FmuSpec("QuadBiplane", "plant", "Longitudinal dynamics of a quad-biplane tail-sitter (42)-(53)"),
    FmuSpec(
        "PDController", "pdcontroller", "Plain PD position and attitude controller with the ports of MRACController"
    ),
    FmuSpec("Wind", "wind", "Steady wind, 1-cosine gust and Dryden turbulence (MIL-F-8785C) in the inertial frame"),
    FmuSpec("Sensors", "sensors", "Bias, seeded Gaussian noise and delay on the plant's measured outputs"),
    FmuSpec(
        "Motors",
        "motors",
        "Thrust saturation, rate limit and first-order lag of the two propeller pairs",
        variable_step=False,  # output = 'step-mean' (the default) is the mean over a step of known length
    ),
)


def find(model_identifier: str) -> FmuSpec:
    """The catalog entry of a model identifier."""
    for spec in CATALOG:
        if spec.model_identifier == model_identifier:
            return spec
    known = ", ".join(s.model_identifier for s in CATALOG)
    raise KeyError(f"unknown FMU {model_identifier!r}; known: {known}")
