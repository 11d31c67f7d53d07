"""The plant's hot module (fmus/plant/core.py, issue #26): compiled and as Python to the bit, laid out as ports.py.

The compiled module is the one :func:`fmus.common.native.load` takes; where it runs the module as Python
(``TAILSITTER_NATIVE=0``, a stale or missing extension), :func:`compiled_and_python` loads the extension beside
the source if its stamp matches, else compiles a copy in a temporary folder, and skips only if that is
impossible. The previous implementation was :func:`fmus.common.integrate.rk4` of the right-hand side written
from (42)-(47), (51)-(53): :func:`_paper_rhs` is that formula, in the plant's order of operations.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import json
import math
import shutil
import struct
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fmus.common import native
from fmus.common.integrate import FloatDerivative, rk4
from fmus.plant import dynamics
from fmus.plant.dynamics import STATE_NAMES, PlantParameters
from fmus.plant.ports import INPUTS, OUTPUTS, PHYSICAL, PORTS
from fmus.plant.slave import QuadBiplane

_PAIRS: dict[str, tuple[ModuleType, ModuleType]] = {}


def _load_extension(fullname: str, path: Path) -> ModuleType:
    loader = importlib.machinery.ExtensionFileLoader(fullname, str(path))
    spec = importlib.util.spec_from_file_location(fullname, path, loader=loader)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def compiled_and_python(package: str, tmp: Path) -> tuple[ModuleType, ModuleType]:
    """``(compiled, python)`` copies of ``package.core``; skips the test if it cannot be compiled here."""
    if package in _PAIRS:
        return _PAIRS[package]
    python = native.load_python(package, "core")
    loaded = native.load(package, "core")
    if native.compiled(loaded):
        compiled = loaded
    else:
        py = Path(importlib.import_module(package).__file__ or "").parent / "core.py"
        ext = native.extension_path(py)
        try:
            fresh = ext is not None and json.loads(native.stamp_path(ext).read_text())["source_sha256"] == (
                native.source_digest(py)
            )
        except (OSError, ValueError, KeyError):
            fresh = False
        if not fresh:
            from fmus.packaging.native import NativeBuildError, compile_module

            copy = tmp / "fmus" / package.split(".")[1]
            copy.mkdir(parents=True)
            for folder in (tmp / "fmus", copy):
                (folder / "__init__.py").write_text("")
            for name in ("core.py", "core.pxd"):
                shutil.copy2(py.with_name(name), copy / name)
            try:
                ext = compile_module(copy / "core.py", tmp)
            except NativeBuildError as exc:
                pytest.skip(f"{package}.core cannot be compiled on this host: {exc}")
        assert ext is not None
        compiled = _load_extension(f"{package}.core", ext)
    assert native.compiled(compiled) and not native.compiled(python)
    _PAIRS[package] = (compiled, python)
    return compiled, python


@pytest.fixture(scope="module")
def cores(tmp_path_factory: pytest.TempPathFactory) -> tuple[ModuleType, ModuleType]:
    return compiled_and_python("fmus.plant", tmp_path_factory.mktemp("plant_core"))


def bits(values) -> bytes:  # noqa: ANN001
    """The bytes of a sequence of doubles, every NaN as one (C and CPython may differ in a NaN's payload)."""
    return b"".join(struct.pack("<d", math.nan if math.isnan(v) else float(v)) for v in values)


# ------------------------------------------------------------------ layout
def test_the_core_layout_is_the_ports_declaration(cores: tuple[ModuleType, ModuleType]) -> None:
    for core in cores:
        assert core.INPUTS == tuple(p.name for p in INPUTS if p.kind == "Real")
        assert core.OUTPUTS == tuple(p.name for p in OUTPUTS if p.kind == "Real")
        assert core.STATE == (*STATE_NAMES, "w_x", "w_z")
        assert core.OUTPUTS[: len(STATE_NAMES)] == STATE_NAMES
        assert core.OUTPUTS[len(STATE_NAMES) :] == dynamics.Aero._fields
        assert len(core.CONSTANTS) == len(PlantParameters().constants) == len(PHYSICAL)


def test_each_input_acts_where_its_port_says(cores: tuple[ModuleType, ModuleType]) -> None:
    """Set one named input at a time: the core reads it at its port's place, and only where it should act."""
    p = PlantParameters.table2()
    s0 = [1.0, -2.0, 3.0, -0.5, 1.2, 0.3]
    for core in cores:
        names = core.INPUTS
        for direct, acting in (
            (False, {"T_upper", "T_lower", "w_x", "w_z"}),
            (True, {"F_X", "F_Z", "M_y", "w_x", "w_z"}),
        ):
            base = core.PlantCore(p.constants, 1e-3, direct, s0, (0.0, 0.0))
            base.advance(np.zeros(len(names)), 0.01)
            for name in names:
                plant = core.PlantCore(p.constants, 1e-3, direct, s0, (0.0, 0.0))
                inp = np.zeros(len(names))
                inp[names.index(name)] = 2.5
                plant.advance(inp, 0.01)
                moved = plant.get_state()[:6] != base.get_state()[:6]
                assert moved == (name in acting), (direct, name)
                held = plant.get_state()[6:]
                assert held == [2.5 if name == "w_x" else 0.0, 2.5 if name == "w_z" else 0.0]


# ------------------------------------------------------- compiled == Python
params = st.builds(
    PlantParameters,
    m=st.floats(0.1, 20.0),
    I_y=st.floats(0.01, 2.0),
    l=st.floats(0.05, 2.0),
    rho=st.floats(0.0, 2.0),
    S=st.floats(0.0, 2.0),
    g=st.floats(0.0, 20.0),
    C_l0=st.floats(0.0, 0.1),
    C_la=st.floats(-1.0, 1.0),
    C_d0=st.floats(0.0, 0.5),
    C_da=st.floats(0.0, 1.0),
    C_m0=st.floats(0.0, 0.1),
    C_ma=st.floats(-0.5, 0.5),
)
speed = st.floats(-40.0, 40.0, allow_subnormal=True)
state = st.tuples(
    st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), speed, speed, st.floats(-10.0, 10.0), st.floats(-20.0, 20.0)
)
inputs = st.tuples(*(st.floats(-60.0, 60.0) for _ in range(5)), st.floats(-15.0, 15.0), st.floats(-15.0, 15.0))
wind = st.tuples(st.floats(-15.0, 15.0), st.floats(-15.0, 15.0))
step = st.floats(1e-4, 0.05)
h_max = st.sampled_from([1e-3, 2.5e-3, 1e-2, 3e-4])


