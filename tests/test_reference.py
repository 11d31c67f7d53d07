"""Tests of the reference FMU Reference: trajectories (65), (67), the continuous reading, CSV tables.

The slave is driven as a host drives the FMU: ``trajectory`` (an Enumeration) by its item's value through
fmi2SetInteger, ``trajectory_file`` (a String) through fmi2SetString.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fmus.reference.ports import OUTPUTS, PARAMETERS, PORTS
from fmus.reference.slave import Reference
from fmus.reference.trajectories import (
    ITEMS,
    NAMES,
    T_SATURATION_CONTINUOUS,
    CsvTrajectory,
    Sample,
    load_csv,
    make_trajectory,
    output_tracking,
    state_tracking,
    state_tracking_continuous,
)

T_SAT = T_SATURATION_CONTINUOUS
VR = {p.name: i for i, p in enumerate(PORTS)}
OUT = ["x_user", "z_user", "vx_user", "vz_user", "ax_user", "az_user"]
EPS = 1e-9
BREAKS = {
    "state-tracking": (0.0, 2.5, 5.0, 25.0, 42.0, 45.0),
    "state-tracking-continuous": (0.0, 2.5, 5.0, T_SATURATION_CONTINUOUS, 42.0, 45.0),
    "output-tracking": (10.0, 30.0, 32.0, 52.0, 72.0, 82.0),
    # blend edges of the C1 reading (its accelerations step there)
    "state-tracking-c1": (0.0, 1.25, 3.75, 4.5, 5.5, 41.5, 42.5, 44.5, 45.5)
    + (T_SATURATION_CONTINUOUS - 1.25, T_SATURATION_CONTINUOUS + 1.25),
}


def make(
    trajectory: str = "state-tracking", start: float = 0.0, resources: str | None = None, file: str = ""
) -> Reference:
    """A Reference slave initialized with ``trajectory`` (an item by its value; another name as a String, which
    earlier builds took and initialization refuses) and ``trajectory_file``."""
    s = Reference(instance_name="t", resources=resources)
    if trajectory in ITEMS:
        s.set_integer([VR["trajectory"]], [ITEMS.index(trajectory) + 1])
    else:
        s.set_string([VR["trajectory"]], [trajectory])
    assert s.values["trajectory"] == trajectory
    s.set_string([VR["trajectory_file"]], [file])
    s.setup_experiment(start)
    s.initialize()
    return s


def approx(*values: float) -> object:
    return pytest.approx(Sample(*values), abs=1e-12)


def test_ports() -> None:
    assert [p.name for p in OUTPUTS] == OUT
    assert [p.unit for p in OUTPUTS] == ["m", "m", "m/s", "m/s", "m/s2", "m/s2"]
    assert all(p.depends_on == () and p.description for p in OUTPUTS)
    traj, file = PARAMETERS
    assert traj.name == "trajectory" and traj.fmi_type == "Enumeration" and traj.start == "state-tracking"
    assert traj.choices == (*NAMES, "csv") == ITEMS and len(traj.items) == 5 and traj.type_name == "Trajectory"
    assert file.name == "trajectory_file" and file.fmi_type == "String" and file.start == "" and not file.choices


# ---------------------------------------------------------------------- (65)
@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (0.0, (0.0, 0.0, 0.0, -0.4)),
        (1.0, (0.0, -0.4, 0.0, -0.4)),
        (2.5 - EPS, (0.0, -0.4 * (2.5 - EPS), 0.0, -0.4)),
        (2.5, (12.25, -1.0, 4.9, -0.4)),  # the jump of x_user at 2.5 s
        (4.0, (19.6, -1.6, 4.9, -0.4)),
        (5.0, (24.5, -2.0, 4.9, 0.0)),
        (25.0 - EPS, (4.9 * (25.0 - EPS), -2.0, 4.9, 0.0)),  # 122.5 m ...
        (25.0, (110.0, -2.0, 0.0, 0.0)),  # ... then 110 m
        (41.9, (110.0, -2.0, 0.0, 0.0)),
        (42.0, (110.0, -2.0, 0.0, 2.0 / 3.0)),
        (43.5, (110.0, -1.0, 0.0, 2.0 / 3.0)),
        (45.0 - EPS, (110.0, -2.0 + 2.0 * (3.0 - EPS) / 3.0, 0.0, 2.0 / 3.0)),
        (45.0, (110.0, 0.0, 0.0, 0.0)),
        (100.0, (110.0, 0.0, 0.0, 0.0)),
        (-1.0, (0.0, 0.0, 0.0, 0.0)),  # before t0 = 0: held
    ],
)
def test_state_tracking_65(t: float, expected: tuple[float, ...]) -> None:
    assert state_tracking(t) == approx(*expected, 0.0, 0.0)


def test_state_tracking_65_jump_sizes() -> None:
    assert state_tracking(2.5).x - state_tracking(2.5 - 1e-12).x == pytest.approx(12.25)
    assert state_tracking(25.0).x - state_tracking(25.0 - 1e-12).x == pytest.approx(-12.5)


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (2.5 - EPS, (0.0, -0.4 * (2.5 - EPS), 0.0, -0.4)),
        (2.5, (0.0, -1.0, 4.9, -0.4)),
        (10.0, (36.75, -2.0, 4.9, 0.0)),
        (24.9, (4.9 * 22.4, -2.0, 4.9, 0.0)),
        (T_SATURATION_CONTINUOUS + 1e-9, (110.0, -2.0, 0.0, 0.0)),
        (25.0, (110.0, -2.0, 0.0, 0.0)),
        (43.5, (110.0, -1.0, 0.0, 2.0 / 3.0)),
        (60.0, (110.0, 0.0, 0.0, 0.0)),
    ],
)
def test_state_tracking_continuous(t: float, expected: tuple[float, ...]) -> None:
    assert state_tracking_continuous(t) == approx(*expected, 0.0, 0.0)


def test_continuous_reading_is_continuous() -> None:
    assert T_SATURATION_CONTINUOUS == pytest.approx(24.94897959, abs=1e-8)
    for t in BREAKS["state-tracking-continuous"]:
        a, b = state_tracking_continuous(t - 1e-10), state_tracking_continuous(t + 1e-10)
        assert abs(a.x - b.x) < 1e-8 and abs(a.z - b.z) < 1e-8


# ---------------------------------------------------------------------- (67)
@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (0.0, (0.0, 0.0, 0.0, 0.0)),
        (10.0 - EPS, (0.0, 0.0, 0.0, 0.0)),
        (10.0, (0.0, -4.0, 0.0, 0.0)),  # step of z_user
        (30.0 - EPS, (0.0, -4.0, 0.0, 0.0)),
        (30.0, (13.0, -4.0, 0.0, 0.0)),  # step of x_user
        (31.0, (13.0, -4.0, 0.0, 0.0)),
        (32.0, (13.0, -4.0, 10.0, 0.0)),
        (42.0, (113.0, -4.0, 10.0, 0.0)),
        (52.0, (213.0, -4.0, 0.0, 0.0)),
        (72.0, (213.0, -4.0, 0.0, 0.4)),
        (77.0, (213.0, -2.0, 0.0, 0.4)),
        (82.0, (213.0, 0.0, 0.0, 0.0)),
        (95.0, (213.0, 0.0, 0.0, 0.0)),
    ],
)
def test_output_tracking_67(t: float, expected: tuple[float, ...]) -> None:
    assert output_tracking(t) == approx(*expected, 0.0, 0.0)


# ------------------------------------------------ derivative consistency (FD)
@settings(max_examples=300, deadline=None)
@given(st.sampled_from(NAMES), st.floats(0.0, 100.0))
def test_derivatives_match_finite_differences(name: str, t: float) -> None:
    d = 1e-4
    if any(abs(t - b) < 2 * d for b in BREAKS[name]):
        return
    f = make_trajectory(name)
    lo, mid, hi = f(t - d), f(t), f(t + d)
    assert (hi.x - lo.x) / (2 * d) == pytest.approx(mid.vx, abs=1e-6)
    assert (hi.z - lo.z) / (2 * d) == pytest.approx(mid.vz, abs=1e-6)
    assert (hi.vx - lo.vx) / (2 * d) == pytest.approx(mid.ax, abs=1e-6)
    assert (hi.vz - lo.vz) / (2 * d) == pytest.approx(mid.az, abs=1e-6)


# ------------------------------------------------------------------------ CSV
def _write(path: Path, text: str) -> str:
    path.write_text(text)
    return str(path)


def test_csv_round_trip_reproduces_the_continuous_reading(tmp_path: Path) -> None:
    # a table on a grid that contains every breakpoint is the piecewise-linear trajectory itself
    grid = sorted({k * 0.5 for k in range(0, 121)} | set(BREAKS["state-tracking-continuous"]))
    rows = ["time,x_user,z_user"] + [
        f"{t!r},{state_tracking_continuous(t).x!r},{state_tracking_continuous(t).z!r}" for t in grid
    ]
    f = make_trajectory("csv", _write(tmp_path / "ref.csv", "\n".join(rows) + "\n"))
    assert isinstance(f, CsvTrajectory)
    for k in range(0, 6001):
        t = k * 0.01 + 0.003
        a, b = f(t), state_tracking_continuous(t)
        assert a.x == pytest.approx(b.x, abs=1e-9) and a.z == pytest.approx(b.z, abs=1e-9)
        assert a.vx == pytest.approx(b.vx, abs=1e-9) and a.vz == pytest.approx(b.vz, abs=1e-9)
        assert a.ax == 0.0 and a.az == 0.0


def test_csv_interpolation_slopes_and_hold(tmp_path: Path) -> None:
    f = load_csv(_write(tmp_path / "r.csv", "time, z_user, x_user, note\n1,0,0,a\n3,-2,4,b\n4,-2,10,c\n"))
    assert f(0.0) == (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # held before the table
    assert f(2.0) == (2.0, -1.0, 2.0, -1.0, 0.0, 0.0)
    assert f(3.0) == (4.0, -2.0, 6.0, 0.0, 0.0, 0.0)  # at a node: slope of the segment that starts there
    assert f(4.0) == (10.0, -2.0, 0.0, 0.0, 0.0, 0.0)  # at the last time and after: held
    assert f(9.0) == (10.0, -2.0, 0.0, 0.0, 0.0, 0.0)


def test_csv_derivative_columns_are_interpolated(tmp_path: Path) -> None:
    text = "time,x_user,z_user,vx_user,ax_user\n0,0,0,0,1\n2,2,0,2,1\n"
    f = load_csv(_write(tmp_path / "d.csv", text))
    assert f(1.0) == (1.0, 0.0, 1.0, 0.0, 1.0, 0.0)  # vz from the slope, az = 0 (columns absent)
    assert f(5.0) == (2.0, 0.0, 2.0, 0.0, 1.0, 0.0)  # given columns are held outside the range too


def test_slave_csv_relative_to_resources(tmp_path: Path) -> None:
    _write(tmp_path / "traj.csv", "time,x_user,z_user\n0,0,0\n10,5,-1\n")
    s = make("csv", resources=str(tmp_path), file="traj.csv")
    s.do_step(0.0, 4.0)
    assert s.get_real([VR[n] for n in OUT]) == pytest.approx([2.0, -0.4, 0.5, -0.1, 0.0, 0.0])


# --------------------------------------------------------------- invalid specs
INVALID = {
    "unknown name": None,
    "missing columns": "time,x_user\n0,0\n",
    "non-increasing time": "time,x_user,z_user\n0,0,0\n1,1,0\n1,2,0\n",
    "decreasing time": "time,x_user,z_user\n0,0,0\n-1,1,0\n",
    "not a number": "time,x_user,z_user\n0,0,zero\n",
    "not finite": "time,x_user,z_user\n0,0,nan\n",
    "empty": "",
    "header only": "time,x_user,z_user\n",
    "ragged row": "time,x_user,z_user\n0,0\n",
    "repeated column": "time,x_user,z_user,x_user\n0,0,0,0\n",
}


@pytest.mark.parametrize("case", list(INVALID) + ["missing file", "directory"])
def test_invalid_trajectory_raises_value_error_naming_it(case: str, tmp_path: Path) -> None:
    if case == "unknown name":
        for call in (lambda: make_trajectory("state_tracking"), lambda: make("state_tracking")):
            with pytest.raises(ValueError) as info:
                call()
            assert str(info.value) == "trajectory = 'state_tracking' is not one of " + ", ".join(map(repr, ITEMS))
        return
    if case == "missing file":
        spec = str(tmp_path / "nope.csv")
    elif case == "directory":
        spec = str(tmp_path)
    else:
        spec = _write(tmp_path / "bad.csv", INVALID[case])
    for call in (lambda: make_trajectory("csv", spec), lambda: make("csv", file=spec)):
        with pytest.raises(ValueError) as info:
            call()
        message = str(info.value)
        assert "\n" not in message
        assert message.startswith(f"trajectory_file = {spec!r}")
        assert message.endswith("allowed: a CSV file with columns time, x_user, z_user: an absolute path, or a path "
                                "relative to the FMU's resources folder")  # fmt: skip


def test_the_file_is_read_for_csv_only_and_csv_needs_one(tmp_path: Path) -> None:
    """trajectory = 'csv' with no file, or a file with a named trajectory: refused, never silently ignored."""
    path = _write(tmp_path / "t.csv", TABLE)
    for call in (lambda: make_trajectory("csv"), lambda: make("csv")):
        with pytest.raises(ValueError, match=r"^trajectory = 'csv' reads the CSV file trajectory_file, which is empty"):
            call()
    for call in (lambda: make_trajectory("output-tracking", path), lambda: make("output-tracking", file=path)):
        with pytest.raises(ValueError) as info:
            call()
        assert str(info.value) == (
            f"trajectory_file = {path!r} is given, but trajectory = 'output-tracking' reads no file; set "
            "trajectory = 'csv' to fly the file, or leave trajectory_file empty"
        )
    assert make("csv", file=path).get_real([VR["x_user"]]) == [0.0]


# ---------------------------------------------------------------------- slave
@pytest.mark.parametrize("name", NAMES)
def test_slave_evaluates_at_the_communication_time(name: str) -> None:
    f = make_trajectory(name)
    s = make(name, start=1.0)
    assert s.get_real([VR[n] for n in OUT]) == list(f(1.0))  # after setup: start time
    t, h = 1.0, 0.5
    while t < 100.0:
        assert s.do_step(t, h)
        t += h
        assert s.get_real([VR[n] for n in OUT]) == list(f(t))  # after advance(t, h): t + h


def test_slave_jump_is_seen_at_its_step() -> None:
    s = make()
    s.do_step(0.0, 2.4)
    assert s.get_real([VR["x_user"]]) == [0.0]
    s.do_step(2.4, 0.1)
    assert s.get_real([VR["x_user"], VR["vx_user"]]) == pytest.approx([12.25, 4.9])
    assert math.isclose(s.get_real([VR["z_user"]])[0], -1.0)


# --- The C1 reading of (65) -------------------------------------------------------------------


def test_c1_reading_is_continuously_differentiable_and_equals_the_continuous_one_off_the_blends() -> None:
    from fmus.reference.trajectories import BLEND_X, BLEND_Z, state_tracking_c1, state_tracking_continuous

    corners_x = (2.5, T_SAT)
    corners_z = (5.0, 42.0, 45.0)
    for t in np.linspace(0.0, 60.0, 6001):
        near = any(abs(t - c) <= BLEND_X / 2 for c in corners_x) or any(abs(t - c) <= BLEND_Z / 2 for c in corners_z)
        if not near:
            a, b = state_tracking_c1(t), state_tracking_continuous(t)
            assert a.x == pytest.approx(b.x, abs=1e-9) and a.z == pytest.approx(b.z, abs=1e-12)
            assert a.vx == pytest.approx(b.vx, abs=1e-12) and a.vz == pytest.approx(b.vz, abs=1e-12)
    eps = 1e-9
    for c, w in [(c, BLEND_X) for c in corners_x] + [(c, BLEND_Z) for c in corners_z]:
        for edge in (c - w / 2, c + w / 2):
            lo, hi = state_tracking_c1(edge - eps), state_tracking_c1(edge + eps)
            assert hi.x == pytest.approx(lo.x, abs=1e-7) and hi.z == pytest.approx(lo.z, abs=1e-7)
            assert hi.vx == pytest.approx(lo.vx, abs=1e-7) and hi.vz == pytest.approx(lo.vz, abs=1e-7)


def test_c1_reading_blends_with_constant_acceleration() -> None:
    from fmus.reference.trajectories import state_tracking_c1

    assert state_tracking_c1(2.0).ax == pytest.approx(4.9 / 2.5)  # x accelerates over [1.25, 3.75]
    assert state_tracking_c1(T_SAT).ax == pytest.approx(-4.9 / 2.5)
    assert state_tracking_c1(5.0).az == pytest.approx(0.4 / 1.0)  # z stops descending over [4.5, 5.5]
    assert state_tracking_c1(0.0).vz == pytest.approx(-0.4)  # the corner at t0 is kept, as (65) starts
    end = state_tracking_c1(50.0)
    assert (end.x, end.z, end.vx, end.vz, end.ax, end.az) == (110.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# ------------------------------------------------------------- where a CSV path leads, what errors say
TABLE = "time,x_user,z_user\n0,0,0\n10,5,-1\n"


def test_a_relative_path_is_looked_up_in_the_resources_folder_only(tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    """The host's working directory holds traj.csv, the resources folder does not: the file is not read."""
    cwd, res = tmp_path / "cwd", tmp_path / "res"
    cwd.mkdir()
    res.mkdir()
    _write(cwd / "traj.csv", TABLE)
    monkeypatch.chdir(cwd)
    for call in (
        lambda: make_trajectory("csv", "traj.csv", [res]),
        lambda: make("csv", resources=str(res), file="traj.csv"),
    ):
        with pytest.raises(ValueError) as info:
            call()
        assert str(info.value).startswith(
            f"trajectory_file = 'traj.csv' is not a file in the FMU's resources folder ({res};"
        )
        assert "not in the working directory" in str(info.value)
    with pytest.raises(ValueError, match=r"^trajectory_file = 'traj.csv' .* no resources folder"):
        make_trajectory("csv", "traj.csv")  # in process, no resources: a relative path has nowhere to go
    _write(res / "traj.csv", "time,x_user,z_user\n0,0,0\n10,50,-1\n")  # the resources' own file, another table
    assert make_trajectory("csv", "traj.csv", [res])(10.0).x == 50.0
    assert make_trajectory("csv", str(cwd / "traj.csv"), [res])(10.0).x == 5.0  # an absolute path is used as given


