"""M~ of the published designs, shipped as data: the same bits on every machine, whatever SDP solver is there.

The optimal M~ of :mod:`.lmi` is not unique (a face of solutions share t*), so a solve returns whichever point
of that face the solver's path reaches: another Clarabel build, another BLAS, another answer, and another
V.B trajectory. ``m_tilde.json`` beside this file holds, per published design, the A~_ref it was solved for,
M~ and the dual certificate (Z1, Z3), as JSON numbers that read back to the same doubles, and what made them;
``scripts/m_tilde.py`` regenerates it.

At initialization :func:`shipped_solution` takes the entry whose A~_ref equals the design's to
:data:`MATCH_RTOL` and verifies it against the design's own A~_ref (:func:`.lmi.verify`: (33) strict, M~ >= I,
the certificate's bound); a failed check raises ValueError naming it. A design that matches no entry (one a
user changed) is solved as before. The controller then needs no cvxpy for the published designs.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .design import lmi_max_eig
from .lmi import LMISolution, dual_bound, verify

#: The shipped file and the version of its layout.
DATA = Path(__file__).with_name("m_tilde.json")
FORMAT = 1
#: A design matches an entry when max |A~_ref - A~_entry| <= MATCH_RTOL max |A~_entry| (a Riccati solution
#: differs by round-off between LAPACK builds; the shipped M~ is re-verified against the design's A~_ref).
MATCH_RTOL = 1e-9


@dataclass(frozen=True)
class ShippedDesign:
    """One entry of ``m_tilde.json``: a design's name, its A~_ref, M~, the certificate and what made them."""

    name: str
    A_ref: np.ndarray
    M: np.ndarray
    Z1: np.ndarray
    Z3: np.ndarray
    made_with: dict[str, str]

    def matches(self, A_ref: np.ndarray) -> bool:
        """True if ``A_ref`` is this entry's A~_ref to :data:`MATCH_RTOL`."""
        A = np.asarray(A_ref, float)
        if A.shape != self.A_ref.shape:
            return False
        return float(np.max(np.abs(A - self.A_ref))) <= MATCH_RTOL * float(np.max(np.abs(self.A_ref)))


def _matrix(entry: dict, key: str, n: int) -> np.ndarray:
    value = np.array(entry[key], dtype=float)
    if value.shape != (n, n) or not np.all(np.isfinite(value)):
        raise ValueError(f"{DATA.name}: {entry.get('name')!r}.{key} is not a finite {n}x{n} matrix")
    return value


def parse(text: str) -> tuple[ShippedDesign, ...]:
    """The entries of a ``m_tilde.json`` text; ValueError for another layout."""
    doc = json.loads(text)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or not isinstance(doc.get("designs"), list):
        raise ValueError(f"{DATA.name}: not a format-{FORMAT} file of shipped M~ designs")
    out = []
    for entry in doc["designs"]:
        n = len(entry["A_ref"])
        out.append(
            ShippedDesign(
                str(entry["name"]),
                *(_matrix(entry, k, n) for k in ("A_ref", "M", "Z1", "Z3")),
                {str(k): str(v) for k, v in dict(entry.get("made_with", {})).items()},
            )
        )
    return tuple(out)


@functools.lru_cache(maxsize=1)
def load(path: Path = DATA) -> tuple[ShippedDesign, ...]:
    """The shipped designs (none if the file is absent)."""
    return parse(path.read_text()) if path.exists() else ()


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


def entry(name: str, A_ref: np.ndarray, solution: LMISolution, made_with: dict[str, str]) -> dict[str, object]:
    """The JSON entry of a solved design (floats as Python's repr, which reads back to the same double)."""
    assert solution.Z1 is not None and solution.Z3 is not None
    for m in (A_ref, solution.M, solution.Z1, solution.Z3):
        assert all(math.isfinite(v) for v in np.ravel(m))

    def rows(a: np.ndarray) -> list[list[float]]:
        return [[float(v) for v in row] for row in np.asarray(a, float)]

    M = np.asarray(solution.M, float)
    return {
        "name": name,
        "condition": solution.condition,
        "lower_bound": solution.lower_bound,
        "made_with": made_with,
        "A_ref": rows(A_ref),
        "M": rows(0.5 * (M + M.T)),
        "Z1": rows(solution.Z1),
        "Z3": rows(solution.Z3),
    }


def dumps(entries: list[dict[str, object]]) -> str:
    """The text of ``m_tilde.json``."""
    return json.dumps({"format": FORMAT, "designs": entries}, indent=1) + "\n"
