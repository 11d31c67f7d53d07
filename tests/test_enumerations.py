"""Choices are FMI 2.0 Enumerations (section 2.2.3): declared with described items, set by item value through FMI
and by item name through the master, the in-process engine, the floor and fmpy.ssp, with the same runs."""

from __future__ import annotations

import contextlib
import html
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from cosim.bench.floor import run_floor
from cosim.core.errors import FmuError, SystemDescriptionError, TailsitterError
from cosim.core.fmi import logging_callbacks
from cosim.core.master import simulate
from cosim.core.system import System
from cosim.interop import engines
from cosim.interop.crosscheck import compare_engines
from cosim.interop.ssp import export_ssp
from cosim.loop.inprocess import InProcessMaster
from cosim.loop.systems import closed_loop
from fmus.packaging import CATALOG

#: Every choice of every FMU (the parameters with a fixed set of allowed values).
CHOICES = {
    "MRACController": {
        "law",
        "barrier",
        "pp_gradient",
        "K_g_structure",
        "x_ref0_source",
        "output_sign",
        "output_y",
        "M_tilde_source",
        "integral_start",
        "design_model",
        "A_tilde_transient_source",
        "pitch_dead_zone",
    },
    "ThrustAllocator": {"large_error_thrust"},
    "QuadBiplane": {"actuation"},
    "Reference": {"trajectory"},
    "Wind": {"gust_shape"},
    "Motors": {"output"},
}
STOP, H = 0.05, 0.01
_LOGS: dict[str, list[tuple[str, str]]] = {}


def _md(fmu_dir: Path, ident: str) -> ET.Element:
    with zipfile.ZipFile(fmu_dir / f"{ident}.fmu") as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def test_every_choice_is_an_enumeration_with_one_described_item_per_value(fmu_dir: Path) -> None:
    """The XML of every FMU: each choice a ``<Enumeration declaredType start>`` of a SimpleType whose Items are the
    allowed values (1..n, a description each); the only String left is the Reference's trajectory_file; the FMU's
    documentation lists each item."""
    strings = set()
    for spec in CATALOG:
        ident = spec.model_identifier
        root = _md(fmu_dir, ident)
        types = {t.get("name"): t for t in root.findall("TypeDefinitions/SimpleType")}
        ports = {p.name: p for p in spec.ports()}
        chosen = {n for n, p in ports.items() if p.choices}
        assert chosen == CHOICES.get(ident, set()), ident
        assert set(types) == {ports[n].type_name for n in chosen}, ident
        with zipfile.ZipFile(fmu_dir / f"{ident}.fmu") as z:
            page = z.read("documentation/index.html").decode()
        for sv in root.findall("ModelVariables/ScalarVariable"):
            name, typed = sv.get("name"), sv[0]
            if typed.tag == "String":
                strings.add((ident, name))
            if name not in chosen:
                assert typed.tag != "Enumeration", (ident, name)
                continue
            port = ports[name]
            assert typed.tag == "Enumeration" and typed.get("declaredType") == port.type_name, (ident, name)
            assert typed.get("start") == str(port.choices.index(port.start) + 1), (ident, name)
            items = [(i.get("name"), i.get("value"), i.get("description")) for i in types[port.type_name].iter("Item")]
            assert [(n, v) for n, v, _ in items] == [(c, str(k)) for k, c in enumerate(port.choices, start=1)]
            assert [d for _, _, d in items] == list(port.items) and all(d.strip() for _, _, d in items), name
            for k, (item, _, text) in enumerate(items, start=1):
                assert f"<li>{k} <code>{html.escape(item)}</code>: {html.escape(text)}</li>" in page, (ident, item)
        md = read_model_description(str(fmu_dir / f"{ident}.fmu"))  # fmpy reads them as Enumerations
        assert {v.name for v in md.modelVariables if v.type == "Enumeration"} == chosen
    assert strings == {("Reference", "trajectory_file")}
    (law_type,) = [t for t in _md(fmu_dir, "MRACController").iter("SimpleType") if t.get("name") == "Law"]
    law = [i.get("name") for i in law_type.iter("Item")]
    assert law == ["mrac-pp", "mrac", "mrac-output", "mrac-pp-output"]  # the default first: start="1"


