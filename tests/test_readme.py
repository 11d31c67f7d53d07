"""README.md and the docs it hands on to say what the code does (issue #27).

What is asserted: the README stays short (<= 300 lines) and its first screen gives the two commands, which are the
scripts scripts/ provides (the demo's results folder is the one scripts/demo.sh writes); every relative link of the
README and of the docs split from it resolves, anchors included; every repository path, every ``cosim.*`` name and
every ``tailsitter VERB --option`` they name exists; the README's dependency table is the import graph (each
module imports only from lower levels, and every package of cosim/ and fmus/ is in the table); the stop kinds, the
campaign's result columns and stop categories, the presets and the laws the docs list are the code's.
"""

from __future__ import annotations

import ast
import importlib
import re
import shlex
from pathlib import Path

import pytest

from cosim.campaign.store import ROW_FIELDS
from cosim.cli import parser
from cosim.core.stops import KINDS
from cosim.paper.scenario import PRESETS
from fmus.controller.parameters import LAWS

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: The documents issue #27 split out of the README, checked with it.
SPLIT = [ROOT / "docs" / n for n in ("cli.md", "interop.md", "campaigns.md", "performance.md", "disturbances.md")]
DOCS = [README, *SPLIT]
TOPS = ("fmus", "cosim", "docs", "scripts", "bench", "tests", "examples", "research", ".ci")
#: A path of the repository: one of its top folders, then anything a file name holds (a ``*`` is a glob).
_TOPS = "|".join(re.escape(t) for t in TOPS)
PATH = re.compile(rf"(?<![\w./<-])((?:{_TOPS})/[A-Za-z0-9_.*/-]*[A-Za-z0-9_*/])")
LINK = re.compile(r"\]\(([^)\s]+)\)")
CODE = re.compile(r"`([^`\n]+)`")
FENCE = re.compile(r"^```.*?^```", re.MULTILINE | re.DOTALL)


def _text(path: Path) -> str:
    return path.read_text()


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    body = FENCE.sub("", _text(path))
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6} (.+)$", body, re.MULTILINE)}


def _command_lines(text: str) -> list[list[str]]:
    """Every ``tailsitter ...`` command in the text (fenced lines and inline code), as words, comments cut."""
    found = []
    candidates = [ln for block in FENCE.findall(text) for ln in block.splitlines()] + CODE.findall(text)
    for line in candidates:
        line = line.split("  #")[0].strip()
        start = line.find("tailsitter ")
        if start < 0 or (start > 0 and not line[:start].endswith("bin/")):
            continue
        try:
            words = shlex.split(line[start:].replace("[", " ").replace("]", " ").replace("|", " "))
        except ValueError:
            continue
        found.append(words)
    return found