def test_a_relative_path_may_not_leave_the_resources_folder(tmp_path: Path) -> None:
    res = tmp_path / "res"
    (res / "sub").mkdir(parents=True)
    _write(tmp_path / "outside.csv", TABLE)
    _write(res / "inside.csv", TABLE)
    (res / "link.csv").symlink_to(tmp_path / "outside.csv")
    for spec in ("../outside.csv", "sub/../../outside.csv", "link.csv"):
        with pytest.raises(ValueError) as info:
            make_trajectory("csv", spec, [res])
        assert str(info.value).startswith(f"trajectory_file = {spec!r} leads out of the FMU's resources folder ({res})")
    assert make_trajectory("csv", "sub/../inside.csv", [res])(10.0).x == 5.0  # a '..' that stays inside is fine
    with pytest.raises(ValueError, match="a NUL character"):
        make_trajectory("csv", "a\0.csv", [res])


SECRET = "hunter2-7f3a"
#: Files whose refusal must not quote them: a secret in a data cell, in header cells, in the time column.
LEAKY = {
    "not a number": f"time,x_user,z_user\n0,0,{SECRET}\n",
    "missing column": f"time,x_user,{SECRET}\n0,0,0\n",
    "repeated column": f"time,x_user,z_user,{SECRET},{SECRET}\n0,0,0,1,1\n",
    "non-increasing time": "time,x_user,z_user\n86753.09,0,0\n86753.08,0,0\n",
    "ragged row": f"time,x_user,z_user\n0,0,0,{SECRET}\n",
    "not finite": "time,x_user,z_user\n0,0,-Infinity\n",
}


