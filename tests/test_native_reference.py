"""The reference's hot module (fmus/reference/core.py, issue #26): compiled and as Python to the bit, laid out as
ports.py, the CSV table interpolated as ``numpy.interp`` (the previous code) to the bit."""

from __future__ import annotations

import bisect
import math
from array import array
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_native_plant import bits, compiled_and_python

from fmus.reference import trajectories
from fmus.reference.ports import OUTPUTS, PARAMETERS, PORTS
from fmus.reference.slave import Reference

TRAJECTORY = next(p for p in PARAMETERS if p.name == "trajectory")


@pytest.fixture(scope="module")
def cores(tmp_path_factory: pytest.TempPathFactory) -> tuple[ModuleType, ModuleType]:
    return compiled_and_python("fmus.reference", tmp_path_factory.mktemp("reference_core"))


def _analytic(core: ModuleType, name: str):  # noqa: ANN202
    kind = trajectories.KINDS[name]
    return core.ReferenceCore(kind, array("d", core.c1_table()) if kind == core.STATE_TRACKING_C1 else array("d"))


def _csv(core: ModuleType, time, x, z, optional):  # noqa: ANN001, ANN202
    return core.ReferenceCore(core.CSV, array("d", core.csv_table(time, x, z, optional)))


def _sample(reference, t: float) -> np.ndarray:  # noqa: ANN001
    out = np.zeros(6)
    reference.outputs(t, out)
    return out


# ------------------------------------------------------------------ layout
def test_the_core_layout_is_the_ports_declaration(cores: tuple[ModuleType, ModuleType]) -> None:
    for core in cores:
        assert core.OUTPUTS == tuple(p.name for p in OUTPUTS if p.kind == "Real")
        assert core.OUTPUTS == tuple(f"{f}_user" for f in trajectories.Sample._fields)
        assert core.CSV_OPTIONAL == trajectories.CSV_OPTIONAL
        # the kinds in the order of the Enumeration's items (valued 1, 2, ...)
        assert [trajectories.KINDS[item] for item in TRAJECTORY.choices] == list(range(len(trajectories.ITEMS)))
        assert tuple(TRAJECTORY.choices) == trajectories.ITEMS
        with pytest.raises(ValueError, match="no trajectory of kind 5"):
            core.ReferenceCore(5, array("d"))


# ------------------------------------------------------- compiled == Python
times = st.one_of(st.floats(-10.0, 120.0), st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True))


@settings(max_examples=500, deadline=None)
@given(t=times, name=st.sampled_from(trajectories.NAMES))
def test_compiled_equals_python_on_random_times(cores, t: float, name: str) -> None:  # noqa: ANN001
    compiled, python = (bits(_sample(_analytic(core, name), t)) for core in cores)
    assert compiled == python


@st.composite
def tables(draw):  # noqa: ANN001, ANN201
    time = sorted(set(draw(st.lists(st.floats(-20.0, 80.0, allow_subnormal=True), min_size=1, max_size=40))))
    value = st.one_of(st.floats(-1e3, 1e3), st.just(0.0), st.floats(-1e300, 1e300))
    n = len(time)
    x, z = (draw(st.lists(value, min_size=n, max_size=n)) for _ in range(2))
    optional = {
        name: draw(st.lists(value, min_size=n, max_size=n)) for name in trajectories.CSV_OPTIONAL if draw(st.booleans())
    }
    return time, x, z, optional


@settings(max_examples=300, deadline=None)
@given(table=tables(), probes=st.lists(times, max_size=20))
def test_compiled_csv_equals_python_and_numpy_interp(cores, table, probes) -> None:  # noqa: ANN001
    """Positions and given columns are numpy.interp's, velocities the segment slopes, at nodes and anywhere."""
    time, x, z, optional = table
    cases = [_csv(core, time, x, z, optional) for core in cores]
    for t in [*probes, *time]:
        got = [bits(_sample(c, t)) for c in cases]
        assert got[0] == got[1]
        i = bisect.bisect_right(time, t) - 1
        inner = 0 <= i < len(time) - 1
        expected = [
            np.interp(t, time, x),
            np.interp(t, time, z),
            (x[i + 1] - x[i]) / (time[i + 1] - time[i]) if inner else 0.0,
            (z[i + 1] - z[i]) / (time[i + 1] - time[i]) if inner else 0.0,
            0.0,
            0.0,
        ]
        for k, name in enumerate(trajectories.CSV_OPTIONAL):
            if name in optional:
                expected[2 + k] = np.interp(t, time, optional[name])
        assert got[0] == bits(expected)


