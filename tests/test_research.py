"""research/ as a documented, linted area beside the product (issue #27).

What is asserted: every research/ path the docs, scripts, product and tests cite exists (a path after
``git show COMMIT:`` or ``git ls-tree COMMIT`` is history and is skipped); the product (cosim/, fmus/) never
imports research/; research/README.md names every script and data file under research/; research/ is ruff
clean; research/vb's scripts print the numbers docs/output-tracking-extended.md quotes from them; and the runs of
research/vb/runs.jsonl are those the doc quotes, each with when and how it was made and a command of today's CLI
that parses.
"""

from __future__ import annotations

import ast
import contextlib
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESEARCH = ROOT / "research"
CITING = ("docs", "scripts", "cosim", "fmus", "tests", "bench", "examples")
HISTORY = re.compile(r"git (?:show [0-9a-f]{7,40}:|ls-tree [0-9a-f]{7,40} )research/\S*")
PATH = re.compile(r"research/[A-Za-z0-9_./-]*[A-Za-z0-9_/]")


def _citing_files() -> list[Path]:
    files = [ROOT / "README.md"]
    for top in CITING:
        files += [p for p in (ROOT / top).rglob("*") if p.suffix in {".md", ".py", ".sh", ".toml"} and p.is_file()]
    return files


def test_every_cited_research_path_exists() -> None:
    missing = []
    for f in _citing_files():
        for n, line in enumerate(f.read_text(errors="replace").splitlines(), 1):
            for cited in PATH.findall(HISTORY.sub("", line)):
                if not (ROOT / cited).exists():
                    missing.append(f"{f.relative_to(ROOT)}:{n}: {cited}")
    assert missing == []


def test_the_product_never_imports_research() -> None:
    offenders = []
    for top in ("cosim", "fmus"):
        for f in (ROOT / top).rglob("*.py"):
            text = f.read_text()
            for node in ast.walk(ast.parse(text, str(f))):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                offenders += [f"{f.relative_to(ROOT)}: import {n}" for n in names if n.split(".")[0] == "research"]
            offenders += [
                f"{f.relative_to(ROOT)}: {line.strip()}"
                for line in text.splitlines()
                if "sys.path" in line and "research" in line
            ]
    assert offenders == []


def test_research_readme_names_every_script_and_data_file() -> None:
    readme = (RESEARCH / "README.md").read_text()
    kept = [
        p.relative_to(RESEARCH).as_posix()
        for p in RESEARCH.rglob("*")
        if p.suffix in {".py", ".sh", ".jsonl", ".patch"} and "out" not in p.relative_to(RESEARCH).parts
    ]
    assert kept, "research/ has no scripts"
    assert [k for k in kept if f"`{k}`" not in readme] == []


def test_research_is_ruff_clean() -> None:
    ruff = Path(sys.executable).with_name("ruff")
    for args in (["check", "research"], ["format", "--check", "research"]):
        done = subprocess.run([str(ruff), *args], cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stdout + done.stderr


def _run_main(script: str) -> str:
    sys.path.insert(0, str(RESEARCH / "vb"))
    try:
        module = __import__(script)
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            module.main()
        return out.getvalue()
    finally:
        sys.path.remove(str(RESEARCH / "vb"))


def test_design_numbers_print_what_section_2_5_quotes() -> None:
    text = _run_main("design_numbers")
    assert "matching (36) 1e-16" in text  # extended: (36) exact
    assert "matching (36) 0.73" in text  # the paper's design: no solution
    assert "M~: condition 30.1," in text and "M~: condition 389.5," in text
    assert "smooth (58): 5.651+9.414i" in text
    assert "Q~_transient = I: ||P~_tr B~|| 2.73" in text
    assert "without transient-shifted-lqr: (36) 0.589" in text


def test_weights_print_what_section_2_2_quotes() -> None:
    text = _run_main("weights")
    assert "Appendix     Re lambda(A~_ref) in [-15.66, -0.35], max pitch 2.094 rad" in text
    assert "omega = 2    Re lambda(A~_ref) in [-2.43, -1.64], max pitch 0.478 rad" in text


def test_runs_jsonl_holds_the_runs_the_doc_quotes_with_their_provenance() -> None:
    from cosim.cli import main

    rows = [json.loads(line) for line in (RESEARCH / "vb" / "runs.jsonl").read_text().splitlines()]
    assert [r["label"] for r in rows] == [
        "v5_pp",
        "v5_classical",
        "fin_classical",
        "fin_abl_pitch-dead-zone-zero-thrust",
        "ext_pp",
        "abl_k-hat0-nominal",
        "abl_k-g0-small",
    ]
    doc = (ROOT / "docs" / "output-tracking-extended.md").read_text()
    for label in ("v5_pp", "v5_classical", "fin_classical", "ext_pp"):
        assert f"`{label}`" in doc
    ext_pp = rows[4]
    assert (round(ext_pp["bound_ratio_max"], 5), round(ext_pp["L2_error"], 3)) == (0.00206, 0.619)
    for r in rows:
        assert r["made"].startswith("2026-12-16, in-process") and "M~ solved by that machine's solver" in r["made"]
        argv = r["settings_today"].split()
        assert argv[:2] == ["tailsitter", "simulate"]
        assert main([*argv[1:], "--dry-run"]) == 0, r["label"]


@pytest.mark.parametrize("name", ["q1.txt", "queue.sh", "campaign.py", "converge.py", "campaign.jsonl"])
def test_the_session_scratch_is_gone(name: str) -> None:
    assert not (RESEARCH / "vb" / name).exists()
