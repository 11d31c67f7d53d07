"""The published designs' solved matrices, shipped as data: the same bits on every machine.

Two kinds of solve put numbers into the output-tracking laws that depend on the machine, not on the maths:

- M~ of (33) (:mod:`.lmi`): the optimum t* is unique, the optimal M~ is not (a face of solutions), so a solve
  returns whichever point of the face the solver's path reaches: another Clarabel build, another answer;
- the Riccati (11), Lyapunov (17), (37) and least-squares (36) solves, and the products built from them:
  LAPACK and BLAS round differently with another kernel (another CPU), by ulps, and the V.B reproduction
  loop, which is unstable (docs/output-tracking.md), grows ulps of A~_ref into a third of x_ref's range.

``published_designs.json`` beside this file holds, per published design, every such matrix (P_LQR, K_LQR,
A~_ref, C~_ref, P_y, A~_transient, P~_transient, K~_e, M~) and M~'s dual certificate (Z1, Z3), as JSON
numbers that read back to the same doubles, with what made them; ``scripts/published_designs.py``
regenerates it. :func:`canonicalizer` replaces a freshly computed matrix by the shipped one when the two
agree to :data:`MATCH_RTOL` (the same result up to round-off); a matrix that differs more (a design a user
changed) is kept as computed. The shipped M~ is taken only with its A~_ref and is verified against it
(:func:`.lmi.verify`: (33) strict, M~ >= I, the certificate's bound); a failed check raises ValueError naming
it. So the controller needs no cvxpy for the published designs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .design import lmi_max_eig
from .lmi import LMISolution, dual_bound, verify

#: The shipped file and the version of its layout.
DATA = Path(__file__).with_name("published_designs.json")
FORMAT = 2
#: A computed matrix is the shipped one up to round-off when max |computed - shipped| <= MATCH_RTOL max |shipped|.
MATCH_RTOL = 1e-9
#: The solved matrices an entry ships, in the order the design computes them.
SOLVED = ("P_LQR", "K_LQR", "A_ref", "C_ref", "P_y", "A_transient", "P_transient", "K_e", "M")


def close(computed: np.ndarray, shipped: np.ndarray) -> bool:
    """True if ``computed`` is ``shipped`` up to round-off (:data:`MATCH_RTOL` of its largest entry)."""
    a, b = np.asarray(computed, float), np.asarray(shipped, float)
    if a.shape != b.shape:
        return False
    return float(np.max(np.abs(a - b))) <= MATCH_RTOL * max(float(np.max(np.abs(b))), 1e-300)


@dataclass(frozen=True)
class ShippedDesign:
    """One entry of ``published_designs.json``: a design's name, its A~_ref, M~, the certificate and what made them."""

    name: str
    matrices: dict[str, np.ndarray]
    Z1: np.ndarray
    Z3: np.ndarray
    made_with: dict[str, str]

    @property
    def A_ref(self) -> np.ndarray:
        return self.matrices["A_ref"]

    @property
    def M(self) -> np.ndarray:
        return self.matrices["M"]

    def matches(self, A_ref: np.ndarray) -> bool:
        """True if ``A_ref`` is this entry's A~_ref up to round-off."""
        return close(A_ref, self.A_ref)


def _matrix(entry: dict, key: str) -> np.ndarray:
    value = np.array(entry[key], dtype=float)
    if value.ndim != 2 or not np.all(np.isfinite(value)):
        raise ValueError(f"{DATA.name}: {entry.get('name')!r}.{key} is not a finite matrix")
    return value


def parse(text: str) -> tuple[ShippedDesign, ...]:
    """The entries of a ``published_designs.json`` text; ValueError for another layout."""
    doc = json.loads(text)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or not isinstance(doc.get("designs"), list):
        raise ValueError(f"{DATA.name}: not a format-{FORMAT} file of shipped M~ designs")
    out = []
    for entry in doc["designs"]:
        out.append(
            ShippedDesign(
                str(entry["name"]),
                {k: _matrix(entry, k) for k in SOLVED},
                _matrix(entry, "Z1"),
                _matrix(entry, "Z3"),
                {str(k): str(v) for k, v in dict(entry.get("made_with", {})).items()},
            )
        )
    return tuple(out)


