"""M~ of the constraint set (32): a solution of the LMI (33) A~_ref^T M~ + M~ A~_ref <= 0 by a real SDP solver.

The paper says only that M~ "is computed by using an LMI solver". (33) is homogeneous (any positive multiple
of a solution is one), so a normalization and an objective must be chosen. This module solves

    minimize t  subject to  I <= M~ <= t I,  A~_ref^T M~ + M~ A~_ref <= -margin I,

the M~ of smallest condition number. Why: M~ >= I makes e~^T M~ e~ < kappa^2 bound every component of e~ by
kappa; among those, the set {e~^T M~ e~ < kappa^2} contains the ball of radius kappa / sqrt(t), so the
smallest t gives the largest constraint set that still bounds every error direction: no direction is left
loose, none is squeezed more than (33) forces. ``margin`` > 0 makes the inequality strict by a small amount so
that the verified result satisfies (33) despite the solver's tolerance.

cvxpy with Clarabel (both from PyPI) is imported when a solve is asked for; without them :func:`solve_lmi`
raises ImportError with what to install, never a silent fallback.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .design import lmi_max_eig


@dataclass(frozen=True)
class LMISolution:
    """M~, its eigenvalue range and the largest eigenvalue of A~_ref^T M~ + M~ A~_ref (<= 0 if (33) holds)."""

    M: np.ndarray
    condition: float
    min_eig: float
    lmi_max: float
    solver: str
    status: str


def solve_lmi(A_ref: np.ndarray, margin: float = 1e-6, solver: str = "CLARABEL", **options: float) -> LMISolution:
    """The M~ of smallest condition number with I <= M~ and (33) strict by ``margin`` (see the module text).

    Raises ImportError if cvxpy is missing and ValueError if the solver does not report an optimal solution
    or the result fails the checks (symmetric positive definite, (33) to within 1e-9 ||M~||).
    """
    try:
        import cvxpy as cp
    except ImportError as exc:  # pragma: no cover - depends on the host's environment
        raise ImportError(
            "M_tilde_source = 'lmi' needs cvxpy and an SDP solver (pip install cvxpy clarabel); "
            "or give M_tilde[i,j] with M_tilde_source = 'parameter'"
        ) from exc
    A = np.asarray(A_ref, float)
    n = A.shape[0]
    M = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    eye = np.eye(n)
    constraints = [M >> eye, M << t * eye, A.T @ M + M @ A << -margin * eye]
    problem = cp.Problem(cp.Minimize(t), constraints)
    try:
        problem.solve(solver=solver)
    except Exception as exc:  # cvxpy.error.SolverError and the solvers' own errors: a refusal, not a crash
        raise ValueError(f"M_tilde: the LMI (33) solver {solver} failed: {exc}") from exc
    if problem.status not in ("optimal", "optimal_inaccurate") or M.value is None:
        raise ValueError(f"M_tilde: the LMI (33) solver {solver} ended with status {problem.status!r}")
    Mv = 0.5 * (M.value + M.value.T)
    eig = np.linalg.eigvalsh(Mv)
    lmi = lmi_max_eig(A, Mv)
    if not eig[0] > 0.0:
        raise ValueError(f"M_tilde: the LMI solution has smallest eigenvalue {eig[0]:.3g} <= 0")
    if lmi > 1e-9 * float(np.linalg.norm(Mv)):
        raise ValueError(f"M_tilde: the LMI solution has max eig of A~_ref^T M~ + M~ A~_ref = {lmi:.3g} > 0")
    return LMISolution(Mv, float(eig[-1] / eig[0]), float(eig[0]), lmi, solver, str(problem.status))