def _verbs() -> dict[str, set[str]]:
    """Each verb of ``tailsitter --help`` with its option strings."""
    sub = next(a for a in parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    return {verb: set(p._option_string_actions) for verb, p in sub.choices.items()}


def test_the_readme_is_short_and_its_first_screen_has_the_two_commands() -> None:
    lines = _text(README).splitlines()
    assert len(lines) <= 300
    first_screen = "\n".join(lines[:40])
    assert "bash scripts/demo.sh" in first_screen and "bash scripts/test.sh" in first_screen


def test_the_two_commands_are_the_scripts_of_scripts() -> None:
    text = _text(README)
    block = next(b for b in FENCE.findall(text) if "scripts/demo.sh" in b)
    commands = [ln.split("#")[0].strip() for ln in block.splitlines()[1:-1]]
    assert commands == ["bash scripts/demo.sh", "bash scripts/test.sh"]
    demo, test = (ROOT / "scripts" / "demo.sh").read_text(), (ROOT / "scripts" / "test.sh").read_text()
    assert "bash scripts/setup.sh" in demo and "bash scripts/setup.sh" in test
    out = re.search(r"tailsitter compare .*--out (\S+)", demo)
    assert out is not None and f"`{out.group(1)}/`" in text  # the folder the README says the main job writes
    assert "ruff check" in test and re.search(r"pytest \"\$@\"", test)  # `bash scripts/test.sh -m long` reaches pytest


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_relative_link_resolves(doc: Path) -> None:
    broken = []
    for target in LINK.findall(FENCE.sub("", _text(doc))):
        if re.match(r"[a-z]+:", target):
            continue
        file, _, anchor = target.partition("#")
        path = (doc.parent / file).resolve() if file else doc
        if not path.exists():
            broken.append(target)
        elif anchor and path.suffix == ".md" and anchor not in _anchors(path):
            broken.append(target)
    assert broken == []


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_named_path_exists(doc: Path) -> None:
    missing = []
    for name in set(PATH.findall(_text(doc))):
        name = name.rstrip("/")
        if "*" in name:
            if not [p for p in ROOT.glob(name)]:
                missing.append(name)
        elif not (ROOT / name).exists():
            missing.append(name)
    assert sorted(missing) == []


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_named_cosim_object_exists(doc: Path) -> None:
    missing = []
    for code in CODE.findall(_text(doc)):
        for name in re.findall(r"(?<![\w.])cosim(?:\.\w+)+", code):
            parts = name.split(".")
            for n in range(len(parts), 0, -1):
                try:
                    obj = importlib.import_module(".".join(parts[:n]))
                except ModuleNotFoundError:
                    continue
                try:
                    for attr in parts[n:]:
                        obj = getattr(obj, attr)
                except AttributeError:
                    missing.append(name)
                break
            else:
                missing.append(name)
    assert missing == []


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_verb_and_option_named_exists(doc: Path) -> None:
    verbs = _verbs()
    wrong = []
    for words in _command_lines(_text(doc)):
        if len(words) < 2 or words[1] in ("VERB", "--help"):
            continue
        verb = words[1]
        if verb not in verbs:
            wrong.append(f"tailsitter {verb}")
            continue
        for w in words[2:]:
            if w == "--":
                break
            if w.startswith("--") and w.split("=")[0] not in verbs[verb]:
                wrong.append(f"tailsitter {verb} {w}")
    assert wrong == []


def test_the_readme_names_every_verb_with_an_example() -> None:
    text = _text(README)
    examples = {words[1] for words in _command_lines(text) if len(words) > 1}
    assert set(_verbs()) <= examples


def _package(module: str) -> str:
    """The row of the dependency table a module belongs to."""
    parts = module.split(".")
    if parts[0] == "fmus":
        return f"fmus/{parts[1]}" if parts[1] in ("common", "packaging") else "model"
    if parts[1] in ("runner", "compare", "provenance"):
        return f"cosim/{parts[1]}.py"
    return f"cosim/{parts[1]}"


def _imports() -> dict[str, set[str]]:
    """Row -> the rows its modules import (absolute and relative imports, at any depth of the code)."""
    edges: dict[str, set[str]] = {}
    for top in ("cosim", "fmus"):
        for f in (ROOT / top).rglob("*.py"):
            rel = f.relative_to(ROOT).with_suffix("").parts
            module = ".".join(rel[:-1] if rel[-1] == "__init__" else rel)
            if module in ("cosim", "fmus"):
                continue
            package = module.split(".") if rel[-1] == "__init__" else module.split(".")[:-1]
            names = []
            for node in ast.walk(ast.parse(f.read_text())):
                if isinstance(node, ast.Import):
                    names += [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    base = package[: len(package) - node.level + 1] if node.level else []
                    head = ".".join([*base, *([node.module] if node.module else [])])
                    names += [f"{head}.{a.name}" for a in node.names]
            src = _package(module)
            edges.setdefault(src, set())
            for n in names:
                if n.split(".")[0] in ("cosim", "fmus") and (dst := _package(n)) != src:
                    edges[src].add(dst)
    return edges


def _table_levels() -> dict[str, int]:
    text = _text(README)
    levels = {}
    for level, cell in re.findall(r"^\| (\d) \| (.+?) \| .* \|$", text, re.MULTILINE):
        for name in CODE.findall(cell):
            levels[name] = int(level)
        if cell.startswith("every model folder"):
            levels["model"] = int(level)
    return levels


def test_the_dependency_table_is_the_import_graph() -> None:
    levels, edges = _table_levels(), _imports()
    assert set(edges) <= set(levels), "a package of cosim/ or fmus/ is missing from the README's table"
    upward = [f"{src} -> {dst}" for src, dsts in edges.items() for dst in dsts if levels[dst] >= levels[src]]
    assert upward == []
    assert edges["cosim/core"] == set() and edges["fmus/common"] == set()
    # a level is the longest chain below a module: a module at level n imports one at level n - 1
    assert [s for s, d in edges.items() if levels[s] > 1 and max(levels[x] for x in d) != levels[s] - 1] == []


def test_the_stop_kinds_and_campaign_columns_are_the_codes() -> None:
    cli = _text(ROOT / "docs" / "cli.md")
    table = re.findall(r"^\| `([a-z-]+)` \| ", cli, re.MULTILINE)
    assert table == ["kind", *KINDS]
    campaigns = _text(ROOT / "docs" / "campaigns.md")
    row = campaigns[campaigns.index("| column | what |") :].split("\n\n")[0]
    named = {n for cell in re.findall(r"^\| (.+?) \| ", row, re.MULTILINE) for n in CODE.findall(cell)}
    assert named == {"sample_id", "law", *(n for n, _ in ROW_FIELDS)}
    categories = row[row.index("| `stop_category` |") :].splitlines()[0]
    assert all(f"`{k}`" in categories for k in KINDS) and "`init-refused`" in categories
    assert "refused:controller" in categories
    for stale in ("constraint-set", "step-refused", "cosim/metrics.py"):
        assert all(stale not in _text(d) for d in DOCS), stale


def test_the_presets_and_laws_named_are_the_codes() -> None:
    text = _text(README)
    assert {p for p in PRESETS if re.search(rf"`[^`]*\b{p}\b[^`]*`", text)} == set(PRESETS)
    laws = set(re.findall(r"^- `([a-z-]+)`: ", text, re.MULTILINE))
    assert laws == set(LAWS)


def test_every_figure_of_the_performance_record_is_dated() -> None:
    text = _text(ROOT / "docs" / "performance.md")
    record = text[text.index("| date | what") :].split("\n\n")[0].splitlines()[2:]
    assert record and all(re.match(r"\| 2026-\d\d-\d\d", row) for row in record)
    pointer = _text(README).split("\n## Performance\n")[1].split("\n## ")[0].strip()
    assert "docs/performance.md" in pointer and len(pointer.splitlines()) <= 2
