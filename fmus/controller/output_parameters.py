"""Typed parameters of the output-tracking laws (Thms II.2, III.2): :class:`OutputParams`.

The names and defaults are declared in :mod:`.output_specs`; the parameters both families of laws share
(m, I_y, the estimated coefficients, eps_X, eps_Z, the initial gains, h_max_ctrl, ...) stay in
:class:`.parameters.ControllerParams`, held here as ``common``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .extended_specs import ExtendedParams
from .output_specs import OUTPUT_CHOICES, OUTPUT_SPECS
from .parameters import ControllerParams, default_values
from .specs import Value, check_positive_diagonal, matrix_of, vector_of


@dataclass(frozen=True)
class OutputParams:
    """Parameters of "mrac-output" (Thm II.2) and "mrac-pp-output" (Thm III.2)."""

    common: ControllerParams
    kappa: float
    D_p: np.ndarray
    Q_LQR: np.ndarray
    R_LQR: np.ndarray
    Q_y: np.ndarray
    A_tilde_transient: np.ndarray
    Q_tilde_transient: np.ndarray
    Gamma_tilde: np.ndarray
    Gamma_tilde_g: np.ndarray
    M_tilde: np.ndarray
    output_sign: str = "printed"
    output_y: str = "physical"
    M_tilde_source: str = "lmi"
    integral_start: str = "zero"
    #: This project's extension of Sec V.B (:mod:`.extended_specs`); the defaults are the paper's design.
    extended: ExtendedParams = ExtendedParams()

    @property
    def pp(self) -> bool:
        """True for the prescribed-performance law (Thm III.2)."""
        return self.common.law == "mrac-pp-output"

    @classmethod
    def from_values(cls, values: Mapping[str, Value] | None = None) -> OutputParams:
        """Build from flat FMI names (missing names take the paper's defaults); unknown names raise ValueError."""
        values = dict(values or {})
        values.setdefault("law", "mrac-pp-output")
        common = ControllerParams.from_values(values)
        merged = default_values()
        merged.update(values)
        strings = {name: str(merged[name]) for name in OUTPUT_CHOICES}
        for name, allowed in OUTPUT_CHOICES.items():
            if strings[name] not in allowed:
                raise ValueError(f"{name} = {strings[name]!r}: must be one of {', '.join(map(repr, allowed))}")
        return cls(
            common=common,
            kappa=float(merged["kappa"]),
            D_p=matrix_of(merged, "D_p", 3, 3),
            Q_LQR=vector_of(merged, "Q_LQR", 9),
            R_LQR=vector_of(merged, "R_LQR", 3),
            Q_y=vector_of(merged, "Q_y", 9),
            A_tilde_transient=matrix_of(merged, "A_tilde_transient", 9, 9),
            Q_tilde_transient=vector_of(merged, "Q_tilde_transient", 9),
            Gamma_tilde=vector_of(merged, "Gamma_tilde", 10),
            Gamma_tilde_g=vector_of(merged, "Gamma_tilde_g", 9),
            M_tilde=matrix_of(merged, "M_tilde", 9, 9),
            extended=ExtendedParams.from_values(merged),
            **strings,
        )

    @classmethod
    def paper(cls, **overrides: Value) -> OutputParams:
        """Table 2 and the Appendix (Sec V.B), with flat-name overrides such as ``paper(law="mrac-output")``."""
        return cls.from_values(overrides)

    def validate(self) -> None:
        """Refuse non-finite or non-positive scalars and rates (ValueError naming the parameter)."""
        self.common.validate()
        if not (math.isfinite(self.kappa) and self.kappa > 0.0):
            raise ValueError(f"kappa = {self.kappa!r}: must be finite and > 0")
        for name in ("Q_LQR", "R_LQR", "Q_y", "Q_tilde_transient", "Gamma_tilde", "Gamma_tilde_g"):
            check_positive_diagonal(name, getattr(self, name))
        for name in ("D_p", "A_tilde_transient", "M_tilde"):
            A = getattr(self, name)
            if not np.all(np.isfinite(A)):
                i, j = np.argwhere(~np.isfinite(A))[0]
                raise ValueError(f"{name}[{i + 1},{j + 1}] = {float(A[i, j])!r}: must be finite")


__all__ = ["OUTPUT_SPECS", "OutputParams"]