def _read() -> tuple[tuple[ShippedDesign, ...], str]:
    try:
        return parse(DATA.read_text()), ""
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return (), f"{DATA.name} unreadable ({exc}): the published designs are solved at initialization"


#: The shipped designs, read when this module is imported: an FMU's modules outlive the folder they were
#: extracted to (a host may delete it after the first instance and import nothing again for the next one).
#: LOAD_PROBLEM says why there are none ("" when the file was read).
SHIPPED, LOAD_PROBLEM = _read()


def load() -> tuple[ShippedDesign, ...]:
    """The shipped designs."""
    return SHIPPED


def find(A_ref: np.ndarray, designs: tuple[ShippedDesign, ...] | None = None) -> ShippedDesign | None:
    """The shipped design whose A~_ref matches, or None."""
    for d in load() if designs is None else designs:
        if d.matches(A_ref):
            return d
    return None


def shipped_solution(A_ref: np.ndarray, designs: tuple[ShippedDesign, ...] | None = None) -> LMISolution | None:
    """The shipped M~ for ``A_ref``, verified against it; None if no design matches.

    Raises ValueError("M_tilde (shipped for <name>): <what failed>") when the entry matches but fails a check.
    """
    d = find(A_ref, designs)
    if d is None:
        return None
    A = np.asarray(A_ref, float)
    problem = verify(d.M, A, d.Z1, d.Z3)
    if problem:
        raise ValueError(f"M_tilde (shipped for {d.name}, {DATA.name}): {problem}")
    eig = np.linalg.eigvalsh(d.M)
    bound = dual_bound(A, d.Z1, d.Z3)
    return LMISolution(
        d.M,
        float(eig[-1] / eig[0]),
        float(eig[0]),
        lmi_max_eig(A, d.M),
        f"shipped:{d.name}",
        "verified",
        d.Z1,
        d.Z3,
        bound,
    )


def canonicalizer(P_LQR: np.ndarray, designs: tuple[ShippedDesign, ...] | None = None):  # noqa: ANN201
    """For a design whose Riccati solution is ``P_LQR``: (entry or None, canon), where ``canon(name, value)``
    returns the entry's matrix ``name`` if ``value`` is it up to round-off, else ``value``."""
    entry = next((d for d in (load() if designs is None else designs) if close(P_LQR, d.matrices["P_LQR"])), None)

    def canon(name: str, value: np.ndarray) -> np.ndarray:
        if entry is not None and close(value, entry.matrices[name]):
            return entry.matrices[name]
        return value

    return entry, canon


def entry(name: str, design: object, solution: LMISolution, made_with: dict[str, str]) -> dict[str, object]:
    """The JSON entry of a solved design (floats as Python's repr, which reads back to the same double)."""
    assert solution.Z1 is not None and solution.Z3 is not None
    M = np.asarray(solution.M, float)
    matrices = {k: np.asarray(getattr(design, k), float) for k in SOLVED if k != "M"}
    matrices.update(M=0.5 * (M + M.T), Z1=solution.Z1, Z3=solution.Z3)
    for key, m in matrices.items():
        assert np.all(np.isfinite(m)), key

    def rows(a: np.ndarray) -> list[list[float]]:
        return [[float(v) for v in row] for row in np.asarray(a, float)]

    return {
        "name": name,
        "condition": solution.condition,
        "lower_bound": solution.lower_bound,
        "made_with": made_with,
        **{k: rows(v) for k, v in matrices.items()},
    }


def dumps(entries: list[dict[str, object]]) -> str:
    """The text of ``published_designs.json``."""
    return json.dumps({"format": FORMAT, "designs": entries}, indent=1) + "\n"