@settings(max_examples=300, deadline=None)
@given(p=params, s=state, u=inputs, w=wind, h=step, hm=h_max, direct=st.booleans())
def test_compiled_equals_python_on_random_steps(cores, p, s, u, w, h, hm, direct) -> None:  # noqa: ANN001
    got = []
    for core in cores:
        plant = core.PlantCore(p.constants, hm, direct, s, w)
        out0, out1 = np.zeros(len(core.OUTPUTS)), np.zeros(len(core.OUTPUTS))
        plant.outputs(out0)
        try:  # a diverging draw (a small I_y, a large moment) raises where cos meets an infinite theta
            plant.advance(np.array(u), h)
            raised = None
        except ValueError as exc:
            raised = str(exc)
        plant.outputs(out1)
        plant.hold(u[0], u[1], u[2], *w)
        got.append((raised, bits([*out0, *out1, *plant.get_state(), *plant.rhs(*s[2:])])))
    assert got[0] == got[1]


wild = st.floats(allow_nan=False, allow_infinity=False, allow_subnormal=True)


@settings(max_examples=300, deadline=None)
@given(s=st.tuples(*(wild for _ in range(6))), u=st.tuples(*(wild for _ in range(7))), direct=st.booleans())
def test_compiled_equals_python_on_any_finite_values(cores, s, u, direct) -> None:  # noqa: ANN001
    """Overflow, inf - inf and infinite angles inside the step: the same NaNs, the same refusals."""
    got = []
    for core in cores:
        plant = core.PlantCore(PlantParameters.table2().constants, 1e-3, direct, s, (0.0, 0.0))
        try:
            plant.advance(np.array(u), 2e-3)
            raised = None
        except ValueError as exc:
            raised = str(exc)
        out = np.zeros(len(core.OUTPUTS))
        plant.outputs(out)
        got.append((raised, bits([*out, *plant.get_state()])))
    assert got[0] == got[1]


def _schedule(k: int) -> list[float]:
    """Time-varying inputs of a 6 s flight: thrusts, commanded forces and a gusty wind."""
    t = k * 1e-3
    return [
        10.0 + 2.0 * math.sin(1.7 * t),
        10.2 + 2.0 * math.cos(1.3 * t),
        3.0 * math.sin(0.9 * t),
        19.0 + math.cos(2.1 * t),
        0.2 * math.sin(3.1 * t),
        -3.0 + 2.0 * math.sin(0.7 * t),
        1.5 * math.cos(1.9 * t),
    ]


