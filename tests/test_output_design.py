"""Design of the output-tracking laws (Thms II.2, III.2): (11), (17), (37), (33), (36), refusals, signs."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.linalg import expm

from fmus.controller.design import lmi_max_eig, lyapunov
from fmus.controller.output_design import augmented_matrices, build_output_design, output_matrix, riccati
from fmus.controller.output_laws import OutputLaws, unpack_output
from fmus.controller.output_parameters import OutputParams
from fmus.controller.output_specs import transient_matrix_paper
from fmus.controller.output_tracking import OutputTrackingController, integral_trim
from fmus.controller.reference_model import HeldInputStepper

HOVER = dict(x=0.0, z=0.0, vx=0.0, vz=0.0, theta=math.pi / 2, q=0.0)


@pytest.fixture(scope="module")
def design():
    return build_output_design(OutputParams.paper())


def test_augmented_system_12_has_the_papers_structure(design) -> None:
    A, B, C, B_ref = augmented_matrices(design.A_p, design.B_p, output_matrix(), np.eye(3))
    np.testing.assert_array_equal(A[:3, 3:], output_matrix())  # e_y,I' = C_p x_p + ...
    np.testing.assert_array_equal(B[:3], np.eye(3))  # ... + D_p u
    np.testing.assert_array_equal(B_ref[:3], -np.eye(3))  # ... - y_cmd
    np.testing.assert_array_equal(C[:, 3:], output_matrix())
    np.testing.assert_array_equal(output_matrix() @ np.arange(6.0), [0.0, 2.0, 3.0])  # theta, x_A, z_A


def test_riccati_11_residual_and_stabilizing(design) -> None:
    assert design.residual_riccati < 1e-10
    P = design.P_LQR
    np.testing.assert_allclose(P, P.T, atol=0)
    assert np.min(np.linalg.eigvalsh(P)) > 0.0
    np.testing.assert_allclose(design.K_LQR, np.linalg.solve(0.5 * np.eye(3), design.B_tilde.T @ P), rtol=1e-12)
    assert design.re_max_ref < 0.0
    # scalar check of riccati(): a' = a + u, Q = q, R = r -> p = r (a + sqrt(a^2 + q/r))
    a, q, r = 0.3, 2.0, 0.5
    p = riccati(np.array([[a]]), np.array([[1.0]]), np.array([[q]]), np.array([[r]]))
    assert p[0, 0] == pytest.approx(r * (a + math.sqrt(a * a + q / r)), rel=1e-12)


def test_lyapunov_17_and_37_residuals(design) -> None:
    assert design.residual_lyapunov_y < 1e-10
    assert design.residual_lyapunov_transient < 1e-10
    np.testing.assert_allclose(design.A_transient, transient_matrix_paper())
    eig = np.sort(np.linalg.eigvals(design.A_transient).real)
    assert eig[0] == pytest.approx(-1e4) and design.re_max_transient == pytest.approx(-250 + math.sqrt(12500), rel=1e-9)
    assert design.re_max_transient < design.re_min_ref  # Thm III.2's rate condition holds as printed


def _certified_bound(A: np.ndarray, Z1: np.ndarray, Z3: np.ndarray, margin: float = 1e-6) -> float:
    """Weak duality for min t s.t. I <= M <= t I, A^T M + M A <= -margin I, written out here on its own:
    Z1, Z3 >= 0 and Z2 = Z1 - (A Z3 + Z3 A^T) >= 0 give t* >= (tr Z1 + margin tr Z3) / tr Z2."""
    Z2 = Z1 - (A @ Z3 + Z3 @ A.T)
    for Z in (Z1, 0.5 * (Z2 + Z2.T), Z3):
        assert np.linalg.eigvalsh(Z)[0] >= 0.0  # dual feasible, exactly (not to a solver's tolerance)
    return float((np.trace(Z1) + margin * np.trace(Z3)) / np.trace(Z2))


def test_lmi_33_solution_is_verified_and_of_smallest_condition(design) -> None:
    """The shipped M~ satisfies (33) and M~ >= I, and the dual certificate shipped with it proves that no
    M~ >= I satisfying (33) has a condition number below 1 - 1e-5 of its own: optimality by a residual
    of duality that no solver status can break."""
    from fmus.controller import published

    M = design.M
    assert design.M_origin == "shipped:output-tracking/literal+reproduction"
    np.testing.assert_array_equal(M, M.T)
    eig = np.linalg.eigvalsh(M)
    assert eig[0] >= 1.0 - 1e-9  # the normalization M~ >= I
    assert lmi_max_eig(design.A_ref, M) <= -0.5e-6  # (33) holds, strictly by the margin
    assert design.M_condition == pytest.approx(eig[-1] / eig[0], rel=1e-12)
    entry = published.find(design.A_ref)
    bound = _certified_bound(design.A_ref, entry.Z1, entry.Z3)
    assert bound <= design.M_condition <= bound * (1.0 + 1e-5)
    assert design.M_condition == pytest.approx(389.5393512, rel=1e-9)  # docs/output-tracking.md


def test_a_fresh_lmi_solve_reaches_the_shipped_optimum(design) -> None:
    """t* is unique though M~ is not: a solve today (whatever the solver build) certifies the same optimal
    condition number to 1e-5, by its own dual certificate, and its M~ satisfies (33)."""
    pytest.importorskip("cvxpy")
    from fmus.controller.lmi import solve_lmi

    sol = solve_lmi(design.A_ref)
    bound = _certified_bound(design.A_ref, sol.Z1, sol.Z3)
    assert bound <= sol.condition <= bound * (1.0 + 1e-5)
    assert sol.condition == pytest.approx(design.M_condition, rel=1e-5)
    assert lmi_max_eig(design.A_ref, sol.M) <= 0.0


def test_shipped_m_tilde_refuses_what_fails_its_checks(design) -> None:
    """A shipped entry that does not verify against the design's A~_ref is refused, naming the check."""
    from dataclasses import replace

    from fmus.controller import published

    entry = published.find(design.A_ref)
    extended = next(d for d in published.load() if d.name.endswith("extended"))
    cases = {
        "smallest eigenvalue of M~": replace(entry, matrices={**entry.matrices, "M": 0.5 * entry.M}),
        "not dual feasible": replace(entry, Z1=extended.Z1, Z3=extended.Z3),
        "exceeds the certified lower bound": replace(entry, Z1=entry.Z1 + 1e-3 * np.eye(9)),  # feasible, weak
        "not symmetric": replace(entry, matrices={**entry.matrices, "M": entry.M + np.triu(np.full((9, 9), 1e-12), 1)}),
    }
    for text, bad in cases.items():
        with pytest.raises(ValueError, match=re.escape(text)):
            published.shipped_solution(design.A_ref, (bad,))
    assert published.shipped_solution(design.A_ref + 1e-3, (entry,)) is None  # another design: no match


