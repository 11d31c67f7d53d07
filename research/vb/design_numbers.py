"""The design quantities of the extended preset quoted in docs/output-tracking-extended.md (section 2)."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[2] / "tests"))
from test_vb_extended import extended_params  # noqa: E402

from fmus.controller.design import lyapunov_residual  # noqa: E402
from fmus.controller.extended_design import build_design  # noqa: E402
from fmus.controller.output_design import riccati_residual  # noqa: E402

np.set_printoptions(precision=4, suppress=True, linewidth=140)
p = extended_params()
d = build_design(p)
Q, R = np.diag(p.Q_LQR), np.diag(p.R_LQR)
print("Q_LQR", p.Q_LQR, "R_LQR", p.R_LQR)
print("residual (11)", riccati_residual(d.A_tilde, d.B_tilde, Q, R, d.P_LQR))
print("residual (17)", lyapunov_residual(d.A_ref, d.P_y, np.diag(p.Q_y)))
print("residual (37)", lyapunov_residual(d.A_transient, d.P_transient, np.diag(p.Q_tilde_transient)))
print("residual (36)", d.residual_matching_e)
ev = np.linalg.eigvals(d.A_ref)
print("spectrum A~_ref", np.sort_complex(ev))
print("spectrum A~_transient", np.sort_complex(np.linalg.eigvals(d.A_transient)))
print("Re max ref %.4f, Re min ref %.4f, Re max transient %.4f" % (d.re_max_ref, d.re_min_ref, d.re_max_transient))
print("M~ condition %.4g, lmi max %.3g, min eig %.4f" % (d.M_condition, d.lmi_max, np.linalg.eigvalsh(d.M).min()))
print("max |K~_e| %.4g, ||K~_e||_F %.4g" % (np.abs(d.K_e).max(), np.linalg.norm(d.K_e)))
s = np.concatenate((np.logspace(-8, -1, 29), np.linspace(0.1, 1.0, 37)))
seg = [np.max(np.linalg.eigvals(d.A_ref + x * d.B_tilde @ d.K_e.T).real) for x in s]
print("segment K~_g = s K~_e, max Re over s in [1e-8, 1]: %.4f at s = %.3g" % (max(seg), s[int(np.argmax(seg))]))
print("K_LQR\n", d.K_LQR)
print(
    "||P~_tr B~|| %.4g, ||P_y B~|| %.4g"
    % (np.linalg.norm(d.P_transient @ d.B_tilde), np.linalg.norm(d.P_y @ d.B_tilde))
)
# the paper's design, for comparison: its least-squares K~_e and what it achieves
p0 = extended_params(
    design_model="paper",
    A_tilde_transient_source="parameter",
    **{f"Q_LQR[{i}]": v for i, v in zip(range(1, 10), [3e3, 6e3, 6e3, 8.0, 1.0, 5e4, 5e4, 5.0, 5.0], strict=True)},
    **{f"R_LQR[{i}]": 0.5 for i in (1, 2, 3)},
    **{f"Q_tilde_transient[{i}]": 1.0 for i in range(1, 10)},
    output_y="model",
    integral_start="trim",
)
d0 = build_design(p0)
print(
    "paper design: residual (36) %.3g, Re max(A~_ref + B~ K~_e^T) %.4g" % (d0.residual_matching_e, d0.re_max_achieved)
)
print("paper design: ||P~_tr B~|| %.4g" % np.linalg.norm(d0.P_transient @ d0.B_tilde))
