"""The paper's claims of Sec. V.A and V.B, each checked on the metrics of the runs of one comparison.

A verdict is given only where the runs show it. A fact a run shows is one whatever ended it (a bound left, a
flight below the ground, a classical run that failed to complete on its own). A claim about the rest of a run
(a bound kept over the whole run, one law's norm below the other's) is ``undecided`` when a run was cut short
by something other than its law's flight (``metrics["cut_short"]``: SIGINT, a refusal at initialization, a
results file that could not be written, a limit the command set, a law not run), and the evidence says why.
A run its law's own flight ended (a runaway limit of the scenario, a non-finite value, the ground, a refused
step) is judged on the flight it made.
"""

from __future__ import annotations

from dataclasses import dataclass

from .metrics import TOUCHDOWN_TOLERANCE

#: Sec V.A claims, each checked on the two state-tracking runs.
STATE_TRACKING_CLAIMS = (
    "MRAC-PP keeps e^T M e below its bound over the whole run",
    "MRAC-PP has a smaller L2 norm of the tracking error than classical MRAC",
    "MRAC-PP has a smaller L-infinity norm of the tracking error than classical MRAC",
    "classical MRAC violates the bound",
    "classical MRAC's altitude goes below z = 0 and MRAC-PP's does not",
)

#: Sec V.B claims, each checked on the two output-tracking runs.
OUTPUT_TRACKING_CLAIMS = (
    "MRAC-PP (Thm III.2) keeps e~^T M~ e~ below kappa^2 = 35 over the whole 95 s of (67)",
    "no simulation with the classical law (Thm II.2) could be completed on (67)",
    "the thrust does not exceed 40 N (Fig. 15)",
)

#: What a claim that the runs cannot decide says.
VERDICTS = {True: "holds", False: "does NOT hold", None: "undecided"}


@dataclass
class Claim:
    """One claim of the paper and what the runs show (``holds`` None: undecided, the evidence says why)."""

    text: str
    holds: bool | None
    evidence: str

    def line(self) -> str:
        return f"- {self.text}: **{VERDICTS[self.holds]}** ({self.evidence})"

    def as_dict(self) -> dict[str, object]:
        """The claim as plain JSON values (comparison.json)."""
        return {"claim": self.text, "holds": self.holds, "verdict": VERDICTS[self.holds], "evidence": self.evidence}


def _fmt(x: object) -> str:
    return "n/a" if x is None else (f"{x:.4g}" if isinstance(x, float) else str(x))


def span(m: dict) -> str:
    """How a run ended, in a few words: ``completed``, ``stopped at t = ... s`` or ``not run``."""
    if m.get("final_time") is None and not m.get("completed"):
        return "not run"
    return "completed" if m.get("completed") else f"stopped at t = {_fmt(m.get('final_time'))} s"


#: How a claim names the end of a run cut short, by its stop kind.
_CUT = {
    "interrupted": "was interrupted by SIGINT",
    "write-failed": "could not write its results",
    "limit": "hit a limit of the command",
}


def _why(m: dict) -> str:
    """``was interrupted by SIGINT at t = 5.45 s``, ``was refused``, ``was not run``: a run cut short, briefly."""
    if m.get("refused") is not None:
        return "was refused"
    if m.get("final_time") is None:
        return "was not run"
    kind = (m.get("stop") or {}).get("kind")
    return f"{_CUT.get(kind, 'was cut short')} at t = {_fmt(m.get('final_time'))} s"


def _cut(**runs: dict) -> str:
    """``"undecided, MRAC-PP was interrupted by SIGINT at t = 5.45 s: "``; ``""`` if no run was cut short."""
    cut = [f"{name} {_why(m)}" for name, m in runs.items() if m.get("cut_short")]
    return f"undecided, {'; '.join(cut)}: " if cut else ""


