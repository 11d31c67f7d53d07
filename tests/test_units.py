"""Units, display units, nominals and start values of the 8 built FMUs, read from their modelDescription.xml.

Issue #24: a tool vendor's FMU declares each variable's physical unit (FMI 2.0 section 2.2.2), "1" only where a
value is dimensionless, shows angles in degrees and gives a nominal where a magnitude is far from 1. The unit
names are parsed here independently of the project's own unit algebra (fmus/controller/specs.py), and the
controller's matrix units are checked against the equations they appear in, with the signal units the same
XML declares for e, x~, u.
"""

from __future__ import annotations

import math
import re
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from fmus.packaging import CATALOG

MODELS = [spec.model_identifier for spec in CATALOG]

_A_DIMENSIONLESS = ("1,4", "2,6", "2,7", "3,6", "3,7", "4,5", "6,8", "6,9", "7,8", "7,9")

#: Every Real of unit "1", per FMU, and why it is dimensionless (or why "1" is declared deliberately).
DIMENSIONLESS: dict[str, dict[str, str]] = {
    "MRACController": {
        **dict.fromkeys(("eMe", "eMe_bound", "h_e", "eMe_inner", "eMe_outer"), "e^T M e: weights make it 1"),
        **dict.fromkeys(("kappa_inner", "kappa_outer", "kappa"), "barrier level of a dimensionless e^T M e"),
        **dict.fromkeys(("C_l0_hat", "C_d0_hat", "C_m0_hat"), "aerodynamic coefficient at alpha = 0"),
        **dict.fromkeys(("K_hat0_scale", "K_g0_scale", "transient_shift", "matching_tol"), "a ratio"),
        "K_norm": "deliberate: a norm over gains of different units",
        **{f"Gamma_g[{k}]": "deliberate: rows update N.m and N columns of K_g" for k in range(1, 7)},
        **{f"Gamma_tilde[{k}]": "deliberate: rows update N.m and N columns of K~" for k in range(1, 11)},
        **{f"Gamma_tilde_g[{k}]": "deliberate: rows update N.m and N columns of K~_g" for k in range(1, 10)},
        **{f"A_tilde_transient[{ij}]": "[x_i]/(s [x_j]) = 1: rad.s/rad, m/(m/s) ..." for ij in _A_DIMENSIONLESS},
    },
    "QuadBiplane": dict.fromkeys(("C_l0", "C_d0", "C_m0"), "aerodynamic coefficient at alpha = 0"),
    "ThrustAllocator": {"case_63": "row index of (63)/(64)"},
}

# Independent reading of the unit names: named unit -> base-unit exponents (FMI 2.0 section 2.2.2 BaseUnit).
_NAMED = {
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "deg": {"rad": 1},
}
_FACTOR = re.compile(r"([A-Za-z]+)(\d*)")
#: Start values that are not short decimals because the paper prints them as a constant, not a number.
CONSTANTS = {math.pi / 2, math.radians(35.0), math.sqrt(35.0), sys.float_info.max, -sys.float_info.max}
#: Reals with a start far from 1 and no nominal: the largest double is Motors' "no limit", not a magnitude.
NO_LIMIT = {("Motors", "T_min"), ("Motors", "T_max"), ("Motors", "T_dot_max")}


def exponents(name: str) -> dict[str, int]:
    """Base-unit exponents of ``N.m``, ``m3.rad/s2``, ``1/(rad2.s)`` (Modelica's unit notation)."""
    up, _, down = name.partition("/")
    out: dict[str, int] = {}
    for part, sign in ((up, 1), (down.strip("()"), -1)):
        if part in ("", "1"):
            continue
        for factor in part.split("."):
            match = _FACTOR.fullmatch(factor)
            assert match and match.group(1) in _NAMED, f"{name}: {factor!r}"
            for base, k in _NAMED[match.group(1)].items():
                out[base] = out.get(base, 0) + sign * k * int(match.group(2) or 1)
    return {b: k for b, k in out.items() if k}


def combine(*terms: tuple[str, int]) -> dict[str, int]:
    """Exponents of the product of unit names raised to integer powers."""
    out: dict[str, int] = {}
    for name, power in terms:
        for base, k in exponents(name).items():
            out[base] = out.get(base, 0) + power * k
    return {b: k for b, k in out.items() if k}


