"""Sec V.B, this project's extension (preset ``extended``): Thm III.2 on a design model with the thrust direction.

What is asserted: the hypotheses of Thm III.2 for the extended design (residuals of (11), (17), (37), exact (36),
the eigenvalue conditions, M~ of (33)); that the whole loop linearized at hover (plant (42)-(47), allocator
(62)-(64), the controller's own (14)/(38), (55), (56), (58), (60)) is the design's A~_ref with K~_g = 0 and its
A~_transient with K~_g = K~_e; and a short in-process run through the climb of (67). The full 95 s run is
`tailsitter simulate --scenario output-tracking --preset extended --engine inprocess`
(docs/output-tracking-extended.md).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim import paper as scenarios
from cosim import runner
from cosim.paper import figures
from cosim.paper.linearization import hover_spectrum
from cosim.paper.loop_linearization import FrozenLoop, loop_state, spectrum
from cosim.paper.metrics import OUTPUT_ERROR_COLUMNS, compute_metrics
from cosim.paper.scenario import title_note
from fmus.controller.design import lyapunov_residual, max_real_eig
from fmus.controller.extended_design import (
    HOVER_TRIM,
    build_design,
    chain_weights,
    shifted_lqr_gain,
    thrust_coupled_matrices,
)
from fmus.controller.output_design import build_output_design, riccati_residual
from fmus.controller.output_laws import N_K
from fmus.controller.output_parameters import OutputParams
from fmus.controller.output_tracking import OutputTrackingController
from fmus.controller.ports import PARAMETERS
from fmus.plant.dynamics import PlantParameters

SCENARIO = scenarios.get("output-tracking")
HOVER = {"x": 0.0, "z": 0.0, "vx": 0.0, "vz": 0.0, "theta": math.pi / 2, "q": 0.0}
#: Loop state order [x, z, vx, vz, theta, q, s_theta, s_x, s_z] -> design order [s (3), theta, q, x, z, xdot, zdot].
TO_AUGMENTED = [6, 7, 8, 4, 5, 0, 1, 2, 3]


def extended_params(law: str = "mrac-pp-output", **overrides: float | str) -> OutputParams:
    """The controller's parameters under the extended preset (what the scenario sets), plus overrides."""
    values = SCENARIO.parameters("extended", law)
    ctrl = {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("controller.")}
    return OutputParams.from_values({**ctrl, **overrides})


@pytest.fixture(scope="module")
def design():
    return build_design(extended_params())


def test_extended_preset_is_labelled_as_an_extension() -> None:
    run = runner.prepare(scenario="output-tracking", law="mrac-pp-output", preset="extended", stop_time=1.0)
    assert "(extended)" in run.label
    assert "extension of the paper, not a reproduction" in SCENARIO.extension_note
    # the figures of an extended run say so in their titles; the paper's presets keep "Paper Fig. N"
    assert figures._title(11, "Trajectory", title_note("extended")).startswith(
        "Fig. 11 as in the paper, preset extended (this project's extension, not a reproduction)"
    )
    assert figures._title(11, "Trajectory", title_note("reproduction")) == "Paper Fig. 11: Trajectory"
    names = [d.name for d in run.deviations]
    assert "design-thrust-coupled" in names and "output-y-model" not in names
    with pytest.raises(Exception, match="no deviation 'output-y-model'"):
        SCENARIO.active_deviations("extended", ("output-y-model",))


def test_the_design_model_is_the_hover_linearization_with_the_feedthrough_of_58(design) -> None:
    A_p, B_p, D_p = thrust_coupled_matrices(2.0, 0.08, 9.81)
    assert A_p[4, 0] == -9.81 and not np.any(B_p[:, 1])  # x'' = -g (theta - pi/2); u_outer,1 acts on no state
    assert D_p[0, 1] == pytest.approx(1.0 / (2.0 * 9.81)) and np.count_nonzero(D_p) == 1  # D_p != 0 (Thm III.2)
    np.testing.assert_array_equal(design.x_trim, HOVER_TRIM)
    assert design.theta_reference == 0.0


