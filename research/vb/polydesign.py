"""Diagonal Q_LQR, R_LQR that place the thrust-coupled LQR's poles at (s + w)^n per chain (SISO symmetric root locus).

Chains of the hover model: u_inner -> q -> theta -> xdot -> x -> s_x (5 integrators, gain -g/I_y), u_2 -> zdot -> z
-> s_z (3, gain 1/m), u_1 -> s_theta (1, gain 1/(m g)). For a chain of n integrators with output polynomials
c s^k, Delta(s) Delta(-s) = (-1)^n s^2n + (1/r) sum_k q_k c_k^2 (-1)^k s^2k; matching (w^2 - s^2)^n gives
q_k = r binom(n, k) w^(2(n-k)) / c_k^2.
"""

from math import comb

import numpy as np

g, m, Iy = 9.81, 2.0, 0.08


def chain_weights(w_theta, w_x, w_z, r=(1.0, 1.0, 1.0)):
    r_in, r_1, r_2 = r
    q = np.zeros(9)  # [s_theta, s_x, s_z, theta, q, x, z, vx, vz]
    # x chain, states from the output end: s_x (k=0), x (1), vx (2), theta (3), q (4); c_k = g/I_y, g/I_y, g/I_y, 1/I_y, 1/I_y
    c = {1: g / Iy, 5: g / Iy, 7: g / Iy, 3: 1 / Iy, 4: 1 / Iy}
    for k, idx in enumerate((1, 5, 7, 3, 4)):
        q[idx] = r_in * comb(5, k) * w_x ** (2 * (5 - k)) / c[idx] ** 2
    for k, idx in enumerate((2, 6, 8)):
        q[idx] = r_2 * comb(3, k) * w_z ** (2 * (3 - k)) * m**2
    q[0] = r_1 * (m * g * w_theta) ** 2
    return q, np.array([r_in, r_1, r_2])


if __name__ == "__main__":
    import sys

    sys.path.insert(0, "research/vb")
    from fastsearch import design, show

    for wt, wx, wz in [(2, 2, 2), (3, 2, 2), (2, 1.5, 1.5), (2.5, 2, 1.5)]:
        q, r = chain_weights(wt, wx, wz)
        print(wt, wx, wz, np.round(q, 6))
        show(q, r, 1.1)
        K, Aref, Atr, Ke = design(q, r, 1.1)
        print("   ref", np.round(np.sort_complex(np.linalg.eigvals(Aref)), 3))
