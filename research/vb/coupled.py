"""Exploration: LQR on the hover linearization of (42)-(47) with (58) and (62)-(64) (thrust-direction coupling)."""

import numpy as np
from scipy.linalg import expm, solve_continuous_are

from fmus.reference.trajectories import output_tracking

m, Iy, g = 2.0, 0.08, 9.81


def coupled(m=m, Iy=Iy, g=g):
    A_p = np.zeros((6, 6))
    B_p = np.zeros((6, 3))
    A_p[0, 1] = 1
    A_p[2, 4] = 1
    A_p[3, 5] = 1
    A_p[4, 0] = -g
    B_p[1, 0] = 1 / Iy
    B_p[5, 2] = 1 / m
    C_p = np.zeros((3, 6))
    C_p[0, 0] = C_p[1, 2] = C_p[2, 3] = 1
    D_p = np.zeros((3, 3))
    D_p[0, 1] = 1 / (m * g)
    A = np.block([[np.zeros((3, 3)), C_p], [np.zeros((6, 3)), A_p]])
    B = np.vstack((D_p, B_p))
    return A, B


def lqr(A, B, q, r):
    P = solve_continuous_are(A, B, np.diag(q), np.diag(r))
    K = np.linalg.solve(np.diag(r), B.T @ P)
    return K, A - B @ K


def ref_response(Aref, Bref, Ccmd, h=0.01, T=95.0):
    n = Aref.shape[0]
    Phi = expm(np.block([[Aref, Bref], [np.zeros((3, n + 3))]]) * h)
    Ad, Bd = Phi[:n, :n], Phi[:n, n:]
    x = np.zeros(n)
    out = []
    for k in range(int(T / h)):
        s = output_tracking(k * h)
        y = np.array([0.0, s.x, s.z])
        out.append(x.copy())
        x = Ad @ x + Bd @ y
    return np.array(out)


def report(q, r, label=""):
    A, B = coupled()
    K, Aref = lqr(A, B, q, r)
    ev = np.linalg.eigvals(Aref)
    Bref = np.vstack((-np.eye(3), np.zeros((6, 3))))
    X = ref_response(Aref, Bref, None)
    U = -(K @ X.T).T
    dth = X[:, 3]
    ax = -g * dth
    az = U[:, 2] / m
    T = m * np.sqrt(ax**2 + (g - az) ** 2)
    thcmd = -U[:, 1] / (m * g)
    print(label, "eig", np.round(np.sort_complex(ev), 2))
    print(
        "   max|dth|",
        np.abs(dth).max().round(3),
        "max|thcmd|",
        np.abs(thcmd).max().round(3),
        "max|thcmd-th|",
        np.abs(thcmd - dth).max().round(3),
        "Tmax",
        T.max().round(2),
        "max|x-xu| after 35s",
        "max|e_x|",
        np.abs(X[:, 5] - np.array([output_tracking(k * 0.01).x for k in range(len(X))])).max().round(2),
    )
    return K, Aref


if __name__ == "__main__":
    paper_q = [3e3, 6e3, 6e3, 8.0, 1.0, 5e4, 5e4, 5.0, 5.0]
    report(paper_q, [0.5] * 3, "paper weights")


def bryson(xmax, umax):
    return [1 / v**2 for v in xmax], [1 / v**2 for v in umax]
