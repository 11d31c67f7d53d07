"""The product stands on its own (issue #27): every design reference is to docs/design.md, and it holds.

The repository once cited the team's working notes, which live outside it and which no user has. These tests
keep them out: no file of the repository names those notes (their file name, their numbered citation, their
folder), every ``docs/design.md section N`` names a section that docs/design.md has, its sections 1-13 are
there in order, and the port tables of its section 1.3 are those the models declare (``fmus/*/ports.py``).
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

from fmus.common.ports import INPUT, Port, by_causality, output_dependencies
from fmus.packaging.catalog import CATALOG, FmuSpec

ROOT = Path(__file__).resolve().parent.parent
DOC_PATH = ROOT / "docs" / "design.md"
SKIPPED_DIRS = {".venv", ".git"}

# The patterns are assembled from parts so that this file does not match them itself.
_NOTES = "DES" + "IGN"
#: The notes' file name, a numbered citation of them ("<NOTES> 10", "<NOTES>.md section 3", ...), their folder.
FORBIDDEN = re.compile(
    rb"(?:"
    + re.escape((_NOTES + ".md").encode())
    + rb"|"
    + _NOTES.encode()
    + rb"(?:\.md)?,?[ ](?:sections?[ ])?\d"
    + rb"|"
    + re.escape(b".." + b"/shared")
    + rb")"
)

_NUMBER = r"\d+(?:\.\d+)?"
#: "docs/design.md section 10", "docs/design.md sections 5.1 and 5.2", "docs/design.md sections 1, 10".
CITATION = re.compile(rf"docs/design\.md,?\s+sections?\s+({_NUMBER}(?:(?:,\s*|\s+and\s+){_NUMBER})*)")
#: Inside docs/design.md: "section 5.13" (not "FMI 2.0 section 2.2.3", the standard's).
OWN_CITATION = re.compile(rf"(?<!FMI 2\.0 )\bsections?\s+({_NUMBER}(?:(?:,\s*|\s+and\s+){_NUMBER})*)")
HEADING = re.compile(r"^#{2,4} (\d+(?:\.\d+)*)\.? ", re.MULTILINE)

#: The sections the repository's citations map to, one to one with the topics they were written for.
TOP_SECTIONS = [str(n) for n in range(1, 14)]


def repository_files(root: Path = ROOT) -> list[Path]:
    """Every file of the repository: tracked or not yet added, not ignored (git), else every file on disk."""
    try:
        listed = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=root,
            capture_output=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        files = []
        for folder, dirs, names in os.walk(root):
            dirs[:] = [d for d in dirs if d not in SKIPPED_DIRS]
            files.extend(Path(folder) / n for n in names)
        return sorted(files)
    paths = (root / p.decode() for p in listed.split(b"\0") if p)
    return sorted(p for p in paths if p.is_file() and not SKIPPED_DIRS & set(p.relative_to(root).parts))


def forbidden_references(files: list[Path], root: Path = ROOT) -> list[str]:
    """``path:line: text`` of every line that names the working notes."""
    found = []
    for path in files:
        data = path.read_bytes()
        for match in FORBIDDEN.finditer(data):
            line = data.count(b"\n", 0, match.start()) + 1
            found.append(f"{path.relative_to(root)}:{line}: {match.group().decode(errors='replace')}")
    return found


def cited_sections(text: str, pattern: re.Pattern[str] = CITATION) -> list[str]:
    """The section numbers ``text`` cites, in order."""
    return [n for m in pattern.finditer(text) for n in re.findall(_NUMBER, m.group(1))]


def sections(text: str) -> list[str]:
    """The numbers of the numbered headings of a markdown text, in order."""
    return HEADING.findall(text)


def missing_citations(files: list[Path], known: set[str], root: Path = ROOT) -> list[str]:
    """``path: section N`` for every citation of docs/design.md that names no section of it."""
    missing = []
    for path in files:
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        missing += [f"{path.relative_to(root)}: section {n}" for n in cited_sections(text) if n not in known]
    return missing


def _names(ports: tuple[Port, ...] | list[Port]) -> str:
    return ", ".join(f"`{p.name}` [{p.unit}]" for p in ports)


def port_table(spec: FmuSpec) -> str:
    """The markdown table of an FMU's inputs and outputs (units, direct feedthrough) from its declarations."""
    ports = spec.ports()
    inputs = by_causality(ports, INPUT)
    rows = ["| ports | name [unit] |", "|---|---|", f"| inputs | {_names(inputs) or 'none'} |"]
    groups: dict[tuple[str, ...], list[Port]] = {}
    outputs = {p.name: p for p in ports}
    for name, deps in output_dependencies(ports).items():
        groups.setdefault(tuple(deps), []).append(outputs[name])
    every = tuple(p.name for p in inputs)
    for deps, members in groups.items():
        if not deps:
            label = "outputs, no direct feedthrough"
        elif deps == every:
            label = "outputs, direct feedthrough from every input"
        else:
            label = "outputs, direct feedthrough from " + ", ".join(f"`{d}`" for d in deps)
        rows.append(f"| {label} | {_names(members)} |")
    return "\n".join(rows)


