"""FMI interface of ``MRACController``: inputs, outputs and every parameter of :mod:`.parameters`."""

from __future__ import annotations

from ..common.controller_ports import CONTROLLER_INPUTS
from ..common.ports import Port, choice_parameter, real_output, real_parameter
from .parameters import SPECS
from .specs import AUGMENTED_UNITS

INPUTS: tuple[Port, ...] = CONTROLLER_INPUTS

_PLANT = ("x", "z", "vx", "vz", "theta", "q")  # outputs of the error e = x_p - x_ref
_AERO = ("vx", "vz", "theta")  # alpha, gamma, ||v||^2
_STATE_ONLY: tuple[str, ...] = ()

OUTPUTS: tuple[Port, ...] = (
    real_output("F_X", "N", "commanded horizontal thrust component F_X (55)"),
    real_output("F_Z", "N", "commanded vertical thrust component F_Z (56), > 0 pushes up"),
    real_output("M_y", "N.m", "commanded pitch moment of the thrust M_y (60)"),
    real_output("theta_cmd", "rad", "command pitch angle theta_cmd (58)"),
    real_output("u_inner", "N.m", "virtual control of the inner loop u_inner (7)/(23)"),
    real_output("u_outer_1", "N", "virtual control of the outer loop u_outer,1 (7)/(23)"),
    real_output("u_outer_2", "N", "virtual control of the outer loop u_outer,2 (7)/(23)"),
    real_output("eMe", "1", "weighted norm e^T M e (21), (66), or e~^T M~ e~ (32), (68) for the output laws", _PLANT),
    real_output("eMe_bound", "1", "level kappa_outer^2 + kappa_inner^2 of (66), or kappa^2 of (68)", _STATE_ONLY),
    real_output("h_e", "1", "barrier h_e (66) (split: min of the inner and outer barriers)", _PLANT),
    real_output("L_hat", "N", "estimated lift L_hat (hat coefficients of Table 1)", _AERO),
    real_output("D_hat", "N", "estimated drag D_hat (hat coefficients of Table 1)", _AERO),
    real_output("M_hat", "N.m", "estimated aerodynamic moment M_hat (hat coefficients of Table 1)", _AERO),
    real_output("theta_ref", "rad", "reference-model pitch theta_ref (3)", _PLANT),
    real_output("x_ref", "m", "reference-model position x_ref (3)", _PLANT),
    real_output("z_ref", "m", "reference-model position z_ref (3)", _PLANT),
    real_output(
        "K_norm",
        "1",
        "Frobenius norm of all adaptive gains (K_inner, K_outer, K_g); unit 1 deliberately: it sums squares of "
        "entries of different units (a size for plots, not a physical quantity)",
        _STATE_ONLY,
    ),
    real_output("e_theta", "rad", "tracking error theta - theta_ref", _PLANT),
    real_output("e_q", "rad/s", "tracking error thetadot - thetadot_ref", _PLANT),
    real_output("e_x", "m", "tracking error x - x_ref", _PLANT),
    real_output("e_z", "m", "tracking error z - z_ref", _PLANT),
    real_output("e_vx", "m/s", "tracking error xdot - xdot_ref", _PLANT),
    real_output("e_vz", "m/s", "tracking error zdot - zdot_ref", _PLANT),
    real_output("eMe_inner", "1", "inner weighted norm e_inner^T M_inner e_inner (Fig 9)", _PLANT),
    real_output("eMe_outer", "1", "outer weighted norm e_outer^T M_outer e_outer (Fig 9)", _PLANT),
) + tuple(
    real_output(f"e_tilde[{k + 1}]", unit, f"augmented error e~ = x - x~_ref (12), (13): {text}", _PLANT)
    for k, (unit, text) in enumerate(
        zip(
            AUGMENTED_UNITS,
            (
                "integral of theta - theta_cmd minus its reference (0 for the state-tracking laws)",
                "integral of x_A - x_user minus its reference (0 for the state-tracking laws)",
                "integral of z_A - z_user minus its reference (0 for the state-tracking laws)",
                "theta - theta_ref",
                "thetadot - thetadot_ref",
                "x_A - x_ref",
                "z_A - z_ref",
                "xdot_A - xdot_ref",
                "zdot_A - zdot_ref",
            ),
            strict=True,
        )
    )
)


def _parameter(spec) -> Port:  # type: ignore[no-untyped-def]
    if spec.choices:
        return choice_parameter(
            spec.name, spec.description, str(spec.default), dict(zip(spec.choices, spec.items, strict=True))
        )
    return real_parameter(spec.name, spec.unit, spec.description, float(spec.default))


PARAMETERS: tuple[Port, ...] = tuple(_parameter(s) for s in SPECS)

PORTS: tuple[Port, ...] = INPUTS + OUTPUTS + PARAMETERS
