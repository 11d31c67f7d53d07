"""Print the extended design's quantities for a set of controller parameters (flat names)."""

import numpy as np

from fmus.controller.extended_design import build_design
from fmus.controller.output_parameters import OutputParams


def weights(xmax, umax):
    d = {f"Q_LQR[{i + 1}]": 1 / v**2 for i, v in enumerate(xmax)}
    d.update({f"R_LQR[{i + 1}]": 1 / v**2 for i, v in enumerate(umax)})
    return d


BASE = {
    "output_sign": "lyapunov",
    "K_hat0_scale": 1.0,
    "K_g0_scale": 0.001,
    "design_model": "thrust-coupled",
    "A_tilde_transient_source": "shifted-lqr",
    "pitch_dead_zone": "zero-thrust",
    "law": "mrac-pp-output",
}


def report(values):
    p = OutputParams.paper(**values)
    d = build_design(p)
    print("A_ref eig", np.round(np.sort_complex(np.linalg.eigvals(d.A_ref)), 3))
    print("A_tr eig", np.round(np.sort_complex(np.linalg.eigvals(d.A_transient)), 2))
    print({k: f"{v:.3g}" for k, v in d.report().items()})
    print("K_LQR\n", np.round(d.K_LQR, 3))
    print("K_e^T\n", np.round(d.K_e.T, 3))
    return p, d


if __name__ == "__main__":
    report({**BASE, **weights([0.1, 10, 2, 0.3, 1, 5, 1, 5, 1], [0.5, 5, 5])})
