"""Scenario, preset, deviation and diagnostic: how a paper scenario becomes parameter values.

A scenario's ``literal`` preset is the paper read literally (every reading of DESIGN.md section 5 at its
literal value). Its ``reproduction`` preset applies a list of named :class:`Deviation`; each one says what it
changes, why, and holds the parameter values of both readings, so that any one of them can be reverted alone
(``--without NAME``) to show what it is needed for. A :class:`Diagnostic` is not a vehicle: it swaps the
system (e.g. forces applied straight to the plant) to isolate one part of the architecture.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..core.errors import TailsitterError

Value = float | str | int | bool
PRESETS = ("literal", "reproduction")


@dataclass(frozen=True)
class Deviation:
    """One documented departure from the literal text, as parameter values.

    Attributes:
        name: Option name (``--without NAME`` reverts it).
        summary: What changes, in one line.
        justification: Why: the paper's own text or physics, and what the ablation showed.
        literal: Parameter values (``component.variable``) of the literal reading.
        value: Parameter values of this deviation.
    """

    name: str
    summary: str
    justification: str
    literal: dict[str, Value]
    value: dict[str, Value]


@dataclass(frozen=True)
class Diagnostic:
    """A run that is not the paper's vehicle, to isolate one part of it (labelled as such in every output).

    Attributes:
        name: Option name (``--diagnostic NAME``).
        summary: What it changes, in one line.
        justification: What it shows.
        system: Built-in system it runs (see :mod:`cosim.loop.systems`).
        value: Parameter values it sets on top of the preset.
    """

    name: str
    summary: str
    justification: str
    system: str
    value: dict[str, Value]


@dataclass(frozen=True)
class Scenario:
    """A paper scenario: its section, horizon, default step, laws and presets."""

    name: str
    section: str
    stop_time: float
    step: float
    laws: tuple[str, ...]
    base: dict[str, Value]
    deviations: tuple[Deviation, ...] = field(default=())
    figures: str = "state-tracking"
    #: Labelled diagnostics (not vehicles): a preset plus a different system, e.g. ideal actuation.
    diagnostics: tuple[Diagnostic, ...] = field(default=())
    #: Default runaway limits |column| <= limit (the master stops there); ``--max-abs`` adds or overrides.
    limits: dict[str, float] = field(default_factory=dict)

    def diagnostic(self, name: str) -> Diagnostic:
        """A diagnostic by name; a one-line error listing the scenario's."""
        return self._named(self.diagnostics, name, "diagnostic")

    def deviation(self, name: str) -> Deviation:
        """A deviation by name; a one-line error listing the scenario's."""
        return self._named(self.deviations, name, "deviation")

    def _named(self, items: tuple, name: str, what: str):  # noqa: ANN202 - a Deviation or a Diagnostic
        for item in items:
            if item.name == name:
                return item
        known = ", ".join(i.name for i in items) or "none"
        raise TailsitterError(f"scenario {self.name} has no {what} {name!r} (its {what}s: {known})")

    def active_deviations(self, preset: str, without: tuple[str, ...] = ()) -> tuple[Deviation, ...]:
        """The deviations a preset applies (all of them for ``reproduction``, minus ``without``)."""
        if preset not in PRESETS:
            raise TailsitterError(f"preset {preset!r} is not one of {', '.join(PRESETS)}")
        for name in without:
            self.deviation(name)
        if preset == "literal":
            return ()
        return tuple(d for d in self.deviations if d.name not in without)

    def parameters(self, preset: str, law: str, without: tuple[str, ...] = ()) -> dict[str, Value]:
        """``component.variable`` values for a preset and law."""
        if law not in self.laws:
            raise TailsitterError(f"law {law!r} is not one of {', '.join(self.laws)} for scenario {self.name}")
        active = self.active_deviations(preset, without)
        values: dict[str, Value] = dict(self.base)
        values["controller.law"] = law
        for d in self.deviations:
            values.update(d.value if d in active else d.literal)
        return values
