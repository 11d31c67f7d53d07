"""Scenario, preset, deviation and diagnostic: how a paper scenario becomes parameter values.

A scenario's ``literal`` preset is the paper read literally (every reading of docs/design.md section 5 at its
literal value). Its ``reproduction`` preset applies a list of named :class:`Deviation`; each one says what it
changes, why, and holds the parameter values of both readings, so that any one of them can be reverted alone
(``--without NAME``) to show what it is needed for. A scenario may also have an ``extended`` preset: this
project's extension of the paper (not a reproduction), its own list of deviations, ablated the same way.
A :class:`Diagnostic` is not a vehicle: it swaps the system (e.g. forces applied straight to the plant) to
isolate one part of the architecture.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..core.errors import TailsitterError

Value = float | str | int | bool
PRESETS = ("literal", "reproduction", "extended", "payload")
#: The presets that are this project's extensions of the paper (a scenario has at most one, by its name).
EXTENSION_PRESETS = ("extended", "payload")
#: What the figures of an ``extended`` run say in their titles.
EXTENDED_TITLE_NOTE = "preset extended (this project's extension, not a reproduction)"


def title_note(preset: str | None) -> str:
    """The note figure titles carry for a preset: only the extension presets are marked."""
    if preset in EXTENSION_PRESETS:
        return f"preset {preset} (this project's extension, not a reproduction)"
    return ""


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
    #: Deviations of the ``extended`` preset (this project's extension of the paper, not a reproduction).
    extensions: tuple[Deviation, ...] = field(default=())
    #: What the extension preset is, for every output that shows it.
    extension_note: str = ""
    #: The name of the scenario's extension preset (one of :data:`EXTENSION_PRESETS`).
    extension_name: str = "extended"

    def _pool(self, preset: str) -> tuple[Deviation, ...]:
        if preset in EXTENSION_PRESETS:
            if not self.extensions or preset != self.extension_name:
                own = f", {self.extension_name}" if self.extensions else ""
                raise TailsitterError(
                    f"scenario {self.name} has no {preset} preset (its presets: literal, reproduction{own})"
                )
            return self.extensions
        return self.deviations

    #: The step ``compare`` uses by default, chosen from the step-convergence table (docs/step-convergence.md,
    #: scripts/step_convergence.py: which metrics agree there with a 10x smaller step within 1 %). None: ``step``.
    compare_step: float | None = None

    @property
    def converged_step(self) -> float:
        """The step of the converged comparison with the paper (``compare_step``, else ``step``)."""
        return self.step if self.compare_step is None else self.compare_step

    def step_note(self, h: float) -> str:
        """What a run at step ``h`` is, for reports and figure titles: "" at or below the converged step.

        Above it, the zero-order-hold loop at rate 1/h is a sampled-data autopilot whose metrics are those of that
        digital loop, not of the paper's continuous-time system (docs/step-convergence.md).
        """
        if h <= self.converged_step * (1.0 + 1e-9):
            return ""
        return f"a {1.0 / h:.4g} Hz sampled-data autopilot, not the {self.converged_step * 1000:g} ms compare step"

    def diagnostic(self, name: str) -> Diagnostic:
        """A diagnostic by name; a one-line error listing the scenario's."""
        return self._named(self.diagnostics, name, "diagnostic")

    def deviation(self, name: str, preset: str = "reproduction") -> Deviation:
        """A deviation of a preset's list by name; a one-line error listing that list."""
        return self._named(self._pool(preset), name, "deviation")

    def _named(self, items: tuple, name: str, what: str):  # noqa: ANN202 - a Deviation or a Diagnostic
        for item in items:
            if item.name == name:
                return item
        known = ", ".join(i.name for i in items) or "none"
        raise TailsitterError(f"scenario {self.name} has no {what} {name!r} (its {what}s: {known})")

    def active_deviations(self, preset: str, without: tuple[str, ...] = ()) -> tuple[Deviation, ...]:
        """The deviations a preset applies (all of its list for ``reproduction`` or an extension, minus ``without``)."""
        if preset not in PRESETS:
            raise TailsitterError(f"preset {preset!r} is not one of {', '.join(PRESETS)}")
        for name in without:
            self.deviation(name, "reproduction" if preset == "literal" else preset)
        if preset == "literal":
            return ()
        return tuple(d for d in self._pool(preset) if d.name not in without)

    def parameters(self, preset: str, law: str, without: tuple[str, ...] = ()) -> dict[str, Value]:
        """``component.variable`` values for a preset and law."""
        if law not in self.laws:
            raise TailsitterError(f"law {law!r} is not one of {', '.join(self.laws)} for scenario {self.name}")
        active = self.active_deviations(preset, without)
        values: dict[str, Value] = dict(self.base)
        values["controller.law"] = law
        for d in self.deviations + self.extensions:
            values.update(d.literal)
        for d in active:
            values.update(d.value)
        return values
