"""Parameters of this project's extension of Sec V.B (not in the paper): the design model of Thm III.2.

The paper designs the output-tracking laws on (12) built from the decoupled double integrators (57), (61);
through the command pitch (58) and the thrust realization (62)-(64) the x channel is not a force but a
pitch, and that loop is unstable at hover (docs/output-tracking.md). These parameters select a design
model that contains the thrust-direction coupling (:mod:`.extended_design`) and the readings that go
with it. Every default is the paper's architecture, so every existing number stays identical.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from .specs import Spec, Value, choice_specs

_CHOICE_TEXT = {
    "design_model": "model (1), (2) of the output-tracking design (11)-(13)",
    "A_tilde_transient_source": "where A~_transient of (36), (37), (41) comes from",
    "pitch_dead_zone": "dead zone of the command pitch (58)",
}

#: Each choice of the extension, its items (first = default = the paper's reading) and one sentence per item.
_ITEMS: dict[str, dict[str, str]] = {
    "design_model": {
        "paper": "The decoupled double integrators of Sec IV.E, D_p a parameter.",
        "thrust-coupled": "Extension, not in the paper: the hover linearization of (42)-(47) through (58) and "
        "(62)-(64), xddot = -g (theta - pi/2), D_p from (58).",
    },
    "A_tilde_transient_source": {
        "parameter": "A_tilde_transient[i,j] (the Appendix).",
        "shifted-lqr": "Extension: A~ - B~ K_s with K_s the LQR gain of (A~ + s I, B~, Q_LQR, R_LQR), s = "
        "transient_shift |Re lambda_min(A~_ref)|, so that (36) holds exactly and Re lambda_max(A~_transient) < -s "
        "<= Re lambda_min(A~_ref).",
    },
    "pitch_dead_zone": {
        "printed": "|F_Z - m g| <= eps_Z, around the hover thrust, as (58) prints it.",
        "zero-thrust": "Extension: |F_Z| <= eps_Z, around zero thrust, as the text after (58) motivates it.",
    },
}

#: Choices of the extension and their allowed values (first = default = the paper's reading).
EXTENDED_CHOICES: dict[str, tuple[str, ...]] = {name: tuple(items) for name, items in _ITEMS.items()}


def _specs() -> tuple[Spec, ...]:
    s = [
        Spec(
            "transient_shift",
            1.1,
            "1",
            "s / |Re lambda_min(A~_ref)| of A_tilde_transient_source = 'shifted-lqr' (extension; > 1 for Thm "
            "III.2's rate condition)",
        )
    ]
    s += choice_specs(_CHOICE_TEXT, _ITEMS)
    return tuple(s)


#: Every parameter of the extension, in declaration order.
EXTENDED_SPECS: tuple[Spec, ...] = _specs()


@dataclass(frozen=True)
class ExtendedParams:
    """The design-model choices of the extension (defaults: the paper's architecture)."""

    design_model: str = "paper"
    A_tilde_transient_source: str = "parameter"
    pitch_dead_zone: str = "printed"
    transient_shift: float = 1.1

    @classmethod
    def from_values(cls, values: Mapping[str, Value]) -> ExtendedParams:
        """Read from flat FMI names (missing ones take their defaults); refuse a value outside its range."""
        strings = {name: str(values.get(name, allowed[0])) for name, allowed in EXTENDED_CHOICES.items()}
        for name, allowed in EXTENDED_CHOICES.items():
            if strings[name] not in allowed:
                raise ValueError(f"{name} = {strings[name]!r}: must be one of {', '.join(map(repr, allowed))}")
        shift = float(values.get("transient_shift", 1.1))
        if not (math.isfinite(shift) and shift > 1.0):
            raise ValueError(f"transient_shift = {shift!r}: must be finite and > 1 (Thm III.2's rate condition)")
        return cls(transient_shift=shift, **strings)


__all__ = ["EXTENDED_CHOICES", "EXTENDED_SPECS", "ExtendedParams"]
