"""Campaign specs: parsing, one-line errors naming the key, validation against the FMUs' ports, the samplers."""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from cosim.campaign.distributions import SEED_MAX, Distribution, seed_value
from cosim.campaign.execute import build_tasks
from cosim.campaign.sampling import draw_samples, unit_design
from cosim.campaign.spec import SpecError, load_spec, parse_spec
from cosim.campaign.validate import catalog_ports, validate_spec
from cosim.cli import main
from fmus.common.ports import PARAMETER, Port

ROOT = Path(__file__).resolve().parents[1]
BASE = {
    "campaign": {
        "scenario": "state-tracking",
        "laws": ["mrac-pp", "mrac", "PDController"],
        "samples": 4,
        "seed": 1,
        "sampler": "sobol",
        "stop_time": 1.0,
    },
    "parameters": {
        "plant.C_la": {"distribution": "uniform", "scale": "relative", "low": 0.5, "high": 1.5},
        "plant.C_l0": {"distribution": "uniform", "scale": "absolute", "low": 0.0, "high": 0.01},
    },
}


def spec_with(**changes: object) -> dict:
    """BASE with ``"a.b.c" = value`` changes (a value of None deletes the key)."""
    data = copy.deepcopy(BASE)
    for dotted, value in changes.items():
        *path, last = dotted.split("/")
        node = data
        for p in path:
            node = node.setdefault(p, {})
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    return data


def test_shipped_examples_parse_and_validate() -> None:
    smoke = load_spec(ROOT / "examples" / "campaign-smoke.toml")
    va = load_spec(ROOT / "examples" / "campaign-va.toml")
    assert set(smoke.laws) == set(va.laws) == {"mrac-pp", "mrac", "PDController"}
    assert va.samples >= 256 and va.stop_time is None  # the whole 50 s of Sec. V.A
    aero = {"C_l0", "C_la", "C_d0", "C_da", "C_m0", "C_ma"}
    assert {p.name for p in va.parameters} == {f"plant.{n}" for n in aero | {"rho", "S", "m", "I_y"}}
    nominal = validate_spec(va)
    assert nominal["plant.C_la"] == 0.07 and nominal["plant.C_l0"] == 0.0 and nominal["plant.m"] == 2.0
    assert len(build_tasks(smoke)) == len(smoke.laws) * (smoke.samples + 1)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (
            {"parameters/plant.C_l0/low": 0.02},
            'campaign.toml: parameters."plant.C_l0".low: must be < high (0.02 >= 0.01)',
        ),
        ({"campaign/samples": None}, "campaign.toml: campaign.samples: missing"),
        ({"campaign/samples": 0}, "campaign.toml: campaign.samples: must be >= 1, not 0"),
        ({"campaign/sampler": "halton"}, "campaign.toml: campaign.sampler: 'halton' is not one of sobol, lhs, random"),
        ({"campaign/sampels": 3}, "campaign.toml: campaign.sampels: unknown key (known: scenario, preset, laws,"),
        ({"campaign/laws": []}, "campaign.toml: campaign.laws: must be a non-empty list"),
        ({"campaign/laws": ["mrac", "mrac"]}, "campaign.toml: campaign.laws[1]: 'mrac' is listed twice"),
        ({"campaign/stop_time": -1.0}, "campaign.toml: campaign.stop_time: must be > 0, not -1"),
        (
            {"parameters/plant.C_la": {"distribution": "loguniform", "scale": "relative", "low": 0.0, "high": 2.0}},
            'campaign.toml: parameters."plant.C_la".low: must be > 0 for a log-uniform distribution, not 0',
        ),
        (
            {"parameters/plant.C_la": {"distribution": "normal", "scale": "relative", "mean": 1.0, "sd": 0.0}},
            'campaign.toml: parameters."plant.C_la".sd: must be > 0, not 0',
        ),
        (
            {"parameters/plant.C_la/distribution": "gaussian"},
            "campaign.toml: parameters.\"plant.C_la\".distribution: 'gaussian' is not one of uniform, normal,",
        ),
        ({"parameters/plant.C_la/scale": None}, 'campaign.toml: parameters."plant.C_la".scale: missing'),
        (
            {"parameters/plant.C_la/high": "1.5"},
            "campaign.toml: parameters.\"plant.C_la\".high: must be a finite number, not '1.5'",
        ),
        ({"sets": {"plant.C_la": 0.1}}, 'campaign.toml: parameters."plant.C_la": is also fixed in [sets]: keep one'),
        (
            {"campaign/disturbances": {"wind": "storm"}},
            "campaign.toml: campaign.disturbances.wind: 'storm' is not one of steady, gust, dryden",
        ),
        (
            {"campaign/disturbances": {"gps": True}},
            "campaign.toml: campaign.disturbances.gps: unknown key (known: wind,",
        ),
        (
            {"campaign/disturbances": {"motors": 1}},
            "campaign.toml: campaign.disturbances.motors: must be true or false",
        ),
        ({"campaign/disturbances": "dryden"}, "campaign.toml: campaign.disturbances: must be a table, not str"),
    ],
)
def test_structural_errors_name_the_key(changes: dict, message: str) -> None:
    with pytest.raises(SpecError) as err:
        parse_spec(spec_with(**changes))
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (
            {"parameters/plant.C_L0": {"distribution": "uniform", "scale": "absolute", "low": 0.0, "high": 0.1}},
            "parameters.\"plant.C_L0\": QuadBiplane.fmu declares no variable 'C_L0' (did you mean 'C_l0'?)",
        ),
        (
            {"parameters/wing.S": {"distribution": "uniform", "scale": "relative", "low": 0.8, "high": 1.2}},
            "parameters.\"wing.S\": no component 'wing' in the loop",
        ),
        (
            {"parameters/plant.C_l0/scale": "relative"},
            'parameters."plant.C_l0".scale: relative to a nominal value of 0: give an absolute range',
        ),
        (
            {"parameters/plant.C_l0/low": -0.01},
            'parameters."plant.C_l0": uniform can give values in [-0.01, 0.01], outside C_l0\'s valid range [0, inf]',
        ),
        (
            {"parameters/plant.m": {"distribution": "normal", "scale": "relative", "mean": 1.0, "sd": 0.1}},
            "outside m's valid range [1e-09, inf]; use truncnormal",
        ),
        (
            {"parameters/plant.m": {"distribution": "seed"}},
            'parameters."plant.m".distribution: seed needs an Integer variable; plant.m is Real',
        ),
        (
            {"parameters/plant.T_upper": {"distribution": "uniform", "scale": "relative", "low": 0.9, "high": 1.1}},
            "QuadBiplane.fmu's T_upper is a connected input, not a parameter or an unconnected input",
        ),
        (
            {
                "parameters/controller.K_hat0_scale": {
                    "distribution": "uniform",
                    "scale": "absolute",
                    "low": 0,
                    "high": 1,
                }
            },
            "PDController.fmu declares no variable 'K_hat0_scale' (law PDController)",
        ),
        ({"campaign/laws": ["mrac-pp", "LQR"]}, "campaign.laws[1]: 'LQR' is neither a law of state-tracking"),
        ({"campaign/scenario": "hover"}, "campaign.scenario: scenario 'hover' is not one of"),
        ({"campaign/preset": "fast"}, "campaign.preset: 'fast' is not one of literal, reproduction"),
        ({"campaign/stop_time": 1e6, "campaign/step": 1e-5}, "campaign.stop_time: 1e+06 s with a step of 1e-05 s"),
        ({"sets": {"plant.rho": -1.0}}, 'campaign.toml: sets."plant.rho": rho = -1.0 is outside its valid range'),
    ],
)
def test_names_and_ranges_are_checked_against_the_ports(changes: dict, message: str) -> None:
    spec = parse_spec(spec_with(**changes))
    with pytest.raises(SpecError) as err:
        validate_spec(spec)
    assert message in str(err.value)
    assert str(err.value).startswith("campaign.toml: ") and "\n" not in str(err.value)