def test_no_file_names_the_working_notes() -> None:
    files = repository_files()
    assert len(files) > 100  # the scan sees the repository, not an empty folder
    found = forbidden_references(files)
    assert found == [], "cite docs/design.md instead (one line per reference):\n" + "\n".join(found)


def test_the_pattern_catches_every_form_of_citation(tmp_path: Path) -> None:
    notes = _NOTES
    lines = [
        f"(see {notes}.md)",
        f"(see {notes} 10)",
        f"({notes}.md 5, item 12)",
        f"({notes} section 1)",
        f"({notes}.md sections 1 and 10)",
        "the notes in " + ".." + "/shared/notes.txt",
        "clean: the design section 10, TO_AUGMENTED, a design 3",
    ]
    (tmp_path / "a.md").write_text("\n".join(lines) + "\n")
    found = forbidden_references([tmp_path / "a.md"], tmp_path)
    assert [f.split(":")[1] for f in found] == ["1", "2", "3", "4", "5", "6"]


def test_design_has_sections_1_to_13_in_order() -> None:
    numbers = sections(DOC_PATH.read_text(encoding="utf-8"))
    top = [n for n in numbers if "." not in n]
    assert top == TOP_SECTIONS
    assert [n for n in numbers if n.startswith("5.")] == [f"5.{k}" for k in range(1, 17)]


def test_every_citation_names_a_section_of_design() -> None:
    text = DOC_PATH.read_text(encoding="utf-8")
    known = set(sections(text))
    files = repository_files()
    cited = [n for p in files if p.suffix in (".py", ".md") for n in cited_sections(p.read_text(encoding="utf-8"))]
    assert {"1", "3", "5", "5.1", "5.12", "10", "11", "13"} <= set(cited)  # the citations the code makes
    assert missing_citations(files, known) == []
    own = [n for n in cited_sections(text, OWN_CITATION) if n not in known]
    assert own == [], f"docs/design.md cites sections it does not have: {own}"


def test_a_citation_of_a_missing_section_is_reported(tmp_path: Path) -> None:
    doc = "docs/" + "design.md"  # not written out: this file would cite the missing sections itself
    (tmp_path / "x.py").write_text(f"# {doc} sections 5.1 and 5.20; {doc} section 14\n")
    known = set(sections(DOC_PATH.read_text(encoding="utf-8")))
    assert missing_citations([tmp_path / "x.py"], known, tmp_path) == ["x.py: section 5.20", "x.py: section 14"]


@pytest.mark.parametrize("spec", CATALOG, ids=lambda s: s.model_identifier)
def test_port_tables_are_the_declared_ports(spec: FmuSpec) -> None:
    text = DOC_PATH.read_text(encoding="utf-8")
    table = port_table(spec)
    assert table in text, f"docs/design.md section 1.3: the table of {spec.model_identifier} is now\n\n{table}\n"