def test_thm_iii2_hypotheses_hold_for_the_extended_design(design) -> None:
    d, p = design, extended_params()
    Q, R = np.diag(p.Q_LQR), np.diag(p.R_LQR)
    assert riccati_residual(d.A_tilde, d.B_tilde, Q, R, d.P_LQR) < 1e-10  # (11)
    assert np.all(np.linalg.eigvalsh(d.P_LQR) > 0)
    assert lyapunov_residual(d.A_ref, d.P_y, np.diag(p.Q_y)) < 1e-10  # (17)
    assert lyapunov_residual(d.A_transient, d.P_transient, np.diag(p.Q_tilde_transient)) < 1e-8  # (37)
    assert np.all(np.linalg.eigvalsh(d.P_transient) > 0)
    # (36) holds exactly: A~_transient = A~_ref + B~ K~_e^T
    gap = d.A_ref + d.B_tilde @ d.K_e.T - d.A_transient
    assert np.linalg.norm(gap) < 1e-10 * np.linalg.norm(d.A_transient - d.A_ref)
    assert d.residual_matching_e < 1e-12
    # Re lambda_max(A~_transient) < -1.1 |Re lambda_min(A~_ref)| <= Re lambda_min(A~_ref) < Re lambda_max(A~_ref) < 0
    assert d.re_max_ref < 0.0
    assert d.re_max_transient < -1.1 * abs(d.re_min_ref) < d.re_min_ref
    # M~ of (33): symmetric positive definite, >= I, A~_ref^T M~ + M~ A~_ref <= 0
    assert np.allclose(d.M, d.M.T) and np.min(np.linalg.eigvalsh(d.M)) >= 1.0 - 1e-6
    assert d.lmi_max <= 0.0
    K_g0 = p.common.K_g0_scale * d.K_e
    assert np.linalg.norm(K_g0) > 0.0 and np.linalg.norm(K_g0 - d.K_e) > 0.0


def test_shifted_lqr_has_its_prescribed_degree_of_stability(design) -> None:
    d, p = design, extended_params()
    shift = 1.1 * abs(d.re_min_ref)
    K_s = shifted_lqr_gain(d.A_tilde, d.B_tilde, np.diag(p.Q_LQR), np.diag(p.R_LQR), shift)
    np.testing.assert_allclose(d.A_tilde - d.B_tilde @ K_s, d.A_transient, atol=1e-9)
    assert max_real_eig(d.A_transient) < -shift


def test_chain_weights_place_the_predicted_spectrum(design) -> None:
    """Each chain at (s + 2)^n (module text of chain_weights): the z chain exactly, the others close."""
    ev = np.linalg.eigvals(design.A_ref)
    assert -2.45 < ev.real.min() and ev.real.max() < -1.6
    # the z chain (s_z, z, zdot) is decoupled and exactly (s + 2)^3
    z = [2, 6, 8]
    np.testing.assert_allclose(np.poly(design.A_ref[np.ix_(z, z)]), np.poly([-2.0] * 3), atol=1e-8)
    q, r = chain_weights(2.0, 2.0, 0.08, 9.81)
    assert np.all(q > 0) and np.all(r > 0)
    # along the whole segment K~_g = s K~_e, s in [0, 1], the frozen design loop stays Hurwitz
    for s in np.concatenate((np.logspace(-8, -1, 15), np.linspace(0.1, 1.0, 10))):
        assert max_real_eig(design.A_ref + s * design.B_tilde @ design.K_e.T) < -0.5


def _hover_loop(p: OutputParams, K_g: str) -> tuple[FrozenLoop, OutputTrackingController]:
    c = OutputTrackingController(p)
    c.start(0.0, HOVER)
    k = c.k.copy()
    k[N_K:] = 0.0 if K_g == "zero" else c.design.K_e.ravel()
    c.k = k
    return FrozenLoop(c, PlantParameters.table2()), c


def test_the_loop_linearized_at_hover_is_the_design_a_ref(design) -> None:
    """Plant (42)-(47) + allocator (62)-(64) + the controller, differentiated at hover with K~_g = 0 and K~ at its
    nominal value (the weight held: the equilibrium the design linearizes; the preset starts from K~ = 0), on the
    smooth branch of (58) (the zero-thrust reading of its dead zone puts hover there)."""
    loop, c = _hover_loop(extended_params(K_hat0_scale=1.0, pitch_dead_zone="zero-thrust"), "zero")
    J = loop.jacobian(loop_state(HOVER, c.s))
    J_design = J[np.ix_(TO_AUGMENTED, TO_AUGMENTED)]
    np.testing.assert_allclose(J_design, design.A_ref, atol=1e-5 * np.abs(design.A_ref).max())
    # the spectra agree too; the z chain's triple eigenvalue at -2 moves by (difference error)^(1/3)
    np.testing.assert_allclose(
        np.sort_complex(spectrum(J)), np.sort_complex(np.linalg.eigvals(design.A_ref)), atol=1e-2
    )


def test_the_loop_with_k_g_at_k_e_is_the_design_a_transient(design) -> None:
    loop, c = _hover_loop(extended_params(K_hat0_scale=1.0, pitch_dead_zone="zero-thrust"), "K_e")
    J = loop.jacobian(loop_state(HOVER, c.s))[np.ix_(TO_AUGMENTED, TO_AUGMENTED)]
    np.testing.assert_allclose(J, design.A_transient, atol=1e-5 * np.abs(design.A_transient).max())
    assert max_real_eig(J) < design.re_min_ref


