"""M~ of the constraint set (32): a solution of the LMI (33) A~_ref^T M~ + M~ A~_ref <= 0, with a certificate.

The paper says only that M~ "is computed by using an LMI solver". (33) is homogeneous (any positive multiple
of a solution is one), so a normalization and an objective must be chosen. This module solves

    minimize t  subject to  I <= M~ <= t I,  A~_ref^T M~ + M~ A~_ref <= -margin I,

the M~ of smallest condition number. Why: M~ >= I makes e~^T M~ e~ < kappa^2 bound every component of e~ by
kappa; among those, the set {e~^T M~ e~ < kappa^2} contains the ball of radius kappa / sqrt(t), so the
smallest t gives the largest constraint set that still bounds every error direction: no direction is left
loose, none is squeezed more than (33) forces. ``margin`` > 0 makes the inequality strict by a small amount so
that the verified result satisfies (33) despite the solver's tolerance.

Optimality is certified by duality, not by a solver's status. For Z1, Z3 >= 0 with
Z2 = Z1 - (A Z3 + Z3 A^T) >= 0, weak duality gives

    t* >= (tr Z1 + margin tr Z3) / tr Z2                                              (:func:`dual_bound`)

for every feasible (M~, t), so a feasible M~ whose condition number is within ``gap`` of that bound is optimal
to ``gap``. The optimal t* is unique, the optimal M~ is not (a face of solutions): two solvers, or two builds
of one, return different M~ of the same t*. The published designs therefore ship their M~ (:mod:`.published`).

cvxpy with Clarabel (both from PyPI) is imported when a solve is asked for; without them :func:`solve_lmi`
raises ImportError with what to install, never a silent fallback.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .design import lmi_max_eig

#: Largest relative gap (t - lower bound) / lower bound accepted as optimal: Clarabel's duals are feasible to
#: about 1e-7 of their trace, which the repair of :func:`repair_dual` turns into a gap of about 1e-6 at t = 390.
OPTIMALITY_GAP = 1e-5
#: The strictness of (33) asked of the solver.
MARGIN = 1e-6


@dataclass(frozen=True)
class LMISolution:
    """M~, its eigenvalue range, the largest eigenvalue of A~_ref^T M~ + M~ A~_ref (<= 0 if (33) holds), and
    the dual certificate (Z1, Z3, the lower bound on t* they prove); ``solver`` says where M~ came from."""

    M: np.ndarray
    condition: float
    min_eig: float
    lmi_max: float
    solver: str
    status: str
    Z1: np.ndarray | None = None
    Z3: np.ndarray | None = None
    lower_bound: float = float("nan")

    @property
    def gap(self) -> float:
        """(condition - lower bound) / lower bound: how far M~ can be from the smallest condition number."""
        return (self.condition - self.lower_bound) / self.lower_bound


def dual_bound(A: np.ndarray, Z1: np.ndarray, Z3: np.ndarray, margin: float = MARGIN) -> float:
    """Lower bound on t* proved by the dual point (Z1, Z3) (module text), or -inf if it is not dual feasible.

    Feasibility is read from the eigenvalues: Z1, Z3 and Z2 = Z1 - (A Z3 + Z3 A^T) positive semidefinite.
    """
    A = np.asarray(A, float)
    Z1, Z3 = 0.5 * (Z1 + Z1.T), 0.5 * (Z3 + Z3.T)
    Z2 = Z1 - (A @ Z3 + Z3 @ A.T)
    Z2 = 0.5 * (Z2 + Z2.T)
    if min(float(np.linalg.eigvalsh(Z)[0]) for Z in (Z1, Z2, Z3)) < 0.0:
        return float("-inf")
    return float((np.trace(Z1) + margin * np.trace(Z3)) / np.trace(Z2))


def repair_dual(A: np.ndarray, Z1: np.ndarray, Z3: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A strictly dual-feasible point near a solver's (Z1, Z3): Z3 projected on the PSD cone, then Z1 shifted
    by s I so that Z1 and Z2 have their smallest eigenvalue >= 1e-10 tr Z2 (the solver's duals are feasible
    only to its tolerance, and a bound needs exact feasibility)."""
    A = np.asarray(A, float)
    w, V = np.linalg.eigh(0.5 * (Z3 + Z3.T))
    Z3 = (V * np.clip(w, 0.0, None)) @ V.T
    Z3 = 0.5 * (Z3 + Z3.T)
    Z1 = 0.5 * (Z1 + Z1.T)
    Z2 = Z1 - (A @ Z3 + Z3 @ A.T)
    floor = 1e-10 * abs(float(np.trace(Z2)))
    low = min(float(np.linalg.eigvalsh(Z1)[0]), float(np.linalg.eigvalsh(0.5 * (Z2 + Z2.T))[0]))
    shift = max(0.0, floor - low)
    return Z1 + shift * np.eye(len(Z1)), Z3


