"""The project's own references resolve: repository paths exist, cited doc sections exist.

Conventions checked here:

* A repository path is a token that starts with one of the top-level folders
  (``docs/``, ``benchmarks/``, ``conf/``, ``metaopt/``, ``problems/``, ``tests/``) and
  ends in a file or folder name; placeholders (``<run>``) and globs end the token. Every
  such path named in the code (``.py``, ``.yaml``), ``README.md`` and ``docs/*.md`` exists.
* A documentation file numbers its sections with second-level headings ``## N. Title``,
  ``N`` = 1, 2, 3, ... in order. A reference ``docs/<name>.md section N`` (backticks allowed
  around the file name) names a section that exists in that file.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TOP_FOLDERS = ("docs", "benchmarks", "conf", "metaopt", "problems", "tests")
SCANNED = ("metaopt", "problems", "benchmarks", "conf", "tests")

# Paths that are named on purpose but are not repository paths.
NOT_REPO_PATHS = {
    "metaopt/conf": "where the wheel ships conf/ (pyproject force-include), not a source folder",
}

PATH_RE = re.compile(r"(?<![\w./-])((?:" + "|".join(TOP_FOLDERS) + r")/[\w./-]*[\w])")
SECTION_REF_RE = re.compile(r"docs/([\w-]+\.md)`*\s+sections?\s+(\d+)((?:\s*(?:,|and|-)\s*\d+)*)")
HEADING_RE = re.compile(r"^## (\d+)\. (\S.*)$", re.MULTILINE)


def text_files() -> list[Path]:
    files = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    for top in SCANNED:
        files += sorted(p for ext in ("*.py", "*.yaml") for p in (REPO / top).rglob(ext))
    # this file's own examples are test data, not references
    return [f for f in files if f.is_file() and "__pycache__" not in f.parts and f != Path(__file__).resolve()]


def repo_paths(text: str) -> set[str]:
    """Repository paths named in ``text`` (see the module docstring)."""
    out = set()
    for m in PATH_RE.finditer(text):
        path = m.group(1).rstrip(".")
        end = m.end(1)
        after = text[end : end + 2]
        if after[:1] in ("<", "*", "{", "$") or after in ("/<", "/*", "/{", "/$"):
            continue  # a placeholder or glob follows: not a literal path
        out.add(path)
    return out


def section_refs(text: str) -> list[tuple[str, int]]:
    """``(file name, section number)`` of every ``docs/<name>.md section N`` reference in ``text``."""
    refs = []
    for m in SECTION_REF_RE.finditer(text):
        numbers = [int(m.group(2)), *(int(n) for n in re.findall(r"\d+", m.group(3)))]
        refs += [(m.group(1), n) for n in numbers]
    return refs


def doc_sections(path: Path) -> dict[int, str]:
    """Section number -> title of a documentation file (``## N. Title`` headings)."""
    return {int(n): title for n, title in HEADING_RE.findall(path.read_text(encoding="utf-8"))}


def all_references() -> list[tuple[Path, str]]:
    return [(f, p) for f in text_files() for p in sorted(repo_paths(f.read_text(encoding="utf-8")))]


def test_the_scan_finds_references():
    paths = {p for _, p in all_references()}
    assert {"docs/IMU.md", "docs/ALGORITHMS.md", "docs/BENCHMARKING.md"} <= paths
    refs = [r for f in text_files() for r in section_refs(f.read_text(encoding="utf-8"))]
    assert len(refs) >= 20  # the code cites docs/IMU.md by section in many places


@pytest.mark.parametrize("doc", ["IMU.md", "ALGORITHMS.md", "BENCHMARKING.md"])
def test_docs_number_their_sections_in_order(doc):
    path = REPO / "docs" / doc
    assert path.is_file(), f"docs/{doc} is missing"
    numbers = [int(n) for n, _ in HEADING_RE.findall(path.read_text(encoding="utf-8"))]
    assert numbers == list(range(1, len(numbers) + 1)), f"docs/{doc}: sections numbered {numbers}"
    assert numbers, f"docs/{doc} has no '## N. Title' section headings"


def test_every_named_repository_path_exists():
    missing = [
        f"{f.relative_to(REPO)}: {p}"
        for f, p in all_references()
        if p not in NOT_REPO_PATHS and not (REPO / p).exists()
    ]
    assert not missing, "paths named but not in the repository:\n" + "\n".join(missing)


def test_every_cited_doc_section_exists():
    bad = []
    for f in text_files():
        for doc, n in section_refs(f.read_text(encoding="utf-8")):
            path = REPO / "docs" / doc
            if not path.is_file():
                bad.append(f"{f.relative_to(REPO)}: docs/{doc} does not exist")
            elif n not in doc_sections(path):
                bad.append(f"{f.relative_to(REPO)}: docs/{doc} has no section {n}")
    assert not bad, "\n".join(bad)


def test_the_checks_can_fail(tmp_path):
    """The scanners see a missing file and a missing section (the checks are not vacuous)."""
    missing = "docs/" + "NOPE.md"  # built here, so that this file names no missing path itself
    text = f"see {missing}, ``docs/IMU.md`` section 99 and benchmarks/results/<name>.md"
    assert repo_paths(text) == {missing, "docs/IMU.md"}
    assert not (REPO / missing).exists()
    assert section_refs(text) == [("IMU.md", 99)]
    assert 99 not in doc_sections(REPO / "docs" / "IMU.md")
    assert section_refs("docs/IMU.md sections 2 and 3") == [("IMU.md", 2), ("IMU.md", 3)]
    doc = tmp_path / "X.md"
    doc.write_text("# X\n\n## 1. One\n\n## 3. Three\n")
    assert doc_sections(doc) == {1: "One", 3: "Three"}