@pytest.fixture(scope="module")
def descriptions(fmu_dir: Path) -> dict[str, ET.Element]:
    """modelDescription.xml of every built FMU, parsed."""
    out = {}
    for model in MODELS:
        with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as z:
            out[model] = ET.fromstring(z.read("modelDescription.xml"))
    return out


def reals(root: ET.Element) -> dict[str, tuple[ET.Element, str]]:
    """name -> (Real element, causality) of every Real variable."""
    return {
        sv.get("name", ""): (sv[0], sv.get("causality", ""))
        for sv in root.iter("ScalarVariable")
        if sv[0].tag == "Real"
    }


def units_of(root: ET.Element) -> dict[str, str]:
    """name -> unit of every Real variable."""
    return {name: real.get("unit", "") for name, (real, _) in reals(root).items()}


@pytest.mark.parametrize("model", MODELS)
def test_unit_1_only_where_the_value_is_dimensionless(descriptions: dict[str, ET.Element], model: str) -> None:
    units = units_of(descriptions[model])
    assert {name for name, unit in units.items() if unit == "1"} == set(DIMENSIONLESS.get(model, {}))
    assert all(units.values()), [n for n, u in units.items() if not u]


def test_the_controller_has_51_dimensionless_variables_of_396(descriptions: dict[str, ET.Element]) -> None:
    root = descriptions["MRACController"]
    units = units_of(root)
    assert len(list(root.iter("ScalarVariable"))) == 396
    assert sum(u == "1" for u in units.values()) == 51


@pytest.mark.parametrize("model", MODELS)
def test_every_unit_is_defined_with_the_base_units_its_name_says(
    descriptions: dict[str, ET.Element], model: str
) -> None:
    root = descriptions[model]
    defined = {}
    for unit in root.iter("Unit"):
        base = unit.find("BaseUnit")
        attrs = {} if base is None else dict(base.attrib)
        factor = float(attrs.pop("factor", 1.0))
        assert factor == (math.pi / 180 if unit.get("name") == "deg" else 1.0), unit.get("name")
        assert float(attrs.pop("offset", 0.0)) == 0.0
        defined[unit.get("name")] = {b: int(k) for b, k in attrs.items()}
    used = set(units_of(root).values())
    assert used <= set(defined), used - set(defined)
    for name, base in defined.items():
        assert base == exponents(name), name
    if "N.m" in defined:
        assert defined["N.m"] == {"kg": 1, "m": 2, "s": -2}


@pytest.mark.parametrize("model", MODELS)
def test_every_angle_is_displayed_in_degrees(descriptions: dict[str, ET.Element], model: str) -> None:
    root = descriptions[model]
    for name, (real, _) in reals(root).items():
        assert real.get("displayUnit") == ("deg" if real.get("unit") == "rad" else None), name
    rad = [u for u in root.iter("Unit") if u.get("name") == "rad"]
    if any(r.get("unit") == "rad" for r, _ in reals(root).values()):
        (display,) = rad[0].findall("DisplayUnit")
        assert display.attrib == {"name": "deg", "factor": "57.29577951308232"}
        assert float(display.get("factor", "")) * (math.pi / 2) == 90.0


@pytest.mark.parametrize("model", MODELS)
def test_nominals_are_positive_near_the_start_and_given_where_it_is_far_from_1(
    descriptions: dict[str, ET.Element], model: str
) -> None:
    for name, (real, causality) in reals(descriptions[model]).items():
        start = abs(float(real.get("start", "0")))
        nominal = real.get("nominal")
        if nominal is not None:
            assert float(nominal) > 0.0, name
            if start != 0.0:
                assert start / 1e3 <= float(nominal) <= start * 1e3, name
        far = start != 0.0 and (start >= 1e3 or start <= 1e-3)
        if causality != "output" and (model, name) not in NO_LIMIT:
            assert (nominal is not None) == far, name


def test_nominal_values_of_large_gains_and_small_steps(descriptions: dict[str, ET.Element]) -> None:
    ctrl, plant = reals(descriptions["MRACController"]), reals(descriptions["QuadBiplane"])
    assert ctrl["K_P_transient_inner"][0].get("nominal") == "4000.0"
    assert ctrl["A_tilde_transient[5,4]"][0].get("nominal") == "50000.0"  # start -5e4: nominal > 0
    assert ctrl["Gamma_tilde_g[7]"][0].get("nominal") == "800000.0"
    assert ctrl["matching_tol"][0].get("nominal") == "1e-08"
    assert plant["h_max"][0].get("nominal") == "0.001"
    assert reals(descriptions["Motors"])["T_max"][0].get("nominal") is None


