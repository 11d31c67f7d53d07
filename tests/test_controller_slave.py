"""The FMI adapter ``MRACController``: a thin map onto StateTrackingController, refusals, steps, state, FMU."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fmus.common.ports import INPUT, OUTPUT, PARAMETER
from fmus.controller import ControllerParams, StateTrackingController
from fmus.controller.output_parameters import OutputParams
from fmus.controller.output_tracking import OutputTrackingController
from fmus.controller.parameters import SPECS
from fmus.controller.ports import PORTS
from fmus.controller.slave import E_TILDE, MRACController
from fmus.controller.state_tracking import OUTPUTS, PLANT_INPUTS, REFERENCE_INPUTS

INPUTS = dict(x=0.3, z=-0.2, vx=2.0, vz=-0.5, theta=1.3, q=0.1)  # the plant's, and the reference's:
INPUTS |= dict(x_user=1.0, z_user=-0.5, vx_user=0.5, vz_user=-0.1, ax_user=0.0, az_user=0.2)


def _slave(**params) -> MRACController:
    s = MRACController(instance_name="controller")
    vr = {name: i for i, name in enumerate(s._names)}
    for name, v in params.items():
        if isinstance(v, str):
            s.set_string([vr[name]], [v])
        else:
            s.set_real([vr[name]], [float(v)])
    s.setup_experiment(0.0)
    return s


def _set_inputs(s: MRACController, values: dict[str, float]) -> None:
    vr = {name: i for i, name in enumerate(s._names)}
    s.set_real([vr[n] for n in values], list(values.values()))


def _outputs(s: MRACController) -> dict[str, float]:
    vr = {name: i for i, name in enumerate(s._names)}
    return dict(zip(OUTPUTS, s.get_real([vr[n] for n in OUTPUTS]), strict=True))


def test_ports_declare_every_parameter_input_and_output() -> None:
    names = [p.name for p in PORTS]
    assert len(names) == len(set(names))
    assert [p.name for p in PORTS if p.causality == INPUT] == list(PLANT_INPUTS + REFERENCE_INPUTS)
    assert [p.name for p in PORTS if p.causality == OUTPUT] == OUTPUTS + list(E_TILDE)
    assert [p.name for p in PORTS if p.causality == PARAMETER] == [s.name for s in SPECS]
    law = next(p for p in PORTS if p.name == "law")
    assert law.kind == "String" and set(law.choices) == {"mrac", "mrac-pp", "mrac-output", "mrac-pp-output"}
    assert all(p.unit for p in PORTS if p.kind == "Real")


@pytest.mark.parametrize("law", ["mrac", "mrac-pp"])
def test_slave_is_a_thin_map_onto_the_pure_controller(law: str) -> None:
    s = _slave(law=law, x_ref0_source="parameter")
    _set_inputs(s, INPUTS)
    s.exit_initialization_mode()
    pure = StateTrackingController(ControllerParams.paper(law=law, x_ref0_source="parameter"))
    plant = {n: INPUTS[n] for n in PLANT_INPUTS}
    ref = {n: INPUTS[n] for n in REFERENCE_INPUTS}
    t = 0.0
    for _ in range(3):
        want = pure.outputs(t, plant, ref)
        got = _outputs(s)
        for name in OUTPUTS:
            assert got[name] == pytest.approx(want[name], rel=1e-14, abs=1e-14), name
        assert s.do_step(t, 0.01)
        pure.advance(t, 0.01)
        t += 0.01


def test_do_step_without_reading_outputs_holds_the_current_inputs() -> None:
    a, b = _slave(), _slave()
    for s in (a, b):
        _set_inputs(s, INPUTS)
        s.exit_initialization_mode()
    _outputs(a)  # a evaluates before its step, b does not
    assert a.do_step(0.0, 0.01) and b.do_step(0.0, 0.01)
    assert _outputs(a) == _outputs(b)


def test_host_setting_inputs_after_initialization_restarts_x_ref0() -> None:
    s = _slave()
    s.exit_initialization_mode()  # inputs at their start values (hover)
    _set_inputs(s, {"theta": 1.0, "x": 2.0})
    out = _outputs(s)
    assert (out["theta_ref"], out["x_ref"]) == (1.0, 2.0)  # x_ref(t0) = x_p(t0)
    assert out["eMe"] == 0.0


def test_exit_initialization_refuses_violated_hypotheses() -> None:
    with pytest.raises(ValueError, match=r"M\[1,2\] = 5.0 and M\[2,1\] = 1.0 differ by 4"):
        _slave(**{"M[1,2]": 5.0}).initialize()
    with pytest.raises(ValueError, match=r"K_g\(t0\) != K_e"):
        _slave(K_g0_scale=1.0).initialize()
    with pytest.raises(ValueError, match="is not one of"):
        _slave(barrier="both").initialize()


def test_do_step_fails_when_the_barrier_is_crossed() -> None:
    s = _slave(kappa_outer=0.05, kappa_inner=0.05)
    s.exit_initialization_mode()
    t, ok = 0.0, True
    for _ in range(200):
        _outputs(s)
        ok = s.do_step(t, 0.01)
        if not ok:
            break
        t += 0.01
    assert not ok
    assert any("h_e = " in m.msg and "constraint set (21)" in m.msg for m in s.log_queue)


def test_fmu_state_keeps_the_adaptive_gains() -> None:
    s = _slave()
    _set_inputs(s, INPUTS)
    s.exit_initialization_mode()
    _outputs(s)
    s.do_step(0.0, 0.01)
    saved = s._fmu_state_from_bytes(s._fmu_state_to_bytes(s._get_fmu_state()))
    s.do_step(0.01, 0.01)
    after = _outputs(s)
    s._set_fmu_state(saved)
    s.do_step(0.01, 0.01)
    assert _outputs(s) == after


def _item(path, name: str, item: str) -> int:  # noqa: ANN001 - a Path
    """The value of Enumeration ``name``'s item ``item`` in the FMU (fmpy's start_values take item values)."""
    from fmpy import read_model_description

    (var,) = [v for v in read_model_description(str(path)).modelVariables if v.name == name]
    return next(int(i.value) for i in var.declaredType.items if i.name == item)


def test_built_fmu_matches_the_pure_controller(tmp_path: Path) -> None:
    fmpy = pytest.importorskip("fmpy")
    from fmus.packaging import build_fmu, find

    path = build_fmu(find("MRACController"), tmp_path)
    inputs = np.array([(0.0, *INPUTS.values())], dtype=[("time", float)] + [(n, float) for n in INPUTS])
    res = fmpy.simulate_fmu(
        str(path),
        stop_time=0.05,
        step_size=0.01,
        output_interval=0.01,  # fmpy steps a co-simulation FMU at the output interval (else its DefaultExperiment's)
        input=inputs,
        start_values={"x_ref0_source": _item(path, "x_ref0_source", "parameter"), "law": _item(path, "law", "mrac-pp")},
        output=["F_X", "F_Z", "M_y", "theta_cmd", "K_norm", "theta_ref"],
    )
    pure = StateTrackingController(ControllerParams.paper(x_ref0_source="parameter"))
    plant = {n: INPUTS[n] for n in PLANT_INPUTS}
    ref = {n: INPUTS[n] for n in REFERENCE_INPUTS}
    for row in res:
        t = float(row["time"])
        want = pure.outputs(t, plant, ref)
        for name in ("F_X", "F_Z", "M_y", "theta_cmd", "K_norm", "theta_ref"):
            assert float(row[name]) == pytest.approx(want[name], rel=1e-12, abs=1e-12), (t, name)
        if t < 0.045:
            pure.advance(t, 0.01)
    assert math.isfinite(float(res["K_norm"][-1]))


@pytest.mark.parametrize("law", ["mrac-pp", "mrac-pp-output"])
def test_declared_output_dependencies_are_truthful(law: str) -> None:
    """Perturbing an input changes no output that is declared independent of it (at t0 and after a step)."""
    deps = {p.name: p.depends_on for p in PORTS if p.causality == OUTPUT}
    plant = {n: INPUTS[n] for n in PLANT_INPUTS}
    ref = {n: INPUTS[n] for n in REFERENCE_INPUTS}

    def make() -> StateTrackingController | OutputTrackingController:
        if law == "mrac-pp-output":  # x_ref(t0) at the plant's state: e~(t0) = 0 is inside (32)
            return OutputTrackingController(OutputParams.paper(law=law, K_hat0_scale=1.0))
        return StateTrackingController(ControllerParams.paper(law=law, x_ref0_source="parameter"))

    def run(name: str | None) -> dict[str, float]:
        c = make()
        c.outputs(0.0, plant, ref)
        c.advance(0.0, 0.01)
        p, r = dict(plant), dict(ref)
        if name in p:
            p[name] += 0.37
        elif name in r:
            r[name] += 0.37
        return c.outputs(0.01, p, r)

    base = run(None)
    for name in PLANT_INPUTS + REFERENCE_INPUTS:
        moved = run(name)
        for out, dep in deps.items():
            if out in base and dep != ("*",) and name not in dep:
                assert moved[out] == base[out], (name, out)
    if law == "mrac-pp-output":  # (14)/(38): u(t_k) sees y_cmd only through e_y,I, i.e. after a step
        assert run("x_user")["F_X"] == base["F_X"]
    else:
        assert run("x_user")["F_X"] != base["F_X"]  # the reference reaches the forces
