"""Parameters of the ``MRACController`` FMU: names, the paper's defaults, and the typed bundle the maths reads.

Naming scheme (every name is a flat FMI scalar a third-party tool can set):

- scalars by their paper name in ASCII: ``m``, ``I_y``, ``rho_hat``, ``C_la_hat`` (C_{l,alpha} hat), ``eps_X``;
- full matrices as 1-based structured names ``M[i,j]``, ``K_P_outer[i,j]``;
- diagonal matrices by their diagonal ``Gamma_g[k]``, ``Q[k]``, ``Gamma_inner[k]``;
- A_ref and A_transient through their gains (Sec IV.E): ``K_P_inner``, ``K_D_inner``, ``K_P_outer[i,j]``,
  ``K_D_outer[i,j]`` and ``K_P_transient_inner``, ..., ``K_D_transient_outer[i,j]``, so that
  A = blockdiag([[0, 1], [-K_P, -K_D]], [[0, I2], [-K_P, -K_D]]);
- choices as Enumerations (``law``, ``barrier``, ...), one description per item, see :data:`CHOICES`.

Defaults are Table 1 and the Appendix "State Tracking Simulation Parameters"; the values the paper does not
give (Q, Q_transient, K_hat(t0), K_g(t0), x_ref(t0)) are marked "choice" in their description.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .extended_specs import EXTENDED_SPECS
from .output_specs import OUTPUT_SPECS
from .specs import (
    CONTROL_UNITS,
    STATE_UNITS,
    Spec,
    Value,
    check_positive_diagonal,
    choice_specs,
    derived_unit,
    diagonal_weight_units,
    matrix_of,
    vector_of,
    weight_unit,
)
from .specs import matrix_specs as _matrix
from .specs import vector_specs as _vector

#: The state-tracking laws (Thms II.1, III.1) and the output-tracking laws (Thms II.2, III.2).
LAWS = ("mrac", "mrac-pp", "mrac-output", "mrac-pp-output")
#: The laws of :mod:`.output_tracking`.
OUTPUT_LAWS = ("mrac-output", "mrac-pp-output")

_CHOICE_TEXT = {
    "law": "adaptive law (Thms II.1, III.1, II.2, III.2)",
    "barrier": "barrier function of the prescribed performance (66)",
    "pp_gradient": "row eps^T [...] B of the prescribed-performance laws (29)-(30)",
    "K_g_structure": "structure of the gain K_g of (23), (30)",
    "x_ref0_source": "initial state x_ref(t0) of the reference model (3)",
}

#: Each choice's items (first = default) and one sentence per item: the items of its FMI Enumeration.
_ITEMS: dict[str, dict[str, str]] = {
    "law": {
        "mrac-pp": "MRAC with prescribed performance, Thm III.1 (laws 23, 29-30).",
        "mrac": "MRAC, Thm II.1 (laws 7-8).",
        "mrac-output": "Output-tracking MRAC, Thm II.2 (laws 14-16).",
        "mrac-pp-output": "Output-tracking MRAC with prescribed performance, Thm III.2 (laws 38-40).",
    },
    "barrier": {
        "joint": "One barrier (66) on e^T M e with level kappa_outer^2 + kappa_inner^2.",
        "split": "One barrier per loop: kappa_inner^2 - e_in^T M_in e_in and kappa_outer^2 - e_out^T M_out e_out.",
    },
    "pp_gradient": {
        "printed": "eps^T [P_transient - V_e h_e' M] B, as in (29)-(30).",
        "lyapunov": "(eps^T P_transient - V_e h_e' e^T M) B, the row that cancels the gain errors in dV/dt exactly.",
    },
    "K_g_structure": {
        "full": "K_g in R^(6x3), as in (23), (30).",
        "block": "K_g = blockdiag(2x1, 4x2).",
    },
    "x_ref0_source": {
        "plant": "x_ref(t0) = x_p(t0) (a choice: the paper gives none).",
        "parameter": "x_ref(t0) = x_ref0[1..6].",
    },
}

#: Choices and their allowed values (first = default).
CHOICES: dict[str, tuple[str, ...]] = {name: tuple(items) for name, items in _ITEMS.items()}

#: M of the Appendix (State Tracking Simulation Parameters).
M_PAPER = np.array(
    [
        [70.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [1.0, 3.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 3.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 6.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0, 0.0, 1.0],
    ]
)

#: Order of x_p = [theta, thetadot, x_A, z_A, xdot_A, zdot_A] (Sec IV.E).
STATE_NAMES = ("theta", "q", "x", "z", "vx", "vz")

_V2 = ("m/s", "m/s")  # ||v||^2
#: Units of pi_inner = [theta, thetadot, r_1, -Phi_inner] (10), Phi_inner = -l/2 ||v||^2 [1, alpha] (69), (70).
PI_INNER_UNITS = ("rad", "rad/s", "rad/s2", derived_unit(("m", *_V2)), derived_unit(("m", *_V2, "rad")))
#: Units of pi_outer = [x, z, xdot, zdot, r_2, r_3, -Phi_outer] (10), Phi_outer of (73)-(77).
PI_OUTER_UNITS = ("m", "m", "m/s", "m/s", "m/s2", "m/s2") + (
    derived_unit(_V2),
    derived_unit((*_V2, "rad")),
    derived_unit(_V2),
    derived_unit((*_V2, "rad")),
    "m/s2",
)


def rate_units(control_unit: str, regressor_units: tuple[str, ...]) -> list[str]:
    """Units of the diagonal of Gamma in dK/dt = -Gamma pi e^T P B (8), (29) for one column unit of K.

    K_i = [u]/[pi_i]; with P in s/([e_k][e_l]) and B in [e]/(s [u]), e^T P B has 1/[u], so
    Gamma_i = [u]^2/([pi_i]^2 s), which also makes tr(dK^T Gamma^-1 dK) of V have the unit s of e^T P e.
    """
    return [derived_unit((control_unit, control_unit), (u, u, "s")) for u in regressor_units]


def _specs() -> tuple[Spec, ...]:
    s = [
        Spec("m", 2.0, "kg", "mass m (Table 1, known)"),
        Spec("I_y", 0.08, "kg.m2", "moment of inertia I_y (Table 1, known)"),
        Spec("l", 0.5, "m", "propeller arm l (Table 1, known)"),
        Spec("g", 9.81, "m/s2", "gravitational acceleration g"),
        Spec("rho_hat", 1.0, "kg/m3", "estimated air density rho_hat (Table 1)"),
        Spec("S_hat", 0.5, "m2", "estimated wing area S_hat (Table 1)"),
        Spec("C_l0_hat", 0.010, "1", "estimated lift coefficient C_l,0 hat (Table 1)"),
        Spec("C_la_hat", 0.037, "1/rad", "estimated lift slope C_l,alpha hat (Table 1)"),
        Spec("C_d0_hat", 0.080, "1", "estimated drag coefficient C_d,0 hat (Table 1)"),
        Spec("C_da_hat", 0.106, "1/rad", "estimated drag slope C_d,alpha hat (Table 1)"),
        Spec("C_m0_hat", 0.020, "1", "estimated moment coefficient C_m,0 hat (Table 1)"),
        Spec("C_ma_hat", 0.000, "1/rad", "estimated moment slope C_m,alpha hat (Table 1)"),
        Spec("eps_X", 1.962, "N", "dead zone eps_X of the command pitch (58) (Table 1)"),
        Spec("eps_Z", 1.962, "N", "dead zone eps_Z of the command pitch (58) (Table 1)"),
        Spec("kappa_inner", 0.017, "1", "barrier size kappa_inner of (66) (Table 1); dimensionless, as e^T M e"),
        Spec("kappa_outer", 10.0, "1", "barrier size kappa_outer of (66) (Table 1); dimensionless, as e^T M e"),
        Spec("K_P_inner", 25.0, "1/s2", "K_P,inner of A_ref,inner (Sec IV.E, Appendix)"),
        Spec("K_D_inner", 4.0, "1/s", "K_D,inner of A_ref,inner (Sec IV.E, Appendix)"),
    ]
    s += _matrix("K_P_outer", 3.0 * np.eye(2), "1/s2", "K_P,outer of A_ref,outer (Appendix)")
    s += _matrix("K_D_outer", 2.0 * np.eye(2), "1/s", "K_D,outer of A_ref,outer (Appendix)")
    s += [
        Spec("K_P_transient_inner", 4.0e3, "1/s2", "K_P of A_transient,inner = [[0,1],[-K_P,-K_D]] (Appendix)"),
        Spec("K_D_transient_inner", 20.0, "1/s", "K_D of A_transient,inner (Appendix)"),
    ]
    s += _matrix("K_P_transient_outer", 1.0e3 * np.eye(2), "1/s2", "K_P of A_transient,outer (Appendix)")
    s += _matrix("K_D_transient_outer", 60.0 * np.eye(2), "1/s", "K_D of A_transient,outer (Appendix)")
    s += _matrix(
        "M",
        M_PAPER,
        weight_unit(STATE_UNITS),
        "constraint matrix M of (21), (22), (66) (Appendix); unit 1/([e_i][e_j]): e^T M e is dimensionless",
    )
    inner, outer = CONTROL_UNITS[0], CONTROL_UNITS[1]
    s += _vector(
        "Gamma_inner",
        [100.0] * 5,
        rate_units(inner, PI_INNER_UNITS),
        "diagonal of Gamma_inner of (8), (29), pi_inner = [theta, q, r_1, -Phi_inner]; unit [u_inner]^2/([pi_k]^2 s)",
    )
    s += _vector(
        "Gamma_outer",
        [50.0] * 11,
        rate_units(outer, PI_OUTER_UNITS),
        "diagonal of Gamma_outer of (8), (29), pi_outer = [x, z, vx, vz, r_2, r_3, -Phi]; "
        "unit [u_outer]^2/([pi_k]^2 s)",
    )
    s += _vector(
        "Gamma_g",
        [150.0, 150.0, 10.0, 10.0, 10.0, 10.0],
        "1",
        "diagonal of Gamma_g of (26), (30) (Appendix); unit 1 deliberately: one rate per row of e updates K_g's "
        "N.m column and its N columns, consistent only with a length scale between them that the paper leaves open "
        "(K_g_structure = 'block' would give [u]^2/([e_k]^2 s^2))",
    )
    weights = diagonal_weight_units(STATE_UNITS)
    s += _vector("Q", [1.0] * 6, weights, "diagonal of Q of (9) (choice: not given in the paper); unit 1/[e_k]^2")
    s += _vector(
        "Q_transient", [1.0] * 6, weights, "diagonal of Q_transient of (28) (choice: not given); unit 1/[e_k]^2"
    )
    s += [
        Spec("K_hat0_scale", 0.0, "1", "K_hat(t0) = K_hat0_scale * K_nominal (choice: 0, the paper gives none)"),
        Spec("K_g0_scale", 0.5, "1", "K_g(t0) = K_g0_scale * K_e (choice; must be != 0 and != 1)"),
        Spec("h_max_ctrl", 1.0e-3, "s", "largest RK4 substep of the adaptive gains inside a step"),
        Spec("matching_tol", 1.0e-8, "1", "largest relative residual accepted for matching (5), (6), (27)"),
    ]
    for k, (state, unit, v) in enumerate(zip(STATE_NAMES, STATE_UNITS, (math.pi / 2, 0, 0, 0, 0, 0), strict=True)):
        text = f"x_ref(t0) entry {k + 1} ({state}_ref) if x_ref0_source = 'parameter' (default: the paper's x_p(t0))"
        s.append(Spec(f"x_ref0[{k + 1}]", float(v), unit, text))
    s += choice_specs(_CHOICE_TEXT, _ITEMS)
    return tuple(s)


#: Every parameter of the controller, in declaration order: state tracking (Table 1), output tracking (Table 2),
#: then this project's extension of Sec V.B (:mod:`.extended_specs`).
SPECS: tuple[Spec, ...] = _specs() + OUTPUT_SPECS + EXTENDED_SPECS
_BY_NAME = {p.name: p for p in SPECS}


def default_values() -> dict[str, Value]:
    """Name -> default value of every parameter."""
    return {p.name: p.default for p in SPECS}


@dataclass(frozen=True)
class ControllerParams:
    """Typed parameters of the state-tracking controller (build with :meth:`from_values` or :meth:`paper`)."""

    m: float
    I_y: float
    l: float
    g: float
    rho_hat: float
    S_hat: float
    C_l0_hat: float
    C_la_hat: float
    C_d0_hat: float
    C_da_hat: float
    C_m0_hat: float
    C_ma_hat: float
    eps_X: float
    eps_Z: float
    kappa_inner: float
    kappa_outer: float
    K_P_inner: float
    K_D_inner: float
    K_P_outer: np.ndarray
    K_D_outer: np.ndarray
    K_P_transient_inner: float
    K_D_transient_inner: float
    K_P_transient_outer: np.ndarray
    K_D_transient_outer: np.ndarray
    M: np.ndarray
    Gamma_inner: np.ndarray
    Gamma_outer: np.ndarray
    Gamma_g: np.ndarray
    Q: np.ndarray
    Q_transient: np.ndarray
    K_hat0_scale: float
    K_g0_scale: float
    h_max_ctrl: float
    matching_tol: float
    x_ref0: np.ndarray
    law: str = "mrac-pp"
    barrier: str = "joint"
    pp_gradient: str = "printed"
    K_g_structure: str = "full"
    x_ref0_source: str = "plant"

    @classmethod
    def from_values(cls, values: Mapping[str, Value] | None = None) -> ControllerParams:
        """Build from flat FMI names (missing names take the paper's defaults); unknown names raise ValueError."""
        merged = default_values()
        for name, v in (values or {}).items():
            if name not in _BY_NAME:
                raise ValueError(f"{name} = {v!r}: not a parameter of the controller")
            merged[name] = v
        scalars = {
            f: float(merged[f])
            for f in (
                "m I_y l g rho_hat S_hat C_l0_hat C_la_hat C_d0_hat C_da_hat C_m0_hat C_ma_hat eps_X eps_Z "
                "kappa_inner kappa_outer K_P_inner K_D_inner K_P_transient_inner K_D_transient_inner "
                "K_hat0_scale K_g0_scale h_max_ctrl matching_tol"
            ).split()
        }
        strings = {name: str(merged[name]) for name in CHOICES}
        for name, allowed in CHOICES.items():
            if strings[name] not in allowed:
                raise ValueError(f"{name} = {strings[name]!r}: must be one of {', '.join(map(repr, allowed))}")
        return cls(
            **scalars,
            K_P_outer=matrix_of(merged, "K_P_outer", 2, 2),
            K_D_outer=matrix_of(merged, "K_D_outer", 2, 2),
            K_P_transient_outer=matrix_of(merged, "K_P_transient_outer", 2, 2),
            K_D_transient_outer=matrix_of(merged, "K_D_transient_outer", 2, 2),
            M=matrix_of(merged, "M", 6, 6),
            Gamma_inner=vector_of(merged, "Gamma_inner", 5),
            Gamma_outer=vector_of(merged, "Gamma_outer", 11),
            Gamma_g=vector_of(merged, "Gamma_g", 6),
            Q=vector_of(merged, "Q", 6),
            Q_transient=vector_of(merged, "Q_transient", 6),
            x_ref0=vector_of(merged, "x_ref0", 6),
            **strings,
        )

    @classmethod
    def paper(cls, **overrides: Value) -> ControllerParams:
        """The paper's values (Sec V.A), with flat-name overrides such as ``paper(law="mrac")``."""
        return cls.from_values(overrides)

    def validate(self) -> None:
        """Refuse non-physical scalars and non-positive rates (ValueError naming the parameter)."""
        positive = ("m", "I_y", "l", "g", "rho_hat", "S_hat", "eps_X", "eps_Z", "kappa_inner", "kappa_outer")
        for name in positive + ("h_max_ctrl", "matching_tol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} = {v!r}: must be finite and > 0")
        for name in ("Gamma_inner", "Gamma_outer", "Gamma_g", "Q", "Q_transient"):
            check_positive_diagonal(name, getattr(self, name))
