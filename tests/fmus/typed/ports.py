"""Ports of the ``Typed`` test FMU: an input and an output of every FMI 2.0 type, and failure switches."""

from __future__ import annotations

from ..common.ports import INPUT, OUTPUT, PARAMETER, Port

#: Item names of the ``Mode`` enumeration (values 1, 2, 3): the build rewrites ``mode*`` as Enumerations.
MODES = ("slow", "medium", "fast")
ENUMERATIONS = ("mode", "mode_in", "mode_out")

PORTS: tuple[Port, ...] = (
    Port("u", INPUT, "1", "Real input", 0.0),
    Port("n_in", INPUT, "", "Integer input", 0, "Integer"),
    Port("b_in", INPUT, "", "Boolean input", False, "Boolean"),
    Port("s_in", INPUT, "", "String input", "a", "String"),
    Port("mode_in", INPUT, "", "Enumeration input (Mode)", 1, "Integer"),
    Port("y", OUTPUT, "1", "y = k u + t (Real)", depends_on=("u",)),
    Port("clock", OUTPUT, "s", "the model's clock (Real)", depends_on=()),
    Port("count", OUTPUT, "", "steps taken (Integer)", 0, "Integer", depends_on=()),
    Port("n_out", OUTPUT, "", "2 n_in (Integer)", 0, "Integer", depends_on=("n_in",)),
    Port("even", OUTPUT, "", "count is even (Boolean)", False, "Boolean", depends_on=()),
    Port("b_out", OUTPUT, "", "not b_in (Boolean)", False, "Boolean", depends_on=("b_in",)),
    Port("label", OUTPUT, "", "s_in:count (String)", "", "String", depends_on=("s_in",)),
    Port("mode_out", OUTPUT, "", "mode_in if set, else mode (Enumeration Mode)", 1, "Integer", depends_on=("mode_in",)),
    Port("k", PARAMETER, "1", "gain of y", 1.0, depends_on=()),
    Port("mode", PARAMETER, "", "Enumeration parameter (Mode)", 1, "Integer", depends_on=(), low=1, high=3),
    Port(
        "fail",
        PARAMETER,
        "",
        "which call fails from fail_at on: none, doStep, getReal, setReal or nan (a free String: the tests set it "
        "as one)",
        "none",
        "String",
        depends_on=(),
    ),
    Port("fail_at", PARAMETER, "s", "time from which the failure happens", 1e9, depends_on=()),
)