@pytest.mark.parametrize("direct", [False, True])
def test_compiled_equals_python_along_a_flight(cores: tuple[ModuleType, ModuleType], direct: bool) -> None:
    """6000 steps of 1 ms from a backward flight (alpha jumps between -pi and pi on the way), every output."""
    p = PlantParameters.table2()
    plants = [core.PlantCore(p.constants, 1e-3, direct, [0.0, 0.0, -8.0, -3.0, 1.4, 0.0], (0.0, 0.0)) for core in cores]
    outs = [np.zeros(11), np.zeros(11)]
    alpha_signs = set()
    for k in range(6000):
        inp = np.array(_schedule(k))
        for plant, out in zip(plants, outs, strict=True):
            plant.outputs(out)
            plant.advance(inp, 1e-3)
        assert bits(outs[0]) == bits(outs[1]), k
        alpha_signs.add(math.copysign(1.0, outs[0][6]))
    assert bits(plants[0].get_state()) == bits(plants[1].get_state())
    assert np.all(np.isfinite(outs[0])) and alpha_signs == {1.0, -1.0}


# ------------------------------------------------- the previous implementation
def _paper_rhs(p: PlantParameters, thrust: float | None, f_x: float, f_z: float, m_y: float, w_x: float, w_z: float):  # noqa: ANN202
    """(42), (43), (46) with (44), (45), (51)-(53) in a wind, as printed, in the plant's order of operations."""

    def f(_t, _x, _z, vx, vz, theta, q):  # noqa: ANN001, ANN202
        fx, fz = (f_x, f_z) if thrust is None else (thrust * math.cos(theta), thrust * math.sin(theta))
        va_x, va_z = vx - w_x, vz - w_z
        alpha = math.atan2(va_z + 0.0, va_x + 0.0)
        qbar_s = 0.5 * p.rho * (va_x * va_x + va_z * va_z) * p.S
        lift, drag = qbar_s * (p.C_l0 + p.C_la * alpha), qbar_s * (p.C_d0 + p.C_da * alpha)
        m_a = qbar_s * p.l * (p.C_m0 + p.C_ma * alpha)
        sg, cg = math.sin(theta - alpha), math.cos(theta - alpha)
        return (
            vx,
            vz,
            (fx - lift * sg - drag * cg) / p.m,
            (-fz + p.m * p.g - lift * cg + drag * sg) / p.m,
            q,
            (m_y - m_a) / p.I_y,
        )

    return f


@settings(max_examples=200, deadline=None)
@given(p=params, s=state, u=inputs, h=step, hm=h_max, direct=st.booleans())
def test_both_equal_rk4_of_the_papers_equations(cores, p, s, u, h, hm, direct) -> None:  # noqa: ANN001
    t_u, t_l, F_X, F_Z, M_y, w_x, w_z = u
    if direct:
        f = _paper_rhs(p, None, F_X, F_Z, M_y, w_x, w_z)
    else:
        f = _paper_rhs(p, t_u + t_l, 0.0, 0.0, p.l * (t_l - t_u), w_x, w_z)
    try:  # a diverging draw (a small I_y, a large moment) raises where cos meets an infinite theta
        expected: bytes | str = bits(rk4(FloatDerivative(f), 0.0, np.array(s), h, hm))
    except ValueError as exc:
        expected = str(exc)
    for core in cores:
        plant = core.PlantCore(p.constants, hm, direct, s, (0.0, 0.0))
        try:
            plant.advance(np.array(u), h)
            got: bytes | str = bits(plant.get_state()[:6])
        except ValueError as exc:
            got = str(exc)
        assert got == expected


def test_an_infinite_angle_is_refused_as_python_refuses_it(cores: tuple[ModuleType, ModuleType]) -> None:
    """Python's cos(inf) raises; the core raises the same in both, keeps the state and holds the new wind."""
    s = [0.0, 0.0, 1.0, 0.0, math.inf, 0.0]
    f = _paper_rhs(PlantParameters(), 20.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="^math domain error$"):
        rk4(FloatDerivative(f), 0.0, np.array(s), 1e-3, 1e-3)
    for core in cores:
        for direct in (False, True):
            plant = core.PlantCore(PlantParameters().constants, 1e-3, direct, s, (0.0, 0.0))
            with pytest.raises(ValueError, match="^math domain error$"):
                plant.advance(np.array([10.0, 10.0, 0.0, 19.6, 0.0, 1.5, -0.5]), 1e-3)
            assert plant.get_state() == [*s, 1.5, -0.5]
            with pytest.raises(ValueError, match="^math domain error$"):
                plant.rhs(1.0, 0.0, -math.inf, 0.0)
        with pytest.raises(ValueError, match="h_max"):
            core.PlantCore(PlantParameters().constants, 0.0, False, s, (0.0, 0.0))
        plant = core.PlantCore(PlantParameters().constants, 1e-3, False, [0.0] * 6, (0.0, 0.0))
        for h in (math.nan, math.inf, 1e10):
            with pytest.raises(ValueError, match="substeps"):
                plant.advance(np.zeros(7), h)


