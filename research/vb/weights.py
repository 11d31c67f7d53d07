"""Section 2.2 of docs/output-tracking-extended.md: the LQR weights on the thrust-coupled design model.

For the Appendix's Q_LQR, R_LQR and for the chain weights (s + omega)^n (``chain_weights``, R = diag(1, 1e-6, 1))
at omega = 0.5, 1, 1.5, 2, 3: the spectrum of A~_ref = A~ - B~ K_LQR from (11) on the hover linearization
through (58), (62)-(64), and the largest pitch |theta_ref - pi/2| of the reference model (13) driven by
y_cmd = [pi/2, x_user, z_user] of (67) over 0-95 s (the 13 m step of x_user at t = 30 s sets it).

python research/vb/weights.py      (about 1 s)
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from fmus.controller.extended_design import chain_weights, thrust_coupled_matrices
from fmus.controller.output_design import augmented_matrices, output_matrix, riccati
from fmus.reference.trajectories import output_tracking

M, I_Y, G = 2.0, 0.08, 9.81
#: The Appendix's weights (the reproduction preset's Q_LQR, R_LQR).
APPENDIX = ([3e3, 6e3, 6e3, 8.0, 1.0, 5e4, 5e4, 5.0, 5.0], [0.5, 0.5, 0.5])
OMEGAS = (0.5, 1.0, 1.5, 2.0, 3.0)


def reference_model(q: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A~_ref, B~_ref) of (11)-(13) on the thrust-coupled model for diagonal weights ``q`` (9), ``r`` (3)."""
    A_p, B_p, D_p = thrust_coupled_matrices(M, I_Y, G)
    A, B, _, B_ref = augmented_matrices(A_p, B_p, output_matrix(), D_p)
    Q, R = np.diag(q), np.diag(r)
    K = np.linalg.solve(R, B.T @ riccati(A, B, Q, R))
    return A - B @ K, B_ref


def max_pitch(A_ref: np.ndarray, B_ref: np.ndarray, h: float = 0.01, stop: float = 95.0) -> float:
    """max |theta_ref - pi/2| [rad] of (13) along (67), exact discretization with y_cmd held over each step h."""
    n = A_ref.shape[0]
    phi = expm(np.block([[A_ref, B_ref], [np.zeros((3, n + 3))]]) * h)
    Ad, Bd = phi[:n, :n], phi[:n, n:]
    x, peak = np.zeros(n), 0.0
    for k in range(round(stop / h)):
        s = output_tracking(k * h)
        peak = max(peak, abs(x[3]))  # design order [s (3), theta, thetadot, x, z, xdot, zdot]
        x = Ad @ x + Bd @ np.array([0.0, s.x, s.z])
    return float(peak)


def main() -> None:
    """Print one line per set of weights: Re of A~_ref's spectrum (range) and the reference model's pitch."""
    cases = [("Appendix", *APPENDIX)] + [(f"omega = {w:g}", *chain_weights(w, M, I_Y, G)) for w in OMEGAS]
    for name, q, r in cases:
        A_ref, B_ref = reference_model(np.asarray(q, float), np.asarray(r, float))
        re = np.linalg.eigvals(A_ref).real
        pitch = max_pitch(A_ref, B_ref)
        print(f"{name:12s} Re lambda(A~_ref) in [{re.min():.2f}, {re.max():.2f}], max pitch {pitch:.3f} rad")


if __name__ == "__main__":
    main()