def test_a_published_design_takes_the_shipped_bits_of_every_solved_matrix(design) -> None:
    """Each solved matrix of the paper's design is the shipped one (same bits on every machine), and each is
    the solution of its equation: the shipped data cannot smuggle in another design."""
    from fmus.controller import published

    entry = published.find(design.A_ref)
    for name in published.SOLVED:
        assert getattr(design, name) is entry.matrices[name], name
    assert design.residual_riccati < 1e-10 and design.residual_lyapunov_y < 1e-10
    assert design.residual_lyapunov_transient < 1e-10
    changed = build_output_design(OutputParams.from_values({"Q_LQR[1]": 3.3e3}))  # another design: computed
    assert not any(getattr(changed, n) is entry.matrices[n] for n in ("P_LQR", "K_LQR", "A_ref", "P_y"))


def test_the_shipped_designs_need_no_cvxpy(monkeypatch) -> None:
    """Without cvxpy the published design still builds (shipped M~); a changed design asks for cvxpy."""
    import sys

    monkeypatch.setitem(sys.modules, "cvxpy", None)  # import cvxpy raises ImportError
    assert build_output_design(OutputParams.paper()).M_origin.startswith("shipped:")
    changed = OutputParams.from_values({"Q_LQR[1]": 6e3})
    with pytest.raises(ValueError, match="needs cvxpy"):
        build_output_design(changed)


def test_matching_36_has_no_exact_solution_and_is_solved_by_least_squares(design) -> None:
    assert design.residual_matching_e == pytest.approx(0.732, abs=1e-3)  # docs/design.md section 2: 73 %
    delta = design.A_transient - design.A_ref
    achieved = design.B_tilde @ design.K_e.T
    # least squares: the residual is orthogonal to the range of B~
    np.testing.assert_allclose(design.B_tilde.T @ (delta - achieved), 0.0, atol=1e-8 * np.linalg.norm(delta))
    assert design.re_max_achieved < 0.0 and design.re_max_achieved != pytest.approx(design.re_max_transient)


