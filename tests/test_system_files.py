"""System files are untrusted: a component name is an identifier, an unknown key is refused with a suggestion,
every refusal is one line naming what is wrong, and no FMU is unpacked outside the master's folder (issue #23)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.core.errors import SystemDescriptionError
from cosim.core.fmi import FmiStepper, unpack_folder
from cosim.core.system import NAME_RULE, NAME_RULE_TEXT, parse, to_json
from cosim.loop.disturbances import Disturbances
from cosim.loop.systems import BUILTIN, closed_loop, load

PLANT = {"plant": "QuadBiplane"}
KNOWN = "known: components, connections, parameters, recording, system, disturbances"


def _load(tmp_path: Path, content: object) -> object:
    path = tmp_path / "sys.json"
    path.write_text(json.dumps(content))
    return load(path)


def _refusal(tmp_path: Path, content: object) -> str:
    with pytest.raises(SystemDescriptionError) as info:
        _load(tmp_path, content)
    message = str(info.value)
    assert "\n" not in message
    return message


# ------------------------------------------------------------------ component names
@pytest.mark.parametrize(
    ("name", "shown"),
    [
        ("../../evil", "'../../evil'"),
        ("a/b", "'a/b'"),
        ("a\\b", "'a\\\\b'"),
        ("..", "'..'"),
        ("", "''"),
        ("plant.x", "'plant.x'"),  # split_name would cut it at the dot: refused, not mis-connected
        ("pl\x1bant", "'pl\\x1bant'"),  # a terminal escape is shown escaped, never sent to the terminal
        ("new\nline", "'new\\nline'"),
        ("1plant", "'1plant'"),
        ("pl\u00e4nt", "'pl\u00e4nt'"),
        ("my-plant", "'my-plant'"),
        ("x" * 65, f"'{'x' * 59}... (67 characters)"),
    ],
)
def test_a_component_name_outside_the_rule_is_refused_naming_it_and_the_rule(
    tmp_path: Path, name: str, shown: str
) -> None:
    message = _refusal(tmp_path, {"components": {name: "QuadBiplane"}, "connections": []})
    assert message == f"sys: component {shown}: a component name is {NAME_RULE_TEXT}"


def test_the_project_names_and_the_longest_name_fit_the_rule(tmp_path: Path) -> None:
    every = closed_loop(Disturbances("dryden", True, True))
    assert set(every.components) == {"reference", "controller", "allocator", "plant", "wind", "sensors", "motors"}
    assert parse(to_json(every)).components == every.components
    for builtin in BUILTIN.values():
        assert parse(to_json(builtin())).components == builtin().components
    longest = "_" + "x" * 63
    assert list(_load(tmp_path, {"components": {longest: "QuadBiplane"}, "connections": []}).components) == [longest]


def test_an_fmu_is_unpacked_inside_the_master_folder_whatever_the_name(fmu_dir: Path, tmp_path: Path) -> None:
    """A System built in Python is not checked: its FMU still lands in a sanitized child of the folder."""
    unpack = tmp_path / "a" / "b"
    unpack.mkdir(parents=True)
    stepper = FmiStepper("../../evil", fmu_dir / "QuadBiplane.fmu", unpack)
    assert not (tmp_path / "evil").exists()
    (inside,) = unpack.iterdir()
    assert Path(stepper._unzip) == inside.resolve()  # noqa: SLF001
    assert inside.name.startswith("______evil_") and (inside / "modelDescription.xml").is_file()


def test_an_fmu_with_an_illegal_member_path_is_refused_naming_the_component(fmu_dir: Path, tmp_path: Path) -> None:
    import shutil
    import zipfile

    fake = tmp_path / "Fake.fmu"
    shutil.copy(fmu_dir / "QuadBiplane.fmu", fake)
    with zipfile.ZipFile(fake, "a") as archive:
        archive.writestr("resources\\x.txt", "a backslash, which ZIP names may not hold (APPNOTE 4.4.17)")
    with pytest.raises(SystemDescriptionError) as info:
        FmiStepper("plant", fake, tmp_path / "unpack")
    assert str(info.value).startswith("component plant: Fake.fmu cannot be unpacked: Illegal path resources\\x.txt")


def test_the_unpack_folder_is_a_child_and_two_names_get_two_folders(tmp_path: Path) -> None:
    assert unpack_folder(tmp_path, "plant") == tmp_path.resolve() / "plant"
    folders = {unpack_folder(tmp_path, n) for n in ("a.b", "a_b", "a/b", "..", "", ".", "/", "\x00")}
    assert len(folders) == 8
    assert all(f.parent == tmp_path.resolve() and f.name not in ("", ".", "..") for f in folders)


# ------------------------------------------------------------------ unknown keys and bad values
@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (
            {"components": PLANT, "connections": [], "paramters": {"plant.m": 2.0}},
            f"paramters: unknown key (did you mean 'parameters'? {KNOWN})",
        ),
        (  # was "auto" connections without a word
            {"components": PLANT, "conections": []},
            f"conections: unknown key (did you mean 'connections'? {KNOWN})",
        ),
        (  # a file naming a built-in never reaches core's parse: refused on reading
            {"system": "closed-loop", "paramters": {"plant.m": 2.0}},
            f"paramters: unknown key (did you mean 'parameters'? {KNOWN})",
        ),
        (
            {"components": PLANT, "connections": [], "disturbance": {"wind": "gust"}},
            f"disturbance: unknown key (did you mean 'disturbances'? {KNOWN})",
        ),
        ({"components": PLANT, "colour": "red"}, f"colour: unknown key ({KNOWN})"),
        ({"components": PLANT, "a b": 1}, f"'a b': unknown key ({KNOWN})"),
    ],
)
def test_an_unknown_key_is_refused_with_the_closest_known_key(tmp_path: Path, content: dict, expected: str) -> None:
    assert _refusal(tmp_path, content) == f"{tmp_path / 'sys.json'}: {expected}"


def test_core_parse_refuses_an_unknown_key_and_leaves_the_loop_keys_to_its_caller() -> None:
    with pytest.raises(SystemDescriptionError) as info:
        parse({"components": PLANT, "paramters": {}}, "s", also=())
    assert (
        str(info.value)
        == "s: paramters: unknown key (did you mean 'parameters'? known: components, connections, parameters, "
        "recording)"
    )
    assert parse({"components": PLANT, "disturbances": {}}).components == {"plant": "QuadBiplane.fmu"}


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (
            {"components": {"plant": 3}},
            'component plant: the FMU must be a file name or path such as "QuadBiplane", not 3',
        ),
        (
            {"components": {"plant": ""}},
            "component plant: the FMU must be a file name or path such as \"QuadBiplane\", not ''",
        ),
        (
            {"components": {"plant": "Quad\x00"}},
            "component plant: the FMU must be a file name or path such as \"QuadBiplane\", not 'Quad\\x00'",
        ),
        (
            {"components": PLANT, "parameters": {"plant.m": [2.0]}},
            "parameter plant.m: the value must be a number, a string or true/false, not [2.0]",
        ),
        (
            {"components": PLANT, "parameters": {"plant.m": None}},
            "parameter plant.m: the value must be a number, a string or true/false, not null",
        ),
        (
            {"components": PLANT, "connections": [["plant.z", 5]]},
            'each connection must be ["src.output", "dst.input"], got ["plant.z", 5]',
        ),
        (
            {"components": PLANT, "connections": [["plant.z", "x" * 100, "y"]]},
            f'each connection must be ["src.output", "dst.input"], got ["plant.z", "{"x" * 47}... (120 characters)',
        ),
        (
            {"components": PLANT, "connections": [["plant.z", "wing\x1b[2J.x"]]},
            "connection plant.z -> 'wing\\x1b[2J.x': no component 'wing\\x1b[2J'",
        ),
        ({"components": PLANT, "parameters": {"plant": 1.0}}, "'plant' is not of the form <component>.<variable>"),
    ],
)
def test_a_bad_value_is_refused_in_one_line_naming_it(tmp_path: Path, content: dict, expected: str) -> None:
    assert _refusal(tmp_path, content) == f"sys: {expected}"


JSON = st.recursive(
    st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3),
    max_leaves=8,
)
NAMES = st.sampled_from(["plant", "allocator", "../x", "a.b", "", "plant.z", "plant.m", "allocator.T_upper", "x"])
FILES = st.fixed_dictionaries(
    {},
    optional={
        "components": st.dictionaries(NAMES, st.sampled_from(["QuadBiplane", "", 3, None]) | JSON, max_size=3),
        "connections": st.just("auto") | st.lists(st.lists(NAMES, max_size=3) | JSON, max_size=3),
        "parameters": st.dictionaries(NAMES, JSON, max_size=3) | JSON,
        "system": st.sampled_from(["closed-loop", "open-loop", "x"]) | JSON,
        "disturbances": JSON,
        "paramters": JSON,
    },
)


@settings(max_examples=150, deadline=None)
@given(content=FILES | JSON)
def test_any_json_is_a_system_or_one_line_naming_the_file(content: object) -> None:
    try:
        system = parse(content, "fuzz")
    except SystemDescriptionError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("fuzz: "), str(exc)
        return
    assert all(NAME_RULE.fullmatch(n) for n in system.components)
    assert all(c in system.components for c in system.parameters)


def test_the_cli_refuses_a_bad_component_name_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cosim.cli import main

    path = tmp_path / "evil.json"
    path.write_text(json.dumps({"components": {"../../evil": "QuadBiplane"}, "connections": []}))
    assert main(["simulate", "--system", str(path), "--engine", "inprocess", "--dry-run", "--out", "r"]) == 2
    assert (
        capsys.readouterr().err
        == f"tailsitter: error: evil: component '../../evil': a component name is {NAME_RULE_TEXT}\n"
    )