def test_aerodynamic_slopes_are_per_radian_and_read_as_printed(descriptions: dict[str, ET.Element]) -> None:
    plant, ctrl = reals(descriptions["QuadBiplane"]), reals(descriptions["MRACController"])
    assert plant["C_la"][0].get("start") == "0.07"
    starts = {n: plant[n][0].get("start") for n in ("C_la", "C_da", "C_ma")}
    assert starts == {"C_la": "0.07", "C_da": "0.17", "C_ma": "0.01"}
    assert {plant[n][0].get("unit") for n in ("C_la", "C_da", "C_ma")} == {"1/rad"}
    assert {ctrl[f"{n}_hat"][0].get("unit") for n in ("C_la", "C_da", "C_ma")} == {"1/rad"}
    assert ctrl["C_la_hat"][0].get("start") == "0.037"


@pytest.mark.parametrize("model", MODELS)
def test_start_values_are_short_decimals_or_named_constants(descriptions: dict[str, ET.Element], model: str) -> None:
    for name, (real, _) in reals(descriptions[model]).items():
        text = real.get("start")
        if text is not None:
            value = float(text)
            assert float(f"{value:.12g}") == value or value in CONSTANTS, f"{name} = {text}"


def test_controller_matrix_units_follow_their_equations(descriptions: dict[str, ET.Element]) -> None:
    """e^T M e, e^T Q e, x~^T Q_LQR x~, u^T R u dimensionless; x~' = A~ x~; e_y,I' = D_p u; the laws (8), (29)."""
    units = units_of(descriptions["MRACController"])
    e = [units[n] for n in ("e_theta", "e_q", "e_x", "e_z", "e_vx", "e_vz")]
    x = [units[f"e_tilde[{k}]"] for k in range(1, 10)]
    u = [units[n] for n in ("u_inner", "u_outer_1", "u_outer_2")]
    y = [units[n] for n in ("e_theta", "e_x", "e_z")]
    assert e == ["rad", "rad/s", "m", "m", "m/s", "m/s"] and u == ["N.m", "N", "N"]
    assert x == ["rad.s", "m.s", "m.s", *e]
    for i in range(6):
        for j in range(6):
            assert combine((units[f"M[{i + 1},{j + 1}]"], 1), (e[i], 1), (e[j], 1)) == {}
        for weight in ("Q", "Q_transient"):
            assert combine((units[f"{weight}[{i + 1}]"], 1), (e[i], 2)) == {}
    for i in range(9):
        for weight in ("Q_LQR", "Q_y", "Q_tilde_transient"):
            assert combine((units[f"{weight}[{i + 1}]"], 1), (x[i], 2)) == {}
        for j in range(9):
            assert combine((units[f"M_tilde[{i + 1},{j + 1}]"], 1), (x[i], 1), (x[j], 1)) == {}
            assert combine((units[f"A_tilde_transient[{i + 1},{j + 1}]"], 1), (x[j], 1), (x[i], -1)) == {"s": -1}
    for j in range(3):
        assert combine((units[f"R_LQR[{j + 1}]"], 1), (u[j], 2)) == {}
        for i in range(3):
            assert combine((units[f"D_p[{i + 1},{j + 1}]"], 1), (u[j], 1), (y[i], -1)) == {}
    # (8), (29): dK/dt = -Gamma pi e^T P B with K_i = [u]/[pi_i] and e^T P B in 1/[u] (P in s/[e]^2).
    pi_inner = ["rad", "rad/s", "rad/s2", "m3/s2", "m3.rad/s2"]  # [theta, q, r_1, -Phi_inner (69), (70)]
    pi_outer = ["m", "m", "m/s", "m/s", "m/s2", "m/s2", "m2/s2", "m2.rad/s2", "m2/s2", "m2.rad/s2", "m/s2"]
    for base, pi, control in (("Gamma_inner", pi_inner, u[0]), ("Gamma_outer", pi_outer, u[1])):
        for k, p in enumerate(pi):
            assert combine((units[f"{base}[{k + 1}]"], 1), (p, 2), ("s", 1)) == combine((control, 2)), (
                f"{base}[{k + 1}]"
            )
    assert units["Gamma_inner[1]"] == "N2.m2/(rad2.s)" and units["M[1,2]"] == "s/rad2"
    assert units["D_p[1,1]"] == "rad/(N.m)" and units["A_tilde_transient[5,4]"] == "1/s2"
