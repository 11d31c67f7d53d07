"""Every option of every running subcommand, fuzzed: a valid value passes, anything else is one line naming
the option (or the variable) with exit status 2, never a traceback (``--dry-run``: everything checked, nothing run)."""

from __future__ import annotations

import string
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.cli import main

#: Values a user might type: empty, NaN, infinities, negative, huge, tiny, words, format strings, non-ASCII.
NASTY = st.sampled_from(
    ["", " ", "nan", "NaN", "inf", "-inf", "-1", "0", "-0", "1e309", "1e-320", "1e9", "abc", "%s", "%n%n%n",
     "%%", "\u00e9\u00e8\u4e2d", "x" * 5000, "1,5", "2=3", "plant.", ".z", "plant.m=", "=1", "\x7f"]
)  # fmt: skip
TEXT = st.text(alphabet=string.printable + "\u00e9\u4e2d", max_size=30)
VALUES = st.one_of(NASTY, TEXT, st.floats(allow_nan=True, allow_infinity=True).map(repr))

#: (option, a fast valid value): each is fuzzed alone on top of a valid --dry-run command.
OPTIONS = [
    ("--stop-time", "0.1"),
    ("--step", "0.01"),
    ("--set", "plant.m=2.5"),
    ("--set plant.m=", "2.5"),
    ("--set reference.trajectory=", "state-tracking"),
    ("--set controller.law=", "mrac"),
    ("--max-abs plant.z=", "100"),
    ("--max-abs", "plant.z=100"),
    ("--preset", "literal"),
    ("--without", "k-g0-small"),
    ("--law", "mrac"),
    ("--coupling", "jacobi"),
    ("--engine", "inprocess"),
    ("--controller", "PDController"),
    ("--scenario", "state-tracking"),
    ("--system", "closed-loop"),
    ("--diagnostic", None),
    ("--out", "res"),
]


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code if isinstance(exc.code, int) else 2
    return code, capsys.readouterr().err


def _assert_clean(code: int, err: str, option: str) -> None:
    assert "Traceback" not in err, err
    if code == 0:
        return
    assert code == 2, (code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("tailsitter: error: "), err


@pytest.mark.parametrize("command", ["simulate", "compare"])
@pytest.mark.parametrize(("option", "valid"), OPTIONS, ids=[o for o, _ in OPTIONS])
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=VALUES)
def test_a_fuzzed_option_is_valid_or_one_line(
    command: str, option: str, valid: str | None, value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if command == "compare" and option in ("--law", "--system"):
        return  # compare takes --laws and no --system
    argv = [command, "--engine", "inprocess", "--dry-run", "--out", str(tmp_path / "r")]
    if command == "simulate" and option not in ("--system", "--scenario"):
        argv += ["--scenario", "state-tracking"]
    code, err = _run([*argv, *_option(option, value)], capsys)
    _assert_clean(code, err, option)


def _option(option: str, value: str) -> list[str]:
    """``--set plant.m=`` + value is one argument ``plant.m=<value>`` of ``--set``."""
    flag, _, prefix = option.partition(" ")
    return [flag, prefix + value]


@pytest.mark.parametrize(
    ("option", "valid"), [o for o in OPTIONS if o[1] is not None], ids=[o for o, v in OPTIONS if v]
)
def test_each_valid_value_passes(option: str, valid: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["simulate", "--engine", "inprocess", "--dry-run", "--out", str(tmp_path / "r")]
    if option not in ("--system", "--scenario"):
        argv += ["--scenario", "state-tracking"]
    if option == "--controller":
        argv = [a for a in argv if a not in ("--scenario", "state-tracking")] + ["--system", "closed-loop"]
    code, err = _run([*argv, *_option(option, valid)], capsys)
    assert code == 0, err


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["simulate", "--step", "0"], ["--step", "> 0"]),
        (["compare", "--step", "0"], ["--step", "> 0"]),
        (["simulate", "--stop-time", "nan"], ["--stop-time", "finite"]),
        (["simulate", "--stop-time", "1e9", "--step", "1e-9", "--dry-run"], ["1e+18 steps"]),
        (["simulate", "--engine", "inprocess", "--dry-run", "--max-abs", "foo=1"], ["foo", "no component"]),
        (
            ["simulate", "--engine", "inprocess", "--dry-run", "--max-abs", "plnt.z=0.1"],
            ["plnt.z", "no component 'plnt'"],
        ),
        (["simulate", "--engine", "inprocess", "--dry-run", "--max-abs", "plant.zz=1"], ["plant.zz", "no recorded"]),
        (
            ["simulate", "--engine", "inprocess", "--dry-run", "--max-abs", "plant.z=-1"],
            ["--max-abs plant.z=-1", ">= 0"],
        ),
        (["simulate", "--engine", "inprocess", "--dry-run", "--set", "plant.m=abc"], ["plant.m is Real"]),
        (
            ["simulate", "--engine", "inprocess", "--dry-run", "--set", "plant.m=-1"],
            ["m = -1.0 is outside its valid range"],
        ),
        (["bench", "--runs", "0"], ["--runs"]),
        (["engines", "--tolerance", "-1"], ["--tolerance", ">= 0"]),
        (["validate", "--stop-time", "inf"], ["--stop-time"]),
        (["export-ssp", "--out", ""], ["--out", "empty"]),
        # issue #23: each of these was a traceback once OSError/KeyError stopped being taken for user errors
        (["simulate", "--dry-run", "--system", "x" * 5000], ["--system", "(5000 characters)", "File name too long"]),
        (["simulate", "--dry-run", "--system", ""], ["--system", "must name a system file, not an empty string"]),
        (["engines", "--system", "a\0b"], ["--system", "NUL character"]),
        (["build", "--only", "Nope"], ["--only", "invalid choice: 'Nope'", "'QuadBiplane'"]),
        (["validate", "nowhere.fmu"], ["argument fmu: 'nowhere.fmu': no such FMU file"]),
        (["validate", __file__], ["argument fmu:", "is not an FMU (not a ZIP archive, or unreadable)"]),
        (["simulate", "--dry-run", "--out", f"{__file__}/r"], ["--out", f"cannot be created: {__file__} is a file"]),
        (["build", "--out", f"{__file__}/d"], ["--out", f"cannot be created: {__file__} is a file"]),
    ],
)
def test_known_bad_values_name_the_option(
    argv: list[str], needles: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    code, err = _run(argv, capsys)
    _assert_clean(code, err, argv[1])
    assert code == 2
    for needle in needles:
        assert needle in err, err


def test_a_zip_without_a_model_description_is_not_an_fmu(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import zipfile

    monkeypatch.chdir(tmp_path)
    with zipfile.ZipFile("Fake.fmu", "w") as archive:
        archive.writestr("readme.txt", "not an FMU")
    code, err = _run(["validate", "Fake.fmu"], capsys)
    assert code == 2
    assert err == (
        "tailsitter: error: argument fmu: 'Fake.fmu' is not an FMU (no modelDescription.xml) "
        "(see tailsitter validate --help)\n"
    )