def test_compiled_equals_python_along_every_trajectory(cores: tuple[ModuleType, ModuleType], tmp_path: Path) -> None:
    """t_k = k ms over [-1, 100] s for each trajectory and a CSV table with a vx column: every sample, to the bit."""
    grid = [k * 0.25 for k in range(0, 400)]
    rows = ["time,x_user,z_user,vx_user"] + [f"{t!r},{math.sin(t)!r},{-t / 7.0!r},{math.cos(t)!r}" for t in grid]
    path = tmp_path / "c1.csv"
    path.write_text("\n".join(rows) + "\n")
    table = trajectories.make_trajectory("csv", str(path)).table
    for name in (*trajectories.NAMES, "csv"):
        refs = [_analytic(core, name) if name != "csv" else core.ReferenceCore(core.CSV, table) for core in cores]
        samples = np.zeros((2, 101_001, 6))
        for k in range(-1000, 100_001):
            for i, ref in enumerate(refs):
                ref.outputs(k * 1e-3, samples[i, k + 1000])
        assert np.all(np.isfinite(samples)) and samples[0].tobytes() == samples[1].tobytes(), name


def test_the_bound_buffer_is_the_buffer_passed(cores: tuple[ModuleType, ModuleType]) -> None:
    for core in cores:
        for name in trajectories.NAMES:
            free, tied = _analytic(core, name), _analytic(core, name)
            with pytest.raises(ValueError, match=r"no buffer is bound \(ReferenceCore.bind\)"):
                tied.bound_outputs(0.0)
            with pytest.raises(ValueError, match="the output buffer has 5 entries, not 6"):
                tied.bind(np.zeros(5))
            out = np.zeros(6)
            tied.bind(out)
            for k in range(-10, 6000):
                tied.bound_outputs(k * 0.01)
                assert bits(out) == bits(_sample(free, k * 0.01))


# ------------------------------------------------------------ the wrappers
def test_the_wrappers_are_the_core(cores: tuple[ModuleType, ModuleType]) -> None:
    """trajectories' functions return the core's samples (the existing tests pin their values), as floats."""
    core = trajectories.core
    for name in trajectories.NAMES:
        f, ref = trajectories.make_trajectory(name), _analytic(core, name)
        for k in range(-100, 9000):
            t = k * 0.0107
            sample = f(t)
            assert all(type(v) is float for v in sample)
            assert bits(sample) == bits(_sample(ref, t)), (name, t)
    knots = ((0.0, 1.0), (1.0, 3.0), (4.0, -2.0))
    table = array("d", core.polyline_table(knots, 0.5))
    for k in range(-10, 600):
        out = np.zeros(6)
        core.blended(k * 0.01, table, 0, out, 0)
        assert trajectories.blended_polyline(k * 0.01, knots, 0.5) == (out[0], out[2], out[4])


def test_the_slave_is_the_core(tmp_path: Path) -> None:
    vr = {port.name: i for i, port in enumerate(PORTS)}
    path = tmp_path / "t.csv"
    path.write_text("time,x_user,z_user,az_user\n0,0,0,1\n2,4,-1,0\n5,4,-3,2\n")
    for name, file in [*((n, "") for n in trajectories.NAMES), ("csv", str(path))]:
        s = Reference(instance_name="t")
        s.set_string([vr["trajectory"], vr["trajectory_file"]], [name, file])
        s.setup_experiment(0.5)
        s.initialize()
        ref = trajectories.reference_core(name, file)
        t = 0.5
        for _ in range(300):
            assert s.get_real([vr[n] for n in trajectories.core.OUTPUTS]) == _sample(ref, t).tolist()
            assert s.do_step(t, 0.25)
            t += 0.25
