"""Design search on the thrust-coupled model: spectra, K~_e, the K~_g segment and the reference response."""

import sys

import numpy as np
from scipy.linalg import expm

sys.path.insert(0, "research/vb")
from design_report import BASE

from fmus.controller.extended_design import build_design
from fmus.controller.output_parameters import OutputParams
from fmus.reference.trajectories import output_tracking

g, m = 9.81, 2.0
S_GRID = np.concatenate((np.logspace(-8, -1, 29), np.linspace(0.1, 1.0, 19)))


def qr_values(q, r):
    d = {f"Q_LQR[{i + 1}]": float(v) for i, v in enumerate(q)}
    d.update({f"R_LQR[{i + 1}]": float(v) for i, v in enumerate(r)})
    return d


def ref_metrics(d, h=0.01, T=95.0):
    A, B = d.A_ref, d.B_tilde_ref
    n = A.shape[0]
    Phi = expm(np.block([[A, B], [np.zeros((3, n + 3))]]) * h)
    Ad, Bd = Phi[:n, :n], Phi[:n, n:]
    x = np.zeros(n)
    X = []
    XU = []
    for k in range(int(T / h)):
        s = output_tracking(k * h)
        X.append(x.copy())
        XU.append((s.x, s.z))
        x = Ad @ x + Bd @ np.array([0.0, s.x, s.z])
    X, XU = np.array(X), np.array(XU)
    U = -(d.K_LQR @ X.T).T
    dth = X[:, 3]
    thc = -U[:, 1] / (m * g)
    ax = g * np.tan(-dth)  # F_Z held: x'' = g cot(theta)
    az = -U[:, 2] / m  # upward acceleration
    T = m * np.sqrt(ax**2 + (g + az) ** 2)
    ex = np.abs(X[:, 5] - XU[:, 0])
    ez = np.abs(X[:, 6] - XU[:, 1])
    t = np.arange(len(X)) * h
    return dict(
        tilt=np.abs(dth).max(),
        cmd_err=np.abs(thc - dth).max(),
        T=T.max(),
        ex_ramp=ex[(t > 45) & (t < 52)].max(),
        ex_end=ex[t > 60].max(),
        ez=ez[(t > 20) & (t < 30)].max(),
    )


def evaluate(q, r, shift=1.1, extra=None, verbose=True):
    p = OutputParams.paper(**BASE, **qr_values(q, r), transient_shift=shift, **(extra or {}))
    d = build_design(p)
    ev = np.linalg.eigvals(d.A_ref)
    seg = max(np.max(np.linalg.eigvals(d.A_ref + s * d.B_tilde @ d.K_e.T).real) for s in S_GRID)
    out = dict(
        ref_min=ev.real.min(),
        ref_max=ev.real.max(),
        tr_max=d.re_max_transient,
        Ke=np.abs(d.K_e).max(),
        seg=seg,
        M_cond=d.M_condition,
    )
    out.update(ref_metrics(d))
    if verbose:
        print(" ".join(f"{k}={v:.3g}" for k, v in out.items()))
    return out, d


if __name__ == "__main__":
    evaluate([100, 0.01, 0.25, 11.11, 1, 0.04, 1, 0.04, 1], [4, 0.04, 0.04], 1.5)
