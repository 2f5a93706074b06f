"""Every reference in code and docs resolves inside the repository.

A reference to a Markdown file (``docs/go1_facts.md``, ``go1_logs.md`` from inside ``docs/``, a
Markdown link ``[text](file.md#anchor)``) must name an existing file, and a section given with it,
as ``docs/x.md, "Heading"`` or ``docs/x.md#anchor``, must be a heading of that file. Phrases that
point at notes kept outside the repository are rejected outright.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCANNED_DIRS = ("rust", "python", "docs", "tests", "benches", ".ci")
SCANNED_FILES = ("README.md",)
SUFFIXES = {".rs", ".py", ".pyi", ".md", ".toml", ".sh"}
SCRIPTS_WITHOUT_SUFFIX = {".ci/run"}
THIS_FILE = Path(__file__).resolve()

#: A Markdown file name, optionally followed by `#anchor` or `, "Heading"` (the heading may wrap
#: onto the next comment line).
REFERENCE = re.compile(r'(?<![\w/.-])((?:docs/)?[\w.-]+\.md)(?:#([\w-]+)|,\s*"([^"]{1,120})")?')
#: Comment markers at the start of a line of code, blanked so that a wrapped heading reads whole.
COMMENT_MARKER = re.compile(r"^\s*(//[/!]?|#:?|\*)")

#: Pointers to material outside the repository (design notes, fact sheets, studies, briefs).
OUTSIDE = [
    re.compile(r"DESIGN\.md"),
    re.compile(r"\bDESIGN section"),
    re.compile(r"FACTS\.md"),
    re.compile(r"\bFACTS [AB]\d"),
    re.compile(r"fact ?sheet", re.IGNORECASE),
    re.compile(r"feasibility study", re.IGNORECASE),
    re.compile(r"project brief", re.IGNORECASE),
    re.compile(r"\bthe brief\b", re.IGNORECASE),
    re.compile(r"\bshared/"),
    re.compile(r"\bresearch/"),
]


def scanned_files(root: Path = ROOT) -> list[Path]:
    """The text files whose references are checked (this test file excluded: it names the
    rejected phrases)."""
    files = [root / name for name in SCANNED_FILES if (root / name).is_file()]
    for d in SCANNED_DIRS:
        for p in sorted((root / d).rglob("*")):
            rel = p.relative_to(root).as_posix()
            if not p.is_file() or p.resolve() == THIS_FILE:
                continue
            if p.suffix in SUFFIXES or rel in SCRIPTS_WITHOUT_SUFFIX:
                files.append(p)
    return files


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a Markdown heading."""
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def normalise(heading: str) -> str:
    return " ".join(heading.replace("`", "").split()).lower()


def headings(md: Path) -> list[str]:
    """Headings of a Markdown file, outside fenced code blocks."""
    out, fenced = [], False
    for line in md.read_text(encoding="utf-8").splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#{1,6} ", line):
            out.append(line.lstrip("#").strip())
    return out


def resolve(root: Path, source: Path, name: str) -> Path:
    """`docs/x.md` from the repository root; a bare `x.md` beside a doc, else from the root."""
    if name.startswith("docs/"):
        return root / name
    if source.parent == root / "docs":
        return root / "docs" / name
    return root / name


def broken_references(files: list[Path], root: Path = ROOT) -> list[str]:
    """`file:line: problem` for every reference to a missing file or heading."""
    problems = []
    for f in files:
        lines = f.read_text(encoding="utf-8", errors="replace").splitlines()
        if f.suffix != ".md":
            lines = [COMMENT_MARKER.sub(lambda m: " " * len(m.group(0)), s) for s in lines]
        text = "\n".join(lines)
        for m in REFERENCE.finditer(text):
            name, anchor, heading = m.groups()
            lineno = text.count("\n", 0, m.start()) + 1
            where = f"{f.relative_to(root).as_posix()}:{lineno}"
            target = resolve(root, f, name)
            if not target.is_file():
                problems.append(f"{where}: {name} does not exist")
                continue
            if anchor is None and heading is None:
                continue
            found = headings(target)
            if anchor is not None and anchor not in {github_slug(h) for h in found}:
                problems.append(f"{where}: {name} has no heading with anchor #{anchor}")
            if heading is not None and normalise(heading) not in {normalise(h) for h in found}:
                shown = " ".join(heading.split())
                problems.append(f'{where}: {name} has no heading "{shown}"')
    return problems


def outside_pointers(files: list[Path], root: Path = ROOT) -> list[str]:
    """`file:line: phrase` for every phrase that points outside the repository."""
    hits = []
    for f in files:
        text = f.read_text(encoding="utf-8", errors="replace")
        for lineno, line in enumerate(text.splitlines(), 1):
            for pattern in OUTSIDE:
                m = pattern.search(line)
                if m:
                    hits.append(f"{f.relative_to(root).as_posix()}:{lineno}: {m.group(0)!r}")
    return hits


def test_every_referenced_doc_file_and_section_exists():
    files = scanned_files()
    assert any(f.name == "go1_facts.md" for f in files)  # the scan sees the docs
    problems = broken_references(files)
    assert not problems, "references that do not resolve:\n" + "\n".join(problems)


def test_nothing_points_outside_the_repository():
    hits = outside_pointers(scanned_files())
    assert not hits, (
        "references to material outside the repository (write the fact into docs/ and point "
        "there):\n" + "\n".join(hits)
    )


def test_readme_links_every_design_doc():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for doc in sorted((ROOT / "docs").glob("*.md")):
        assert f"(docs/{doc.name})" in readme, f"README.md does not link docs/{doc.name}"


def test_checker_reports_missing_files_headings_and_outside_pointers(tmp_path):
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "a.md").write_text("# A\n\n## Real heading\n\n```\n# not a heading\n```\n")
    code = tmp_path / "code.py"
    code.write_text(
        '# ok: docs/a.md, "Real heading" and docs/a.md#real-heading\n'
        '# bad: docs/a.md, "Not a heading"\n'
        "# bad: docs/a.md#not-a-heading\n"
        "# bad: docs/missing.md\n"
        "# bad: see DESIGN.md section 3 and FACTS A2\n"
        '# ok, wrapped: docs/a.md, "Real\n# heading"; bad, wrapped: docs/a.md, "Real\n# header"\n'
    )
    (docs / "b.md").write_text("[a](a.md#real-heading), [gone](gone.md)\n")
    files = [code, docs / "a.md", docs / "b.md"]
    problems = broken_references(files, root=tmp_path)
    assert problems == [
        'code.py:2: docs/a.md has no heading "Not a heading"',
        "code.py:3: docs/a.md has no heading with anchor #not-a-heading",
        "code.py:4: docs/missing.md does not exist",
        "code.py:5: DESIGN.md does not exist",
        'code.py:7: docs/a.md has no heading "Real header"',
        "docs/b.md:1: gone.md does not exist",
    ]
    hits = outside_pointers(files, root=tmp_path)
    assert hits == ["code.py:5: 'DESIGN.md'", "code.py:5: 'FACTS A2'"]