@pytest.mark.parametrize("case", [*LEAKY, "not UTF-8"])
def test_a_refused_csv_file_is_named_never_quoted(case: str, tmp_path: Path) -> None:
    path = tmp_path / "data.csv"
    if case == "not UTF-8":
        path.write_bytes(f"time,x_user,z_user\n0,0,{SECRET}\xff\n".encode("latin-1"))
    else:
        path.write_text(LEAKY[case])
    with pytest.raises(ValueError) as info:
        make_trajectory("csv", str(path))
    message = str(info.value)
    assert message.startswith(f"trajectory_file = {str(path)!r}: cannot use it as a CSV trajectory: ")
    for quoted in (SECRET, "86753", "Infinity", "\\xff"):
        assert quoted not in message, message
    expected = {
        "not a number": "CSV row 2, column z_user: not a number",
        "missing column": "the CSV file has no column z_user (found time, x_user and 1 other column)",
        "repeated column": "the CSV header names a column twice",
        "non-increasing time": "CSV time is not strictly increasing at row 3 (not after row 2)",
        "ragged row": "CSV row 2 has 4 fields, the header has 3",
        "not finite": "CSV row 2, column z_user: not finite",
        "not UTF-8": "it is not UTF-8 text",
    }
    assert expected[case] in message, message