def test_bad_spec_from_the_cli_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    spec = tmp_path / "bad.toml"
    text = (ROOT / "examples" / "campaign-smoke.toml").read_text().replace("low = 0.5", "low = 2.5", 1)
    spec.write_text(text)
    assert main(["campaign", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f'tailsitter: error: {spec}: parameters."plant.C_la".low: must be < high (2.5 >= 1.5)'
    assert not (tmp_path / "out").exists()  # nothing ran, nothing written


def _with_seed_port(fmu: str) -> tuple[Port, ...]:
    """The catalog's ports, with a disturbance-like Integer ``seed`` parameter added to the plant."""
    ports = catalog_ports(fmu)
    if fmu == "QuadBiplane.fmu":
        ports += (Port("seed", PARAMETER, "1", "noise seed", 0, "Integer", (), 1, SEED_MAX),)
    return ports


def test_seed_parameters_come_from_the_seed_and_the_sample_id_only() -> None:
    data = spec_with(**{"parameters/plant.seed": {"distribution": "seed"}})
    spec = parse_spec(data)
    nominal = validate_spec(spec, ports_of=_with_seed_port)
    assert nominal["plant.seed"] == 0  # the port's start value
    a = draw_samples(spec, nominal)
    spec16 = parse_spec({**data, "campaign": {**data["campaign"], "samples": 16}})
    b = draw_samples(spec16, nominal)
    seeds = [s.values["plant.seed"] for s in b]
    assert [s.values["plant.seed"] for s in a] == seeds[:4]  # a sample's seed does not depend on n
    assert all(isinstance(x, int) and 1 <= x <= SEED_MAX for x in seeds)
    assert len(set(seeds)) == 16
    assert seed_value(1, 3, "plant.seed") != seed_value(1, 3, "wind.seed") != seed_value(2, 3, "plant.seed")
    assert seed_value(1, 3, "plant.seed") == seed_value(1, 3, "plant.seed")


@pytest.mark.parametrize("sampler", ["sobol", "lhs", "random"])
def test_samplers_are_reproducible_and_in_range(sampler: str) -> None:
    n, d = 16, 3
    u = unit_design(sampler, n, d, seed=5)
    assert u.shape == (n, d) and np.all((u >= 0) & (u < 1))
    assert np.array_equal(u, unit_design(sampler, n, d, seed=5))
    assert not np.array_equal(u, unit_design(sampler, n, d, seed=6))
    if sampler in ("sobol", "lhs"):
        # both stratify each coordinate: exactly one of the 16 points in each interval [k/16, (k+1)/16)
        for j in range(d):
            assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    else:
        assert np.array_equal(unit_design("random", 4, d, seed=5), u[:4])  # per-sample streams
    spec = parse_spec(spec_with(**{"campaign/sampler": sampler, "campaign/samples": n}))
    samples = draw_samples(spec, validate_spec(spec))
    la = [s.values["plant.C_la"] for s in samples]
    assert all(0.035 <= x <= 0.105 for x in la)  # 0.07 x [0.5, 1.5]
    assert all(0.0 <= s.values["plant.C_l0"] <= 0.01 for s in samples)


@pytest.mark.parametrize(
    ("dist", "reference"),
    [
        (Distribution("normal", "absolute", mean=2.0, sd=0.3), stats.norm(2.0, 0.3)),
        (Distribution("truncnormal", "absolute", 1.0, 1.5, 1.2, 0.2), stats.truncnorm(-1.0, 1.5, loc=1.2, scale=0.2)),
        (Distribution("loguniform", "absolute", 0.5, 2.0), stats.loguniform(0.5, 2.0)),
        (Distribution("uniform", "absolute", -1.0, 3.0), stats.uniform(-1.0, 4.0)),
    ],
)
def test_inverse_cdfs_give_the_named_distribution(dist: Distribution, reference: object) -> None:
    """A 512-point Latin hypercube through each inverse CDF has the named distribution (Kolmogorov-Smirnov)."""
    x = [dist.value(float(u), 1.0) for u in unit_design("lhs", 512, 1, seed=3)[:, 0]]
    assert stats.kstest(x, reference.cdf).statistic < 0.01  # LHS: far closer than the 0.06 of 512 iid draws
    lo, hi = dist.support(1.0)
    assert lo <= min(x) and max(x) <= hi
    relative = dataclasses.replace(dist, scale="relative")
    assert math.isclose(relative.value(0.5, 4.0), 4.0 * float(reference.median()), rel_tol=1e-9)  # x nominal


def test_turbulence_study_is_the_va_study_plus_the_wind(tmp_path: Path) -> None:
    """campaign-va-turbulence.toml takes campaign-va.toml as its base: the same vehicle samples, the Wind FMU
    in every run's loop, and a turbulence record of its own per sample."""
    va = build_tasks(load_spec(ROOT / "examples" / "campaign-va.toml"))
    turb = build_tasks(load_spec(ROOT / "examples" / "campaign-va-turbulence.toml"))
    assert len(turb) == len(va)
    for a, b in zip(va, turb, strict=True):
        assert b.values[:-1] == a.values and b.values[-1][0] == "wind.seed"
        assert a.disturbances == () and b.disturbances == (("wind", "dryden"),)
    seeds = {dict(t.values)["wind.seed"] for t in turb if t.sample_id >= 0}
    assert len(seeds) == 256
    a_base = tmp_path / "a.toml"
    a_base.write_text('[campaign]\nbase = "b.toml"\n')
    (tmp_path / "b.toml").write_text('[campaign]\nbase = "a.toml"\n')
    with pytest.raises(SpecError, match="includes itself"):
        load_spec(a_base)


def test_a_campaign_with_wind_flies_in_the_wind() -> None:
    """The wind of a spec's ``disturbances`` reaches the plant: the same sample in still air and in a steady head
    wind of 2 m/s (the --wind steady preset) differ, and the still-air task is the campaign without the key."""
    from cosim.campaign.tasks import run_task

    still = parse_spec(spec_with(**{"campaign/laws": ["PDController"], "campaign/samples": 1}))
    windy = parse_spec(
        spec_with(
            **{"campaign/laws": ["PDController"], "campaign/samples": 1, "campaign/disturbances": {"wind": "steady"}}
        )
    )
    assert still.digest() != windy.digest()
    a, b = build_tasks(still)[1], build_tasks(windy)[1]
    assert a.values == b.values
    ra, rb = run_task(a), run_task(b)
    xa, xb = ra.trajectory["vx"], rb.trajectory["vx"]
    assert ra.row["completed"] and rb.row["completed"]
    assert np.max(np.abs(xa - xb)) > 1e-3  # a 2 m/s wind changes the airspeed by 2 m/s: the flight moves