def test_reference_model_13_against_its_closed_form(design) -> None:
    """x~_ref(t) = e^{A t} x0 + A^-1 (e^{A t} - I) B~_ref y_cmd for y_cmd held, over 200 exact steps."""
    A, B = design.A_ref, design.B_tilde_ref
    x0 = np.concatenate((np.zeros(3), [math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0]))
    y = np.array([math.pi / 2, 1.0, -4.0])
    stepper, x, h = HeldInputStepper(A, B), x0.copy(), 0.01
    for _ in range(200):
        x = stepper.step(x, h, y)
    E = expm(A * 2.0)
    closed = E @ x0 + np.linalg.solve(A, (E - np.eye(9)) @ B @ y)
    np.testing.assert_allclose(x, closed, rtol=1e-9, atol=1e-11)
    # its equilibrium tracks the command: C~ x~_ref -> y_cmd (integral action of (12))
    x_inf = -np.linalg.solve(A, B @ y)
    np.testing.assert_allclose(np.hstack((np.zeros((3, 3)), design.C_p)) @ x_inf, y, atol=1e-12)


def test_trim_silences_the_baseline_at_t0(design) -> None:
    x_p = np.array([math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
    e_I = integral_trim(design.K_LQR, x_p)
    np.testing.assert_allclose(design.K_LQR @ np.concatenate((e_I, x_p)), 0.0, atol=1e-12)
    ctrl = OutputTrackingController(OutputParams.paper(integral_start="trim", K_hat0_scale=1.0))
    out = ctrl.outputs(0.0, HOVER, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert out["u_inner"] == pytest.approx(0.0, abs=1e-12) and out["u_outer_2"] == pytest.approx(-2.0 * 9.81)
    assert out["theta_cmd"] == pytest.approx(math.pi / 2)  # F_Z = m g: branch 5 of (58)
    literal = OutputTrackingController(OutputParams.paper()).outputs(0.0, HOVER, (0.0,) * 6)
    assert literal["u_inner"] == pytest.approx(-design.K_LQR[0, 3] * math.pi / 2)  # -11.65 N m at t0
    assert literal["u_inner"] == pytest.approx(-11.65, abs=0.01)


@pytest.mark.parametrize("sign", ["lyapunov", "printed"])
def test_sign_of_16_from_the_lyapunov_derivative(design, sign: str) -> None:
    """dV/dt = -e~^T Q_y e~ for V = e~^T P_y e~ + tr(dK^T Gamma^-1 dK) only with the minus sign.

    docs/design.md section 5.3.
    """
    p = OutputParams.paper(law="mrac-output", output_sign=sign)
    laws = OutputLaws(design, p)
    rng = np.random.default_rng(7)
    e, pi, dK = rng.normal(size=9), rng.normal(size=10), rng.normal(size=(10, 3))
    e_dot = design.A_ref @ e + design.B_tilde @ (dK.T @ pi)
    K_dot, _ = unpack_output(laws.rates(np.zeros(57), e, e, pi))
    V_dot = 2.0 * e @ design.P_y @ e_dot + 2.0 * np.sum(dK * (K_dot / p.Gamma_tilde[:, None]))
    expected = -e @ np.diag(p.Q_y) @ e
    if sign == "lyapunov":
        assert V_dot == pytest.approx(expected, rel=1e-9)
    else:
        assert abs(V_dot - expected) > 1.0  # the cross term is doubled, not cancelled
        assert V_dot - expected == pytest.approx(4.0 * e @ design.P_y @ design.B_tilde @ (dK.T @ pi), rel=1e-9)


def test_model_output_integrates_the_feedthrough_exactly() -> None:
    """'model' y: e_y,I = s + D_p B_p^+ (x_p - x_p(t0)) and B_p^+ x_p' = [I_y q', m xdd, m zdd] (B_p^+ A_p = 0)."""
    ctrl = OutputTrackingController(OutputParams.paper(output_y="model"))
    d = ctrl.design
    np.testing.assert_allclose(np.linalg.pinv(d.B_p) @ d.A_p, 0.0, atol=1e-15)
    x_p0 = np.array([math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
    ctrl.start(0.0, HOVER)
    x_p = x_p0 + np.array([0.1, 0.5, 1.0, -2.0, 3.0, -4.0])
    np.testing.assert_allclose(ctrl.augmented(x_p)[:3], [0.08 * 0.5, 2.0 * 3.0, 2.0 * -4.0], rtol=1e-12)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"D_p[1,1]": 0.0, "D_p[2,2]": 0.0, "D_p[3,3]": 0.0}, "D_p = 0"),
        ({"A_tilde_transient[1,1]": 1.0}, "A_tilde_transient: Re lambda_max"),
        ({"A_tilde_transient[5,4]": -1.0, "A_tilde_transient[5,5]": -0.1}, "Re lambda_max(A_tilde_transient)"),
        ({"K_g0_scale": 0.0}, "K_g(t0) != 0"),
        ({"K_g0_scale": 1.0}, "K_g(t0) != K_e"),
        ({"M_tilde_source": "parameter"}, "M_tilde: smallest eigenvalue"),
        ({"kappa": -1.0}, "kappa = -1.0"),
        ({"Gamma_tilde[4]": 0.0}, "Gamma_tilde[4] = 0.0"),
        ({"R_LQR[2]": -0.5}, "R_LQR[2] = -0.5"),
        ({"output_y": "measured"}, "output_y = 'measured'"),
    ],
)
def test_hypotheses_of_thm_iii2_are_refused_with_their_names(values: dict, message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        OutputTrackingController(OutputParams.paper(**values))


def test_m_tilde_parameter_violating_33_is_refused(design) -> None:
    bad = {f"M_tilde[{i + 1},{j + 1}]": float(i == j) for i in range(9) for j in range(9)}  # I: not a solution
    assert lmi_max_eig(design.A_ref, np.eye(9)) > 0.0
    with pytest.raises(ValueError, match=r"LMI \(33\) requires <= 0"):
        OutputTrackingController(OutputParams.paper(M_tilde_source="parameter", **bad))
    good = {f"M_tilde[{i + 1},{j + 1}]": float(design.M[i, j]) for i in range(9) for j in range(9)}
    ctrl = OutputTrackingController(OutputParams.paper(M_tilde_source="parameter", **good))
    np.testing.assert_array_equal(ctrl.design.M, design.M)


def test_initial_error_outside_the_constraint_set_is_refused() -> None:
    far = {"x_ref0_source": "parameter", "x_ref0[1]": math.pi / 2, "x_ref0[4]": -3.0}  # z_ref(t0) 3 m off
    ctrl = OutputTrackingController(OutputParams.paper(**far))
    with pytest.raises(ValueError, match=r"e~\(t0\): e~\^T M~ e~ = .* >= kappa\^2"):
        ctrl.start(0.0, HOVER)


def test_gains_p_transient_and_lyapunov_use_the_papers_rates() -> None:
    p = OutputParams.paper()
    np.testing.assert_allclose(p.Gamma_tilde, [1e4, 50, 50, 4e4, 4e4, 6e4, 6e4, 7e4, 7e4, 1e5])
    np.testing.assert_allclose(p.Gamma_tilde_g, [1.0, 160.0, 160.0, 5e5, 5e4, 5e5, 8e5, 5e4, 5e4])
    assert p.kappa**2 == pytest.approx(35.0)
    P = lyapunov(p.A_tilde_transient, np.diag(p.Q_tilde_transient))
    assert np.min(np.linalg.eigvalsh(P)) > 0.0


@pytest.mark.parametrize(
    ("output_y", "branch", "re_max"),
    [
        ("model", "smooth", 5.651),
        ("model", "dead-zone", 0.0),
        ("physical", "smooth", 6.192),
        ("physical", "dead-zone", 2.239),
    ],
)
def test_hover_linearization_explains_the_climb_failure(output_y: str, branch: str, re_max: float) -> None:
    """Smooth branch of (58) unstable for both readings of y; the dead zone keeps hover neutral with 'model' y."""
    from cosim.paper.linearization import hover_spectrum

    p = OutputParams.paper(output_y=output_y, M_tilde_source="parameter", law="mrac-output")
    ev = hover_spectrum(build_output_design(p), p, branch)
    assert ev[0].real == pytest.approx(re_max, abs=2e-3)