def test_inside_the_printed_dead_zone_of_58_the_extended_hover_is_neutral_not_unstable(design) -> None:
    """The preset keeps (58) as printed: at hover theta_cmd = pi/2, the feedthrough D_p of the design vanishes and
    s_theta is a free integrator (eigenvalue 0); every other mode is the design's loop without D_p, all stable."""
    loop, c = _hover_loop(extended_params(K_hat0_scale=1.0), "zero")
    ev = spectrum(loop.jacobian(loop_state(HOVER, c.s)))
    B_dead = design.B_tilde.copy()
    B_dead[:3] = 0.0  # no D_p: u_outer,1 does not reach theta_cmd inside the dead zone
    expected = np.linalg.eigvals(design.A_tilde - B_dead @ design.K_LQR)
    np.testing.assert_allclose(np.sort_complex(ev), np.sort_complex(expected), atol=1e-2)
    assert abs(ev[0]) < 1e-6 and ev[1].real < -1.7


def test_the_same_loop_linearization_reproduces_the_papers_unstable_hover() -> None:
    """Cross-check with cosim.linearization (written by hand): the paper's design on the smooth branch of (58)."""
    values = dict(output_sign="lyapunov", K_hat0_scale=1.0, K_g0_scale=0.001, output_y="model", integral_start="trim")
    p = OutputParams.paper(**values, pitch_dead_zone="zero-thrust")  # hover on the smooth branch of (58)
    loop, c = _hover_loop(p, "zero")
    ev = spectrum(loop.jacobian(loop_state(HOVER, c.s)))
    p_hand = OutputParams.paper(**values)
    expected = hover_spectrum(build_output_design(p_hand), p_hand, "smooth")
    np.testing.assert_allclose(np.sort_complex(ev), np.sort_complex(expected), atol=1e-4)
    assert ev[0].real == pytest.approx(5.651, abs=2e-3)


def test_new_parameters_are_fmu_parameters_with_the_papers_defaults() -> None:
    ports = {p.name: p for p in PARAMETERS}
    for name, default in (
        ("design_model", "paper"),
        ("A_tilde_transient_source", "parameter"),
        ("pitch_dead_zone", "printed"),
    ):
        assert ports[name].start == default
    p = OutputParams.paper()
    assert build_design(p, check=False).theta_reference is None
    np.testing.assert_array_equal(build_design(p, check=False).x_trim, np.zeros(6))


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("design_model", "coupled", "design_model = 'coupled': must be one of 'paper', 'thrust-coupled'"),
        ("pitch_dead_zone", "none", "pitch_dead_zone = 'none': must be one of"),
        ("transient_shift", 0.9, "transient_shift = 0.9: must be finite and > 1"),
    ],
)
def test_bad_extension_parameters_are_refused_by_name(name: str, value: float | str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        OutputParams.paper(**{name: value})


@pytest.fixture(scope="module")
def climb_run():
    run = runner.prepare(scenario="output-tracking", law="mrac-pp-output", preset="extended", stop_time=16.0)
    results = runner.simulate(run, Path("unused"), engine="inprocess")
    return results, compute_metrics(results, OUTPUT_ERROR_COLUMNS, step=run.step)


def test_extended_preset_holds_the_bound_through_the_climb(climb_run) -> None:
    """(67): hover, then the 4 m step of z_user at t = 10 s; the reproduction preset leaves its bound at 11.5 s.

    K~(t0) = 0 as the text on Fig. 14 says: the vehicle sags while (39) learns the weight, then hovers and climbs.
    """
    r, m = climb_run
    assert r.completed and r.time[-1] == pytest.approx(16.0)
    assert m["bound_violated"] is False and m["bound_ratio_max"] < 0.05  # measured 0.0256 (at t = 0.16 s)
    assert np.max(r["plant.z"]) < 0.2  # the sag while the weight is learned (measured 0.134 m)
    k5 = int(np.searchsorted(r.time, 5.0))
    assert r["controller.F_Z"][k5] == pytest.approx(2.0 * 9.81, rel=1e-3)  # the weight is held by t = 5 s
    assert r["plant.z"][-1] == pytest.approx(-4.0, abs=0.05)  # climbed to z_user = -4 m
    assert np.max(np.abs(r["plant.x"])) < 0.02  # and did not drift along X
    assert m["peak_thrust"] < 40.0  # the paper's bound on the thrust
    # after the start, the vehicle follows the reference model (13) closely in every component of e~
    e = np.column_stack([r[c] for c in OUTPUT_ERROR_COLUMNS])
    after = r.time >= 5.0
    assert np.max(np.abs(e[after])) < 0.15  # measured 0.086 (the z integral, from the sag)
