"""The design quantities of docs/output-tracking-extended.md: the table of section 2.5 and the norms of 2.4 and 4.

For the extended preset's design and the paper's (reproduction preset), both built as the controller builds them
(``build_design``, M~ the shipped one of the published designs, docs/dependencies.md): the relative residuals of
(11), (17), (37), (36), the spectra of A~_ref and A~_transient, what K~_e achieves, M~ of the LMI (33), the
paper's loop at hover (hand-written linearization, cosim/paper/linearization.py), the K~_g segment, and
||P~_tr B~|| with Q~_transient = I (section 2.4) and with ``transient-shifted-lqr`` reverted (section 4).
The extended loop's rows of the table are tests (tests/test_vb_extended.py), not printed here.

python research/vb/design_numbers.py      (about 2 s)
"""

from __future__ import annotations

import numpy as np

from cosim import paper
from cosim.paper.linearization import hover_spectrum
from fmus.controller.extended_design import build_design
from fmus.controller.output_design import OutputTrackingDesign
from fmus.controller.output_parameters import OutputParams

SCENARIO = paper.get("output-tracking")
#: K~_g frozen at s K~_e: s over [1e-8, 1] (section 2.5, last row).
SEGMENT = np.concatenate((np.logspace(-8, -1, 29), np.linspace(0.1, 1.0, 37)))


def preset_params(preset: str, without: tuple[str, ...] = (), **overrides: float | str) -> OutputParams:
    """The controller's parameters of MRAC-PP (Thm III.2) under ``preset`` minus ``without``, plus overrides."""
    values = SCENARIO.parameters(preset, "mrac-pp-output", without)
    ctrl = {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("controller.")}
    return OutputParams.from_values({**ctrl, **overrides})


def spectrum(A: np.ndarray) -> str:
    """Eigenvalues of ``A`` sorted by real part, two decimals."""
    return "  ".join(f"{e.real:.2f}{e.imag:+.2f}i" for e in np.sort_complex(np.linalg.eigvals(A)))


def p_tr_b(d: OutputTrackingDesign) -> float:
    """||P~_transient B~|| (Frobenius): the rates of (39), (40) scale with it (section 2.4)."""
    return float(np.linalg.norm(d.P_transient @ d.B_tilde))


def table(name: str, p: OutputParams) -> OutputTrackingDesign:
    """Print the section 2.5 column of one design and return the design."""
    d = build_design(p)
    r = d.report()
    print(f"== {name} (M~ from {d.M_origin})")
    print(f"Riccati (11) {r['residual_riccati']:.2g}, Lyapunov (17) {r['residual_lyapunov_y']:.2g}, (37) ", end="")
    print(f"{r['residual_lyapunov_transient']:.2g}, matching (36) {r['residual_matching_e']:.2g} (relative)")
    print(f"A~_ref:        {spectrum(d.A_ref)}")
    print(f"A~_transient:  {spectrum(d.A_transient)}")
    print(f"Re max(A~_tr) {r['re_max_transient']:.2f} < Re min(A~_ref) {r['re_min_ref']:.2f}")
    print(f"A~_ref + B~ K~_e^T: Re max {r['re_max_achieved']:.3g}; max |K~_e| {np.abs(d.K_e).max():.3g}")
    print(f"M~: condition {r['M_condition']:.4g}, max eig of (33) {r['lmi_max']:.2g}")
    dp = d.B_tilde[:3]  # B~ = [D_p; B_p] (12)
    print("D_p != 0: " + ", ".join(f"D_p[{i + 1},{j + 1}] = {dp[i, j]:.4g}" for i, j in np.argwhere(dp != 0)))
    seg = [np.max(np.linalg.eigvals(d.A_ref + s * d.B_tilde @ d.K_e.T).real) for s in SEGMENT]
    print(f"A~_ref + s B~ K~_e^T, s in [1e-8, 1]: max Re {max(seg):.2f}")
    print(f"||P~_tr B~|| {p_tr_b(d):.3g}, ||P_y B~|| {np.linalg.norm(d.P_y @ d.B_tilde):.3g}")
    return d


def main() -> None:
    """Print both columns of the table of section 2.5, then the norms sections 2.4 and 4 quote."""
    table("extended preset", preset_params("extended"))
    paper_p = preset_params("reproduction")
    paper_d = table("paper's design (reproduction preset)", paper_p)
    for branch in ("smooth", "dead-zone"):
        ev = hover_spectrum(paper_d, paper_p, branch)
        print(f"paper's loop at hover, {branch} (58): " + "  ".join(f"{e.real:.3f}{e.imag:+.3f}i" for e in ev[:3]))
    q_tr = {f"Q_tilde_transient[{i}]": 1.0 for i in range(1, 10)}
    print(f"== extended, Q~_transient = I: ||P~_tr B~|| {p_tr_b(build_design(preset_params('extended', **q_tr))):.3g}")
    d = build_design(preset_params("extended", ("transient-shifted-lqr",)))
    print(
        f"== extended without transient-shifted-lqr: (36) {d.residual_matching_e:.3g}, max |K~_e| "
        f"{np.abs(d.K_e).max():.2g}, A~_ref + B~ K~_e^T Re max {d.re_max_achieved:.2g}, ||P~_tr B~|| {p_tr_b(d):.3g}"
    )


if __name__ == "__main__":
    main()