def state_tracking_claims(mrac: dict, pp: dict) -> list[Claim]:
    """Check the claims of Sec V.A on the metrics of a classical and a PP run."""
    claims = []
    ratio = f"max e^T M e / bound = {_fmt(pp.get('bound_ratio_max'))}"
    if pp.get("bound_violated") is True:
        held: bool | None = False
    elif pp.get("cut_short"):
        held = None
    else:
        held = pp.get("bound_violated") is False and bool(pp.get("completed"))
    cut = _cut(**{"MRAC-PP": pp}) if held is None else ""
    claims.append(Claim(STATE_TRACKING_CLAIMS[0], held, f"{cut}MRAC-PP {span(pp)}, {ratio}"))
    both = bool(mrac.get("completed")) and bool(pp.get("completed"))
    cut = _cut(classical=mrac, **{"MRAC-PP": pp})
    for key, text in (("L2_error", STATE_TRACKING_CLAIMS[1]), ("Linf_error", STATE_TRACKING_CLAIMS[2])):
        a, b = mrac.get(key), pp.get(key)
        holds = None if (a is None or b is None or not both or cut) else b < a
        extra = "" if both or cut else "; not comparable: a run did not complete"
        if key == "L2_error" and pp.get("L2_rms_error") is not None and mrac.get("L2_rms_error") is not None:
            extra = f", RMS {_fmt(pp['L2_rms_error'])} vs {_fmt(mrac['L2_rms_error'])}" + extra
        claims.append(Claim(text, holds, f"{cut}PP {_fmt(b)} vs classical {_fmt(a)}{extra}"))
    violated = mrac.get("bound_violated")
    if violated is True:
        holds = True
    elif violated is None or mrac.get("cut_short"):
        holds = None
    else:
        holds = bool(violated)
    cut = _cut(classical=mrac) if violated is not True else ""
    claims.append(
        Claim(
            STATE_TRACKING_CLAIMS[3],
            holds,
            f"{cut}classical {span(mrac)}, max ratio {_fmt(mrac.get('bound_ratio_max'))}, "
            f"first violation at {_fmt(mrac.get('first_violation_time'))} s",
        )
    )
    claims.append(_below_ground_claim(mrac, pp))
    return claims


def _below_ground_claim(mrac: dict, pp: dict) -> Claim:
    """Classical MRAC flies into the ground and MRAC-PP does not (in flight, beyond the touchdown tolerance).

    Decided from the runs that exist: a run that stopped is judged on the flight it made (a classical run
    that diverges in the air before any descent did not go below ground); a flight below the ground is one
    however the run ended; a run cut short cannot show that it never goes below.
    """
    below_m, below_p = mrac.get("below_ground_in_flight"), pp.get("below_ground_in_flight")
    cut = ""
    if below_p is True:
        holds: bool | None = False
    elif below_m is None or below_p is None:
        holds, cut = None, _cut(classical=mrac, PP=pp)
    elif pp.get("cut_short"):
        holds, cut = None, _cut(PP=pp)
    elif below_m:
        holds = True
    elif mrac.get("cut_short"):
        holds, cut = None, _cut(classical=mrac)
    else:
        holds = False
    tolerance = f"below -{TOUCHDOWN_TOLERANCE:g} m after take-off counts, a touchdown overshoot does not"

    def flight(m: dict, name: str) -> str:
        if span(m) == "not run":
            return f"{name} not run"
        depth = m.get("depth_below_ground")
        deepest = "never below z = 0" if not depth else f"at most {depth * 1000:.3g} mm below z = 0"
        return f"{name} {span(m)}, lowest altitude after take-off {_fmt(m.get('min_altitude'))} m ({deepest})"

    evidence = f"{cut}{flight(mrac, 'classical')}; {flight(pp, 'PP')}; {tolerance}"
    return Claim(STATE_TRACKING_CLAIMS[4], holds, evidence)


def output_tracking_claims(mrac: dict, pp: dict) -> list[Claim]:
    """Check the claims of Sec V.B on the metrics of a classical and a PP output-tracking run."""
    held_until = pp.get("first_violation_time") or pp.get("final_time")
    if pp.get("bound_violated") is True:
        pp_held: bool | None = False
    elif pp.get("cut_short"):
        pp_held = None
    else:
        pp_held = bool(pp.get("completed")) and pp.get("bound_violated") is False
    cut = _cut(**{"MRAC-PP": pp}) if pp_held is None else ""
    claims = [
        Claim(
            OUTPUT_TRACKING_CLAIMS[0],
            pp_held,
            f"{cut}MRAC-PP {span(pp)}; bound held until t = {_fmt(held_until)} s; {pp.get('stop_reason')}",
        )
    ]
    if mrac.get("completed"):
        failed: bool | None = False
    elif mrac.get("cut_short"):
        failed = None
    else:
        failed = True
    cut = _cut(classical=mrac) if failed is None else ""
    claims.append(Claim(OUTPUT_TRACKING_CLAIMS[1], failed, f"{cut}classical {span(mrac)}: {mrac.get('stop_reason')}"))
    peak = pp.get("peak_thrust")
    cut = _cut(**{"MRAC-PP": pp})
    claims.append(
        Claim(
            OUTPUT_TRACKING_CLAIMS[2],
            None if peak is None or not pp.get("completed") or cut else peak <= 40.0,
            f"{cut}peak T_upper + T_lower of MRAC-PP {_fmt(peak)} N"
            + ("" if pp.get("completed") else " (run incomplete)"),
        )
    )
    return claims
