"""The allocator's hot module (fmus/allocator/core.py, issue #26): compiled and as Python to the bit, laid out as
ports.py, and within the hypot-to-sqrt shift of (62)-(64) as written with ``math.hypot`` (the previous code)."""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_native_plant import bits, compiled_and_python

from fmus.allocator import allocation
from fmus.allocator.ports import INPUTS, OUTPUTS, PORTS
from fmus.allocator.slave import ThrustAllocator

TMAX = math.radians(35.0)


@pytest.fixture(scope="module")
def cores(tmp_path_factory: pytest.TempPathFactory) -> tuple[ModuleType, ModuleType]:
    return compiled_and_python("fmus.allocator", tmp_path_factory.mktemp("allocator_core"))


def _outputs(core: ModuleType, u, l: float, theta_max: float, full: bool) -> np.ndarray:  # noqa: ANN001, E741
    out = np.zeros(len(core.OUTPUTS))
    core.AllocatorCore(l, theta_max, full).outputs(np.array(u, dtype=float), out)
    return out


# ------------------------------------------------------------------ layout
def test_the_core_layout_is_the_ports_declaration(cores: tuple[ModuleType, ModuleType]) -> None:
    for core in cores:
        assert core.INPUTS == tuple(p.name for p in INPUTS if p.kind == "Real")
        assert core.OUTPUTS == tuple(p.name for p in OUTPUTS if p.kind == "Real")


def test_each_input_is_read_at_its_port(cores: tuple[ModuleType, ModuleType]) -> None:
    """allocate() takes its arguments by name; the core's buffer by the port order: the same numbers."""
    named = {"F_X": 3.0, "F_Z": 4.0, "M_y": 0.7, "theta_cmd": 1.2, "theta": 1.1}
    expected = allocation.allocate(**named, l=0.5, theta_max=TMAX)
    for core in cores:
        out = _outputs(core, [named[n] for n in core.INPUTS], 0.5, TMAX, False)
        assert dict(zip(core.OUTPUTS, out.tolist(), strict=True)) == dict(
            zip(("T_upper", "T_lower", "T_hat", "case_63"), map(float, expected), strict=True)
        )


# ------------------------------------------------------- compiled == Python
anything = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
force = st.one_of(st.floats(-1e3, 1e3), anything)
angle = st.one_of(st.floats(-2 * math.pi, 2 * math.pi), anything)
params = st.tuples(st.floats(1e-3, 10.0), st.floats(0.0, math.pi / 2 - 1e-12), st.booleans())


@settings(max_examples=1000, deadline=None)
@given(u=st.tuples(force, force, force, angle, angle), par=params)
def test_compiled_equals_python_on_any_inputs(cores, u, par) -> None:  # noqa: ANN001
    compiled, python = (bits(_outputs(core, u, *par)) for core in cores)
    assert compiled == python


@settings(max_examples=500, deadline=None)
@given(a=anything, b=anything)
def test_norm_compiled_equals_python(cores, a: float, b: float) -> None:  # noqa: ANN001
    assert bits([cores[0].norm(a, b)]) == bits([cores[1].norm(a, b)])


def test_compiled_equals_python_along_a_sweep(cores: tuple[ModuleType, ModuleType]) -> None:
    """20000 inputs sweeping the error through +-theta_max and the moment through T_hat l: every case of (63)."""
    got = [[], []]
    for k in range(20000):
        t = k * 1e-3
        u = [8.0 * math.sin(0.7 * t), 20.0 * math.cos(0.3 * t), 6.0 * math.sin(1.1 * t), 1.2 * math.sin(0.5 * t), 0.3]
        for i, core in enumerate(cores):
            got[i].append(_outputs(core, u, 0.5, TMAX, k % 2 == 1))
    assert bits(np.ravel(got[0])) == bits(np.ravel(got[1]))
    assert {int(o[3]) for o in got[0]} == {1, 2, 3, 4, 5}


def test_the_bound_buffers_are_the_buffers_passed(cores: tuple[ModuleType, ModuleType]) -> None:
    for core in cores:
        free, tied = core.AllocatorCore(0.5, TMAX, True), core.AllocatorCore(0.5, TMAX, True)
        with pytest.raises(ValueError, match=r"no buffers are bound \(AllocatorCore.bind\)"):
            tied.bound_outputs()
        with pytest.raises(ValueError, match="the buffers have 5 and 3 entries, not 5 and 4"):
            tied.bind(np.zeros(5), np.zeros(3))
        inp, out, free_out = np.zeros(5), np.zeros(4), np.zeros(4)
        tied.bind(inp, out)
        for k in range(3000):
            inp[:] = [8.0 * math.sin(0.7 * k), 20.0 * math.cos(0.3 * k), 6.0 * math.sin(1.1 * k), math.sin(k), 0.3]
            free.outputs(inp, free_out)
            tied.bound_outputs()
            assert bits(out) == bits(free_out)