def verify(M: np.ndarray, A: np.ndarray, Z1: np.ndarray | None, Z3: np.ndarray | None, margin: float = MARGIN) -> str:
    """What is wrong with M~ as the solution of (33) for A~_ref = ``A``: "" if nothing.

    Checks, in order: M~ symmetric; M~ >= I (to 1e-9); (33) strict by margin / 2; the dual certificate
    (Z1, Z3) feasible; condition(M~) within :data:`OPTIMALITY_GAP` of the bound it proves.
    """
    M = np.asarray(M, float)
    if not np.array_equal(M, M.T):
        return "M~ is not symmetric"
    eig = np.linalg.eigvalsh(M)
    if not eig[0] >= 1.0 - 1e-9:
        return f"smallest eigenvalue of M~ = {eig[0]:.12g} < 1 (the normalization M~ >= I)"
    lmi = lmi_max_eig(A, M)
    if not lmi <= -0.5 * margin:
        return f"max eig of A~_ref^T M~ + M~ A~_ref = {lmi:.6g} > -{0.5 * margin:g}: (33) does not hold strictly"
    if Z1 is None or Z3 is None:
        return "no dual certificate of optimality"
    bound = dual_bound(A, Z1, Z3, margin)
    if not np.isfinite(bound):
        return "the dual certificate (Z1, Z3) is not dual feasible for this A~_ref"
    cond = float(eig[-1] / eig[0])
    if not cond - bound <= OPTIMALITY_GAP * bound:
        return f"condition of M~ = {cond:.12g} exceeds the certified lower bound {bound:.12g} by > {OPTIMALITY_GAP:g}"
    return ""


def solve_lmi(A_ref: np.ndarray, margin: float = MARGIN, solver: str = "CLARABEL", **options: float) -> LMISolution:
    """The M~ of smallest condition number with I <= M~ and (33) strict by ``margin`` (see the module text).

    Raises ImportError if cvxpy is missing and ValueError if the solver fails or its result fails
    :func:`verify` (feasibility, and optimality by the dual certificate, whatever status the solver gave).
    """
    try:
        import cvxpy as cp
    except ImportError as exc:  # pragma: no cover - depends on the host's environment
        import sys

        raise ImportError(
            "M_tilde_source = 'lmi' needs cvxpy and an SDP solver (pip install cvxpy clarabel) for a design "
            f"other than the published presets', and the host's Python (Python {sys.version.split()[0]} at "
            f"{sys.prefix}) cannot import cvxpy; or give M_tilde[i,j] with M_tilde_source = 'parameter'"
        ) from exc
    A = np.asarray(A_ref, float)
    n = A.shape[0]
    M = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    eye = np.eye(n)
    constraints = [M >> eye, M << t * eye, A.T @ M + M @ A << -margin * eye]
    problem = cp.Problem(cp.Minimize(t), constraints)
    try:
        problem.solve(solver=solver, **options)
    except Exception as exc:  # cvxpy.error.SolverError and the solvers' own errors: a refusal, not a crash
        raise ValueError(f"M_tilde: the LMI (33) solver {solver} failed: {exc}") from exc
    if M.value is None or constraints[0].dual_value is None or constraints[2].dual_value is None:
        raise ValueError(f"M_tilde: the LMI (33) solver {solver} ended with status {problem.status!r}, no solution")
    Mv = 0.5 * (M.value + M.value.T)
    low = float(np.linalg.eigvalsh(Mv)[0])
    if 0.0 < low < 1.0:  # M~ >= I holds to the solver's tolerance only: (33) is homogeneous, so rescale exactly
        Mv = Mv / low
    Z1, Z3 = repair_dual(A, np.asarray(constraints[0].dual_value), np.asarray(constraints[2].dual_value))
    problem_text = verify(Mv, A, Z1, Z3, margin)
    if problem_text:
        raise ValueError(f"M_tilde: the LMI (33) solution of {solver} (status {problem.status!r}): {problem_text}")
    eig = np.linalg.eigvalsh(Mv)
    return LMISolution(
        Mv,
        float(eig[-1] / eig[0]),
        float(eig[0]),
        lmi_max_eig(A, Mv),
        solver,
        str(problem.status),
        Z1,
        Z3,
        dual_bound(A, Z1, Z3, margin),
    )
