"""Design quantities of the state-tracking laws and the hypotheses of Thms II.1 and III.1.

- Lyapunov equations (9) for P and (28) for P_transient;
- matching conditions (5), (6) (K_x, K_r, from the known structure of (57), (61)) and (27)
  (K_e = (B^+ (A_transient - A_ref))^T), each with its relative least-squares residual;
- LMI (22), Hurwitz and rate conditions, K_g(t0).

Every check raises ``ValueError("<variable> = <value> ...: <what is required>")``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import block_diag, solve_continuous_lyapunov

from .parameters import ControllerParams
from .reference_model import loop_matrix, reference_input_matrix


# ----------------------------------------------------------------------------------------------- pure maths
def plant_matrices(m: float, I_y: float) -> tuple[np.ndarray, np.ndarray]:
    """A_p = blockdiag(A_inner, A_outer) (double integrators of (61), (57)) and B_p = blockdiag(B_inner, B_outer).

    B_inner = [0; 1/I_y] (59), B_outer = [0_2; I_2]/m (54); x_p = [theta, thetadot, x, z, xdot, zdot].
    """
    A_p = block_diag(np.array([[0.0, 1.0], [0.0, 0.0]]), np.block([[np.zeros((2, 2)), np.eye(2)], [np.zeros((2, 4))]]))
    B_p = block_diag(np.array([[0.0], [1.0 / I_y]]), np.vstack((np.zeros((2, 2)), np.eye(2) / m)))
    return A_p, B_p


def lyapunov(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Symmetric P with 0 = A^T P + P A + Q: (9) with A = A_ref, (28) with A = A_transient."""
    P = solve_continuous_lyapunov(np.asarray(A, float).T, -np.asarray(Q, float))
    return 0.5 * (P + P.T)


def lyapunov_residual(A: np.ndarray, P: np.ndarray, Q: np.ndarray) -> float:
    """||A^T P + P A + Q||_F / ||Q||_F: relative residual of (9) or (28)."""
    return float(np.linalg.norm(A.T @ P + P @ A + Q) / np.linalg.norm(Q))


def max_real_eig(A: np.ndarray) -> float:
    """Re lambda_max(A): the largest real part of an eigenvalue (Nomenclature)."""
    return float(np.max(np.linalg.eigvals(A).real))


def min_real_eig(A: np.ndarray) -> float:
    """Re lambda_min(A): the smallest real part of an eigenvalue (Nomenclature)."""
    return float(np.min(np.linalg.eigvals(A).real))


def lmi_max_eig(A: np.ndarray, M: np.ndarray) -> float:
    """Largest eigenvalue of A^T M + M A; LMI (22) holds for A = A_ref iff it is <= 0."""
    S = A.T @ M + M @ A
    return float(np.max(np.linalg.eigvalsh(0.5 * (S + S.T))))