@pytest.mark.parametrize("direct", [False, True])
def test_the_bound_buffers_are_the_buffers_passed(cores: tuple[ModuleType, ModuleType], direct: bool) -> None:
    """bind() once, then bound_outputs()/bound_advance(h): the numbers of outputs(out)/advance(inp, h), to the bit."""
    p = PlantParameters.table1()
    for core in cores:
        free, tied = (
            core.PlantCore(p.constants, 1e-3, direct, [0.0, 0.0, 4.0, 0.0, 1.4, 0.0], (0.5, 0.0)) for _ in "ab"
        )
        inp, out, free_out = np.zeros(7), np.zeros(11), np.zeros(11)
        tied.bind(inp, out)
        for k in range(2000):
            free.outputs(free_out)
            tied.bound_outputs()
            assert bits(out) == bits(free_out), k
            inp[:] = _schedule(k)
            free.advance(inp.copy(), 2e-3)
            tied.bound_advance(2e-3)
        assert free.get_state() == tied.get_state()


def test_buffers_shorter_than_the_ports_are_refused(cores: tuple[ModuleType, ModuleType]) -> None:
    for core in cores:
        plant = core.PlantCore(PlantParameters().constants, 1e-3, False, [0.0] * 6, (0.0, 0.0))
        with pytest.raises(ValueError, match=r"no buffers are bound \(PlantCore.bind\)"):
            plant.bound_outputs()
        with pytest.raises(ValueError, match=r"no buffers are bound"):
            plant.bound_advance(1e-3)
        with pytest.raises(ValueError, match="the buffers have 7 and 10 entries, not 7 and 11"):
            plant.bind(np.zeros(7), np.zeros(10))
        with pytest.raises(ValueError, match="output buffer has 10 entries, not 11"):
            plant.outputs(np.zeros(10))
        with pytest.raises(ValueError, match="input buffer has 6 entries, not 7"):
            plant.advance(np.zeros(6), 1e-3)
        with pytest.raises(ValueError, match="8 entries"):
            plant.set_state([0.0] * 7)


def test_aero_is_the_cores_and_tells_signed_zero_parameters_apart() -> None:
    """aero() keeps a core per parameter set: -0.0 and 0.0 coefficients give the signs of zero a fresh core gives."""
    s = [0.0, 0.0, 3.0, 0.0, 1.2, 0.0]
    for p in (PlantParameters(C_l0=0.0, C_la=0.0), PlantParameters(C_l0=-0.0, C_la=-0.0)):
        out = np.zeros(11)
        dynamics.core.PlantCore(p.constants, 1e-3, False, s, (0.0, 0.0)).outputs(out)
        assert bits(dynamics.aero(np.array(s), p)) == bits(out[6:])
        assert math.copysign(1.0, dynamics.aero(np.array(s), p).L) == math.copysign(1.0, p.C_l0)


# ------------------------------------------------------------ the slave
def test_the_slave_is_the_core() -> None:
    """The FMU's values in, the core's numbers out: 500 steps of the schedule through set_real/do_step/get_real."""
    vr = {port.name: i for i, port in enumerate(PORTS)}
    s = QuadBiplane(instance_name="t")
    s.set_real([vr["theta0"], vr["vx0"], vr["C_l0"]], [1.4, 4.0, 0.005])
    s.setup_experiment(0.0)
    s.initialize()
    p = PlantParameters(C_l0=0.005)
    plant = dynamics.core.PlantCore(p.constants, 1e-3, False, [0.0, 0.0, 4.0, 0.0, 1.4, 0.0], (0.0, 0.0))
    out = np.zeros(11)
    names = [port.name for port in INPUTS]
    for k in range(500):
        plant.outputs(out)
        assert s.get_real([vr[n] for n in dynamics.core.OUTPUTS]) == out.tolist()
        u = _schedule(k)
        s.set_real([vr[n] for n in names], u)
        assert s.do_step(k * 1e-3, 1e-3)
        plant.advance(np.array(u), 1e-3)
    assert s.model_state() == plant.get_state()