# ------------------------------------------ the previous (62) with math.hypot
def _hypot_allocation(F_X, F_Z, M_y, theta_cmd, theta, l, theta_max, full):  # noqa: ANN001, ANN202, N803, E741
    """(62)-(64) with |F| = math.hypot(F_X, F_Z), as fmus/allocator/allocation.py wrote it before issue #26."""
    err = theta_cmd - theta
    if abs(err) < theta_max:
        T_hat = math.hypot(F_X, F_Z) / math.cos(err) if F_Z >= 0.0 else abs(F_X) / math.cos(err)
    else:
        T_hat = math.hypot(F_X, F_Z)
    m_l = M_y / l
    if T_hat < abs(m_l):
        return (0.0, m_l, T_hat, 1) if M_y > 0.0 else (-m_l, 0.0, T_hat, 2)
    if abs(err) <= theta_max:
        return 0.5 * T_hat - 0.5 * m_l, 0.5 * T_hat + 0.5 * m_l, T_hat, 3
    a = abs(m_l)
    if full:
        return (0.5 * T_hat - 0.5 * a, 0.5 * T_hat + 0.5 * a, T_hat, 4) if err > theta_max else (
            0.5 * T_hat + 0.5 * a, 0.5 * T_hat - 0.5 * a, T_hat, 5
        )  # fmt: skip
    return (0.0, a, T_hat, 4) if err > theta_max else (a, 0.0, T_hat, 5)


finite = st.floats(allow_nan=False, allow_infinity=False, allow_subnormal=True)


@settings(max_examples=1000, deadline=None)
@given(a=finite, b=finite)
def test_norm_is_within_an_ulp_of_hypot_and_is_the_plain_formula_in_range(cores, a: float, b: float) -> None:  # noqa: ANN001
    h = math.hypot(a, b)
    for core in cores:
        n = core.norm(a, b)
        assert n == h or abs(n - h) <= math.ulp(h)  # equal: both inf beyond the largest double
        if 2.0**-480 <= max(abs(a), abs(b)) <= 2.0**480:
            assert n == math.sqrt(a * a + b * b)


@settings(max_examples=1000, deadline=None)
@given(u=st.tuples(force, force, force, angle, angle).filter(lambda u: all(map(math.isfinite, u))), par=params)
def test_the_thrusts_move_by_less_than_three_ulp_of_t_hat(cores, u, par) -> None:  # noqa: ANN001
    """norm() for hypot moves |F| by an ulp at most, so T_hat = |F| / cos(e) by less than 2 ulp(T_hat) before its
    rounding and 3 after, and the thrusts (T_hat / 2 -+ |M_y| / 2l, rounded) by as much; the row of (63)/(64)
    changes only if T_hat and |M_y|/l are that close."""
    before = _hypot_allocation(*u, *par)
    for core in cores:
        t_u, t_l, t_hat, case = _outputs(core, u, *par).tolist()
        tol = 3.0 * math.ulp(before[2])

        def near(a: float, b: float, tol: float = tol) -> bool:
            return a == b or abs(a - b) <= tol  # equal: both infinite, beyond the largest double

        assert near(t_hat, before[2])
        if case != before[3]:
            assert near(before[2], abs(u[2] / par[0]))
            continue
        assert near(t_u, before[0]) and near(t_l, before[1])


# ------------------------------------------------------------ the slave
def test_the_slave_is_the_core() -> None:
    vr = {port.name: i for i, port in enumerate(PORTS)}
    s = ThrustAllocator(instance_name="t")
    s.set_real([vr["l"], vr["theta_max"]], [0.25, 0.4])
    s.set_string([vr["large_error_thrust"]], ["full"])
    s.setup_experiment(0.0)
    s.initialize()
    core = allocation.core
    for k in range(300):
        u = [5.0 * math.sin(0.1 * k), 19.0 + math.cos(0.2 * k), 2.0 * math.sin(0.3 * k), 1.5 + math.sin(0.05 * k), 1.5]
        s.set_real([vr[n] for n in core.INPUTS], u)
        assert s.get_real([vr[n] for n in core.OUTPUTS]) == _outputs(core, u, 0.25, 0.4, True).tolist()
