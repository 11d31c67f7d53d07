"""Spectra of the paper's design (reproduction preset) for reference."""

import numpy as np

from cosim.paper.linearization import hover_spectrum
from fmus.controller.output_design import build_output_design
from fmus.controller.output_parameters import OutputParams

for y in ("physical", "model"):
    p = OutputParams.paper(
        output_y=y, output_sign="lyapunov", K_hat0_scale=1.0, K_g0_scale=0.001, integral_start="trim"
    )
    d = build_output_design(p, check=False)
    print(y, "A_ref", np.round(np.sort_complex(np.linalg.eigvals(d.A_ref)), 3))
    for b in ("smooth", "dead-zone"):
        print("  ", b, np.round(hover_spectrum(d, p, b)[:4], 3))
    print("K_LQR\n", np.round(d.K_LQR, 2))
