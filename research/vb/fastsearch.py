"""Random search of diagonal Q_LQR, R_LQR on the thrust-coupled model (no LMI: fast)."""

import sys

import numpy as np
from scipy.linalg import expm

sys.path.insert(0, "research/vb")
from fmus.controller.extended_design import shifted_lqr_gain, thrust_coupled_matrices
from fmus.controller.output_design import augmented_matrices, output_matrix, riccati
from fmus.reference.trajectories import output_tracking

g, m, Iy = 9.81, 2.0, 0.08
A_p, B_p, D_p = thrust_coupled_matrices(m, Iy, g)
A, B, _, BREF = augmented_matrices(A_p, B_p, output_matrix(), D_p)
S_GRID = np.concatenate((np.logspace(-8, -1, 15), np.linspace(0.1, 1.0, 10)))
H = 0.02
REF = np.array([[0.0, output_tracking(k * H).x, output_tracking(k * H).z] for k in range(int(95 / H))])
TT = np.arange(len(REF)) * H


def design(q, r, shift):
    Q, R = np.diag(q), np.diag(r)
    P = riccati(A, B, Q, R)
    K = np.linalg.solve(R, B.T @ P)
    Aref = A - B @ K
    s = shift * abs(np.linalg.eigvals(Aref).real.min())
    Atr = A - B @ shifted_lqr_gain(A, B, Q, R, s)
    KeT = np.linalg.pinv(B) @ (Atr - Aref)
    return K, Aref, Atr, KeT.T


def metrics(q, r, shift=1.1):
    K, Aref, Atr, Ke = design(q, r, shift)
    ev = np.linalg.eigvals(Aref)
    seg = max(np.max(np.linalg.eigvals(Aref + s * B @ Ke.T).real) for s in S_GRID)
    n = 9
    Phi = expm(np.block([[Aref, BREF], [np.zeros((3, n + 3))]]) * H)
    Ad, Bd = Phi[:n, :n], Phi[:n, n:]
    x = np.zeros(n)
    X = np.empty((len(REF), n))
    for k in range(len(REF)):
        X[k] = x
        x = Ad @ x + Bd @ REF[k]
    U = -(K @ X.T).T
    dth = X[:, 3]
    ax = g * np.tan(np.clip(-dth, -1.5, 1.5))
    az = -U[:, 2] / m
    T = m * np.sqrt(ax**2 + (g + az) ** 2)
    ex = np.abs(X[:, 5] - REF[:, 1])
    return dict(
        ref_min=ev.real.min(),
        ref_max=ev.real.max(),
        spread=ev.real.min() / ev.real.max(),
        tr_max=np.linalg.eigvals(Atr).real.max(),
        Ke=np.abs(Ke).max(),
        seg=seg,
        tilt=np.abs(dth).max(),
        T=T.max(),
        ex_ramp=ex[(TT > 45) & (TT < 52)].max(),
        ex_end=ex[TT > 62].max(),
        ez=np.abs(X[:, 6] - REF[:, 2])[(TT > 20) & (TT < 30)].max(),
        cmd=np.abs(-U[:, 1] / (m * g) - dth).max(),
    )


def show(q, r, shift=1.1, label=""):
    mt = metrics(q, r, shift)
    print(label, " ".join(f"{k}={v:.3g}" for k, v in mt.items()))
    return mt


if __name__ == "__main__":
    rng = np.random.default_rng(int(sys.argv[1]) if len(sys.argv) > 1 else 0)
    N = int(sys.argv[2]) if len(sys.argv) > 2 else 300
    base_q = np.log10([100, 0.01, 0.25, 11.11, 1, 0.04, 1, 0.04, 1])
    base_r = np.log10([4, 0.04, 0.04])
    best = []
    for i in range(N):
        lq = base_q + rng.uniform(-3, 3, 9)
        lr = base_r + rng.uniform(-3, 3, 3)
        q, r = 10**lq, 10**lr
        try:
            mt = metrics(q, r)
        except Exception:
            continue
        ok = mt["seg"] < -0.05 and mt["tilt"] < 0.4 and mt["T"] < 35 and mt["cmd"] < 0.3
        if ok:
            score = mt["ex_ramp"] + 5 * mt["ez"]
            best.append((score, list(np.round(q, 5)), list(np.round(r, 5)), mt))
    best.sort(key=lambda b: b[0])
    print(len(best), "feasible of", N)
    for b in best[:8]:
        print(round(b[0], 2), b[1], b[2], " ".join(f"{k}={v:.3g}" for k, v in b[3].items()))