def _direct(fmu_dir: Path, tmp_path: Path, ident: str, name: str, value: int) -> tuple[list[int], np.ndarray | str]:
    """The FMU alone through fmpy's FMU2Slave, ``name`` set by fmi2SetInteger to ``value``: the value read back,
    and its Real outputs at t_0..t_n as the master records them (after initialization, after each step), or the
    error it logged when it refused the value at initialization."""
    md = read_model_description(str(fmu_dir / f"{ident}.fmu"))
    vars_ = {v.name: v for v in md.modelVariables}
    unzip = extract(str(fmu_dir / f"{ident}.fmu"), unzipdir=str(tmp_path / f"{ident}_{name}_{value}"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=ident, instanceName="direct")
    log: list[tuple[str, str]] = []
    callbacks = logging_callbacks(log)
    fmu.instantiate(callbacks=callbacks)
    fmu.setInteger([vars_[name].valueReference], [value])
    read_back = fmu.getInteger([vars_[name].valueReference])
    fmu.setupExperiment(startTime=0.0, stopTime=STOP)
    fmu.enterInitializationMode()
    try:
        fmu.exitInitializationMode()
    except FMICallException:
        fmu.freeInstance()
        return read_back, [text for level, text in log if level == "error"][-1]
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    rows = [fmu.getReal(outs)]
    for k in range(int(round(STOP / H))):
        fmu.doStep(k * H, H)
        rows.append(fmu.getReal(outs))
    fmu.terminate()
    fmu.freeInstance()
    return read_back, np.array(rows)


def _mastered(fmu_dir: Path, ident: str, name: str, value: object) -> np.ndarray | str:
    """The master's run of the FMU alone with ``name = value``, as :func:`_direct` returns it."""
    system = System({"unit": f"{ident}.fmu"}, [], {"unit": {name: value}})
    try:
        res = simulate(system, fmu_dir, STOP, H)
    except FmuError as exc:
        return str(exc).split(" initialization failed: ")[-1]
    assert res.completed, res.stop_reason
    md = read_model_description(str(fmu_dir / f"{ident}.fmu"))
    outs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return np.column_stack([res[f"unit.{o}"] for o in outs])


@pytest.mark.parametrize("ident", sorted(CHOICES))
def test_an_item_value_through_fmi_flies_as_the_item_name_through_the_master(
    fmu_dir: Path, tmp_path: Path, ident: str
) -> None:
    """fmi2SetInteger of item k of every choice (read back as k) gives the master's run with the item's name, to
    the bit, or the same refusal; for the controller, law item 2 ('mrac') differs from item 1 ('mrac-pp')."""
    spec = next(s for s in CATALOG if s.model_identifier == ident)
    runs = {}
    for port in (p for p in spec.ports() if p.choices):
        items = port.choices if ident != "Reference" else port.choices[:-1]  # 'csv' needs a file: test_bundle
        for k, item in enumerate(items, start=1):
            if port.name == "law" and k > 2:
                break  # the output-tracking laws solve an LMI at initialization (seconds): test_output_tracking
            read_back, direct = _direct(fmu_dir, tmp_path, ident, port.name, k)
            assert read_back == [k], (port.name, item)
            mastered = _mastered(fmu_dir, ident, port.name, item)
            if isinstance(direct, str):
                assert direct == mastered, (port.name, item)
            else:
                np.testing.assert_array_equal(direct, mastered, err_msg=item)
            runs[port.name, item] = direct
    if ident == "MRACController":
        assert not np.array_equal(runs["law", "mrac"], runs["law", "mrac-pp"])
        assert runs["barrier", "split"] == (
            "MRACController: K_g_structure = 'full' with barrier = 'split': one barrier per loop needs per-loop "
            "gains; set K_g_structure = 'block'"
        )
    if ident == "QuadBiplane":
        assert not np.array_equal(runs["actuation", "thrust"], runs["actuation", "direct-forces"])


def test_an_item_value_out_of_range_is_fmi2_error_naming_the_parameter_and_its_items(
    fmu_dir: Path, tmp_path: Path
) -> None:
    md = read_model_description(str(fmu_dir / "MRACController.fmu"))
    vr = next(v.valueReference for v in md.modelVariables if v.name == "law")
    unzip = extract(str(fmu_dir / "MRACController.fmu"), unzipdir=str(tmp_path / "c"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="MRACController", instanceName="range")
    log: list[tuple[str, str]] = []
    fmu.instantiate(callbacks=logging_callbacks(log))
    fmu.setInteger([vr], [2])
    for bad in (0, 5, -1):
        with pytest.raises(FMICallException) as info:
            fmu.setInteger([vr], [bad])
        assert info.value.status == 3  # fmi2Error, not fmi2Fatal
        assert [t for level, t in log if level == "error"][-1] == (
            f"MRACController: law = {bad} refused: law is an Enumeration of the items 1 'mrac-pp', 2 'mrac', "
            "3 'mrac-output', 4 'mrac-pp-output'; it stays 'mrac'"
        )
    assert fmu.getInteger([vr]) == [2]  # the refused values changed nothing
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, H)
    fmu.terminate()
    fmu.freeInstance()
    # the master refuses it before any FMU runs, in one line naming the items
    system = closed_loop().with_parameters({"controller.law": 7})
    with pytest.raises(
        SystemDescriptionError, match=r"^controller.law is an Enumeration: 7 is not one of mrac-pp \(1\)"
    ):
        InProcessMaster(system)


def test_the_in_process_engine_and_the_floor_set_choices_as_the_fmu_does(fmu_dir: Path) -> None:
    """law = 'mrac' (by name, or by item value 2) flies the FMU master's run to the bit in process and on the
    floor, and another run than 'mrac-pp'."""
    fmu = simulate(closed_loop().with_parameters({"controller.law": "mrac"}), fmu_dir, STOP, H)
    for law in ("mrac", 2):
        system = closed_loop().with_parameters({"controller.law": law, "allocator.large_error_thrust": "full"})
        with InProcessMaster(system) as master:
            inproc = master.run(STOP, H)
        floor = run_floor(system, STOP, H)
        for col in fmu.columns:
            np.testing.assert_array_equal(inproc[col], fmu[col], err_msg=col)
        for col in floor.columns:
            np.testing.assert_array_equal(floor[col], fmu[col], err_msg=col)
    with InProcessMaster(closed_loop()) as master:
        default = master.run(STOP, H)
    assert not np.array_equal(default["controller.M_y"], fmu["controller.M_y"])


def test_fmpy_ssp_sets_the_choices_of_the_ssv_without_the_string_patch(
    fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The .ssv names the items; fmpy.ssp, unpatched, sets them (by item value) and flies the master's run."""
    values = {
        "controller.law": "mrac",
        "allocator.large_error_thrust": "full",
        "reference.trajectory": "output-tracking",
    }
    system = closed_loop().with_parameters(values)
    ssp = export_ssp(system, fmu_dir, tmp_path / "loop.ssp", STOP, H)
    with zipfile.ZipFile(ssp) as z:
        assert '<ssv:Enumeration value="mrac" />' in z.read("resources/controller.ssv").decode()
    monkeypatch.setattr(engines, "_fmpy_strings", contextlib.nullcontext)  # fmpy.ssp as it is
    flown = engines.run("fmpy", ssp)
    assert flown.completed, flown.stop_reason
    master = simulate(system, fmu_dir, STOP, H, **engines.MASTER_OPTIONS["fmpy"])
    differences = engines.max_relative_differences(flown, master)
    assert len(differences) == len(flown.columns) and set(differences.values()) == {0.0}, differences
    # an archive whose .ssv names no item: one line naming the parameter, from every engine's runner
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(bad, "w") as dst:
        for m in src.infolist():
            data = src.read(m)
            if m.filename == "resources/controller.ssv":
                data = data.replace(b'value="mrac"', b'value="%s%n"')
            dst.writestr(m, data)
    allowed = "is not an item of its Enumeration (mrac-pp, mrac, mrac-output, mrac-pp-output)"
    for engine, says in (("fmpy", "controller.law"), ("libcosim", "bad.ssp: resources/controller.ssv: law")):
        with pytest.raises(TailsitterError) as info:
            engines.run(engine, bad)
        assert str(info.value) == f"{says} = '%s%n' {allowed}"


def test_libcosim_and_ecos_run_the_choices_as_integers_and_equal_the_master(fmu_dir: Path) -> None:
    """libcosim and ecos know no Enumeration: on the archive's Integer copy they apply law = mrac and the others
    (read back as item values) and fly the master's run on their protocol to the bit, which is not the default's."""
    values = {
        "controller.law": "mrac",
        "allocator.large_error_thrust": "full",
        "reference.trajectory": "output-tracking",
    }
    system = closed_loop().with_parameters({**values, "controller.K_hat0_scale": 1.0})
    rows = compare_engines(system, fmu_dir, 0.2, H, ("libcosim", "ecos"))
    for r in rows:
        assert r.engine_result.completed and len(r.engine_result.time) == 20, (r.engine, r.engine_result.stop_reason)
        assert r.differences and r.max_relative == 0.0, (r.engine, r.worst, r.max_relative)
    default = simulate(closed_loop().with_parameters({"controller.K_hat0_scale": 1.0}), fmu_dir, 0.2, H)
    assert not np.array_equal(default["controller.M_y"][1:], rows[0].engine_result["controller.M_y"])