def matching_gain(B: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares K with B K^T = delta, and ||B K^T - delta||_F / ||delta||_F (0 if delta = 0).

    delta = A_ref - A_p gives K_x of (5), delta = B_ref gives K_r of (6), delta = A_transient - A_ref
    gives K_e of (27): K_e = (B^+ (A_transient - A_ref))^T.
    """
    KT = np.linalg.pinv(B) @ delta
    scale = np.linalg.norm(delta)
    residual = float(np.linalg.norm(B @ KT - delta) / scale) if scale > 0.0 else 0.0
    return KT.T, residual


# ------------------------------------------------------------------------------------------------ checks
def check_hurwitz(name: str, A: np.ndarray) -> float:
    """Refuse a non-Hurwitz matrix; return Re lambda_max(A)."""
    a = max_real_eig(A)
    if not a < 0.0:
        raise ValueError(f"{name}: Re lambda_max({name}) = {a:.6g} >= 0: {name} must be Hurwitz")
    return a


def check_spd(name: str, M: np.ndarray, rtol: float = 1e-12) -> float:
    """Refuse a matrix that is not symmetric positive definite; return its smallest eigenvalue."""
    scale = max(1.0, float(np.max(np.abs(M))))
    asym = np.abs(M - M.T)
    i, j = np.unravel_index(int(np.argmax(asym)), asym.shape)
    if asym[i, j] > rtol * scale:
        raise ValueError(
            f"{name}[{i + 1},{j + 1}] = {float(M[i, j])!r} and {name}[{j + 1},{i + 1}] = {float(M[j, i])!r} differ by "
            f"{asym[i, j]:.6g}: {name} must be symmetric"
        )
    lo = float(np.min(np.linalg.eigvalsh(M)))
    if not lo > 0.0:
        raise ValueError(f"{name}: smallest eigenvalue = {lo:.6g} <= 0: {name} must be positive definite")
    return lo


def check_lmi(A_ref: np.ndarray, M: np.ndarray, rtol: float = 1e-10, name: str = "M", lmi: str = "LMI (22)") -> float:
    """Refuse M violating A_ref^T M + M A_ref <= 0 (LMI (22), or (33) for M~); return the largest eigenvalue."""
    v = lmi_max_eig(A_ref, M)
    if v > rtol * max(1.0, float(np.linalg.norm(M))):
        raise ValueError(f"{name}: max eigenvalue of A_ref^T M + M A_ref = {v:.6g} > 0: {lmi} requires <= 0")
    return v


def check_matching(label: str, residual: float, tol: float) -> None:
    """Refuse a matching condition whose least-squares residual exceeds ``tol``."""
    if not residual <= tol:
        raise ValueError(
            f"{label}: relative least-squares residual = {residual:.6g} > matching_tol = {tol:g}: "
            f"the matching condition must be solvable"
        )


def check_rate(
    A_transient: np.ndarray,
    A_ref: np.ndarray,
    names: tuple[str, str] = ("A_transient", "A_ref"),
    theorem: str = "III.1",
) -> tuple[float, float]:
    """Refuse Re lambda_max(A_transient) >= Re lambda_min(A_ref) (Thms III.1, III.2); return both."""
    a, b = max_real_eig(A_transient), min_real_eig(A_ref)
    tr, ref = names
    if not a < b:
        raise ValueError(
            f"{tr}: Re lambda_max({tr}) = {a:.6g} >= Re lambda_min({ref}) = {b:.6g} "
            f"(by {a - b:.6g}): Thm {theorem} requires Re lambda_max({tr}) < Re lambda_min({ref})"
        )
    return a, b


def check_initial_gain(K_g0: np.ndarray, K_e: np.ndarray, scale: float, theorem: str = "III.1") -> None:
    """Refuse K_g(t0) = 0 or K_g(t0) = K_e (Thms III.1, III.2 require both to differ)."""
    n0, ne = float(np.linalg.norm(K_g0)), float(np.linalg.norm(K_e))
    if n0 == 0.0:
        raise ValueError(f"K_g0_scale = {scale!r}: ||K_g(t0)||_F = 0: Thm {theorem} requires K_g(t0) != 0")
    d = float(np.linalg.norm(K_g0 - K_e))
    if d <= 1e-12 * max(ne, 1.0):
        raise ValueError(
            f"K_g0_scale = {scale!r}: ||K_g(t0) - K_e||_F = {d:.3g}: Thm {theorem} requires K_g(t0) != K_e "
            f"(with K_g(t0) = K_e, V_g = 0 and (30) never moves K_g)"
        )


def check_inside(h0: float, eMe0: float, level: float, which: str = "") -> None:
    """Refuse e(t0) outside the interior of the constraint set (21): h_e(e(t0)^T M e(t0)) > 0."""
    if not h0 > 0.0:
        raise ValueError(
            f"e(t0){which}: e^T M e = {eMe0:.6g} >= level {level:.6g} (h_e = {h0:.6g}): Thm III.1 requires "
            f"e(t0) in the interior of the constraint set (21); set x_ref0 closer to the plant's initial state"
        )


# ------------------------------------------------------------------------------------------------ assembly
@dataclass(frozen=True)
class StateTrackingDesign:
    """Every matrix the state-tracking laws use, with the measured residuals and eigenvalues."""

    A_p: np.ndarray
    B: np.ndarray
    A_ref: np.ndarray
    B_ref: np.ndarray
    A_transient: np.ndarray
    P: np.ndarray
    P_transient: np.ndarray
    K_x: np.ndarray
    K_r: np.ndarray
    K_e: np.ndarray
    K_nominal_inner: np.ndarray
    K_nominal_outer: np.ndarray
    residual_lyapunov: float
    residual_lyapunov_transient: float
    residual_matching_x: float
    residual_matching_r: float
    residual_matching_e: float
    lmi_max: float
    re_max_ref: float
    re_min_ref: float
    re_max_transient: float

    def report(self) -> dict[str, float]:
        """The measured numbers, for logs and results."""
        keys = (
            "residual_lyapunov residual_lyapunov_transient residual_matching_x residual_matching_r "
            "residual_matching_e lmi_max re_max_ref re_min_ref re_max_transient"
        )
        return {k: float(getattr(self, k)) for k in keys.split()}


def build_design(p: ControllerParams, check: bool = True) -> StateTrackingDesign:
    """Assemble the design of ``p`` and (``check=True``) refuse it unless the hypotheses of its law hold.

    Thm II.1 ("mrac"): A_ref Hurwitz, Q > 0, Gamma > 0, (5) and (6) solvable.
    Thm III.1 ("mrac-pp"), in addition: M symmetric positive definite with LMI (22), A_transient Hurwitz,
    Q_transient > 0, Gamma_g > 0, (27) solvable, Re lambda_max(A_transient) < Re lambda_min(A_ref), kappa > 0,
    K_g(t0) != 0 and != K_e; the split barrier needs M = blockdiag(M_inner, M_outer) and a block K_g.
    e(t0) in the constraint set is checked when the initial state is known (``check_inside``).
    """
    if check:
        p.validate()
    A_p, B = plant_matrices(p.m, p.I_y)
    A_ref = loop_matrix(p.K_P_inner, p.K_D_inner, p.K_P_outer, p.K_D_outer)
    B_ref = reference_input_matrix()
    A_tr = loop_matrix(p.K_P_transient_inner, p.K_D_transient_inner, p.K_P_transient_outer, p.K_D_transient_outer)
    pp = p.law == "mrac-pp"
    if check:
        check_hurwitz("A_ref", A_ref)
        if pp:
            check_hurwitz("A_transient", A_tr)
    Q, Q_tr = np.diag(p.Q), np.diag(p.Q_transient)
    P, P_tr = lyapunov(A_ref, Q), lyapunov(A_tr, Q_tr)
    K_x, res_x = matching_gain(B, A_ref - A_p)
    K_r, res_r = matching_gain(B, B_ref)
    K_e, res_e = matching_gain(B, A_tr - A_ref)
    lmi = lmi_max_eig(A_ref, p.M)
    if check:
        check_matching("A_ref - A_p (matching condition (5))", res_x, p.matching_tol)
        check_matching("B_ref (matching condition (6))", res_r, p.matching_tol)
    if check and pp:
        check_spd("M", p.M)
        check_lmi(A_ref, p.M)
        check_matching("A_transient - A_ref (matching condition (27))", res_e, p.matching_tol)
        check_rate(A_tr, A_ref)
        check_initial_gain(p.K_g0_scale * K_e, K_e, p.K_g0_scale)
        if p.barrier == "split":
            cross = float(np.max(np.abs(p.M[:2, 2:])))
            if cross > 0.0:
                raise ValueError(
                    f"M: max |M[i,j]| between the inner (1-2) and outer (3-6) blocks = {cross:.6g}: "
                    f"barrier = 'split' requires M = blockdiag(M_inner, M_outer)"
                )
            if p.K_g_structure != "block":
                raise ValueError(
                    f"K_g_structure = {p.K_g_structure!r} with barrier = 'split': one barrier per loop needs "
                    f"per-loop gains; set K_g_structure = 'block'"
                )
    # Nominal gains: the ideal K = [K_x; K_r; Theta] of each loop if the hat coefficients were exact.
    theta_out = np.zeros((5, 2))
    theta_out[0, 1] = p.rho_hat * p.S_hat * p.C_l0_hat
    theta_out[1, 1] = p.rho_hat * p.S_hat * p.C_la_hat
    theta_out[4, 1] = p.m
    K_nom_in = np.vstack((K_x[0:2, 0:1], K_r[0:1, 0:1], np.zeros((2, 1))))
    K_nom_out = np.vstack((K_x[2:6, 1:3], K_r[1:3, 1:3], theta_out))
    return StateTrackingDesign(
        A_p=A_p,
        B=B,
        A_ref=A_ref,
        B_ref=B_ref,
        A_transient=A_tr,
        P=P,
        P_transient=P_tr,
        K_x=K_x,
        K_r=K_r,
        K_e=K_e,
        K_nominal_inner=K_nom_in,
        K_nominal_outer=K_nom_out,
        residual_lyapunov=lyapunov_residual(A_ref, P, Q),
        residual_lyapunov_transient=lyapunov_residual(A_tr, P_tr, Q_tr),
        residual_matching_x=res_x,
        residual_matching_r=res_r,
        residual_matching_e=res_e,
        lmi_max=lmi,
        re_max_ref=max_real_eig(A_ref),
        re_min_ref=min_real_eig(A_ref),
        re_max_transient=max_real_eig(A_tr),
    )
