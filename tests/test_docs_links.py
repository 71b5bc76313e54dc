"""Every relative link in README.md and docs/**/*.md points at something tracked by git.

What README and docs cite is in the repository: a relative link or image (``[text](target)``,
``![alt](target)``, ``[id]: target``) must resolve, from the Markdown file's folder, to a file
or folder listed by ``git ls-files``. URLs and pure ``#anchors`` are skipped, as is anything
inside fenced code blocks or inline code spans.
"""

import os
import re
import subprocess
from pathlib import Path
from urllib.parse import unquote

import pytest

ROOT = Path(__file__).parents[1]
MARKDOWN_FILES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]

FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
# A code span: a run of backticks, content that does not cross a blank line, the same run again.
CODE_SPAN = re.compile(r"(?<!`)(`+)(?!`)((?:[^\n]|\n(?![ \t]*\n))+?)(?<!`)\1(?!`)")
INLINE_TARGET = re.compile(r"\]\(\s*(<[^>\n]*>|[^\s)]+)")  # `](target` of a link or an image
REFERENCE_DEFINITION = re.compile(r"^ {0,3}\[[^\]\n]+\]:[ \t]*(<[^>\n]*>|\S+)", re.MULTILINE)
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def blank(text: str) -> str:
    """Replace every character but newlines with a space, so offsets and line numbers survive."""
    return re.sub(r"[^\n]", " ", text)


def strip_code(text: str) -> str:
    """Blank out fenced code blocks and inline code spans."""
    lines, fence = [], None
    for line in text.split("\n"):
        opened = FENCE.match(line)
        if fence is None and opened:
            fence = opened.group(1)
            lines.append("")
        elif fence is not None:
            closes = opened and opened.group(1)[0] == fence[0] and len(opened.group(1)) >= len(fence)
            if closes and not line.strip().strip(fence[0]):
                fence = None
            lines.append("")
        else:
            lines.append(line)
    return CODE_SPAN.sub(lambda m: blank(m.group(0)), "\n".join(lines))


def relative_links(text: str) -> list[tuple[int, str]]:
    """(line number, target) of every relative link, with #fragment and ?query removed."""
    text = strip_code(text)
    found = []
    for match in [*INLINE_TARGET.finditer(text), *REFERENCE_DEFINITION.finditer(text)]:
        target = match.group(1).strip("<>").strip()
        if not target or target.startswith(("#", "//")) or SCHEME.match(target):
            continue
        target = re.split(r"[#?]", target, maxsplit=1)[0]
        if target:
            found.append((text.count("\n", 0, match.start()) + 1, target))
    return sorted(found)


def resolves(markdown: Path, target: str, tracked: set[str]) -> bool:
    base = ROOT if target.startswith("/") else markdown.parent
    path = os.path.normpath(os.path.relpath(base / unquote(target).lstrip("/"), ROOT))
    path = Path(path).as_posix()
    if path == ".." or path.startswith("../"):
        return False  # outside the repository
    return path == "." or path in tracked or any(name.startswith(path + "/") for name in tracked)


@pytest.fixture(scope="module")
def tracked() -> set[str]:
    try:
        result = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True)
    except (FileNotFoundError, PermissionError):
        pytest.skip("git is not available, so tracked files cannot be listed")
    if result.returncode != 0:
        pytest.skip(f"{ROOT} is not a git checkout: {result.stderr.strip()}")
    return set(filter(None, result.stdout.split("\0")))


def test_extractor_keeps_relative_links_and_drops_urls_anchors_and_code():
    text = (
        "See [the guide](docs/guide.md#setup) and ![plot](img/a.png?raw=1).\n"
        "Not these: [site](https://example.org), [mail](mailto:a@b.c), [top](#top).\n"
        "```\n[in a fence](fenced.md)\n```\n"
        "Nor `[in code](span.md)` or ``a ` [tick](ticks.md)``.\n"
        "[ref]: ../other.md \"title\"\n"
    )
    assert relative_links(text) == [(1, "docs/guide.md"), (1, "img/a.png"), (7, "../other.md")]


def test_docs_have_enough_relative_links_to_check():
    total = sum(len(relative_links(md.read_text(encoding="utf-8"))) for md in MARKDOWN_FILES)
    assert total >= 20, f"only {total} relative links found; is the extractor broken?"


@pytest.mark.parametrize("markdown", MARKDOWN_FILES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve_to_tracked_files(markdown: Path, tracked: set[str]):
    links = relative_links(markdown.read_text(encoding="utf-8"))
    broken = [(line, target) for line, target in links if not resolves(markdown, target, tracked)]
    name = markdown.relative_to(ROOT).as_posix()
    assert not broken, f"{name}: links to files git does not track:\n" + "\n".join(
        f"  line {line}: {target}" for line, target in broken
    )


def test_package_ships_license_changelog_and_typing_marker():
    """Issue 19: LICENSE (MIT, as pyproject says), a CHANGELOG entry for the package's version,
    and py.typed inside the package, declared as package data so a wheel carries it."""
    import tomllib

    import fwguide

    root = Path(__file__).parents[1]
    project = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    assert project["project"]["license"] == "MIT" and "MIT License" in (root / "LICENSE").read_text()
    assert project["project"]["version"] == fwguide.__version__
    assert f"## {fwguide.__version__} " in (root / "CHANGELOG.md").read_text(encoding="utf-8")
    assert (Path(fwguide.__file__).parent / "py.typed").exists()
    assert "py.typed" in project["tool"]["setuptools"]["package-data"]["fwguide"]


def test_docs_site_builds_strict_and_fails_on_a_broken_link(tmp_path):
    """Issue 19: `make docs` (mkdocs --strict, with the API reference from the docstrings) builds,
    and a page with a broken link makes the build fail."""
    import shutil
    import subprocess
    import sys

    root = Path(__file__).parents[1]
    mkdocs = [sys.executable, "-m", "mkdocs", "build", "--strict"]  # not -q: it hides the warnings strict counts
    built = subprocess.run([*mkdocs, "-f", str(root / "mkdocs.yml"), "-d", str(tmp_path / "site")],
                           capture_output=True, text=True, timeout=120)
    assert built.returncode == 0, built.stderr
    assert (tmp_path / "site" / "api" / "index.html").read_text().count("TrackingController") > 0
    broken = tmp_path / "copy"
    shutil.copytree(root / "docs", broken / "docs")
    shutil.copy(root / "mkdocs.yml", broken / "mkdocs.yml")
    (broken / "docs" / "index.md").write_text("# x\n\n[gone](nowhere.md)\n")
    config = (broken / "mkdocs.yml").read_text().replace("paths: [src]", f"paths: [{root / 'src'}]")
    (broken / "mkdocs.yml").write_text(config)
    failed = subprocess.run([*mkdocs, "-f", str(broken / "mkdocs.yml"), "-d", str(tmp_path / "site2")],
                            capture_output=True, text=True, timeout=120)
    assert failed.returncode != 0 and "nowhere.md" in failed.stderr


def test_report_evidence_is_a_table_of_named_values():
    """Issue 19: a claim's evidence reads as named values (dotted names for nested tables, long
    lists summarised), not a JSON dump."""
    from fwguide.experiments.report.report_html import Section, evidence_rows

    rows = dict(evidence_rows({"max_error": 0.0123456, "cells": {"rho_0.5": [0.1, 0.2], "all": list(range(50))},
                               "note": "held"}))
    assert rows == {"max_error": "0.01235", "cells.rho_0.5": "0.1, 0.2", "cells.all": "50 values, 0 … 49",
                    "note": "held"}
    section = Section("t")
    section.claims([{"id": "C1", "statement": "s", "verdict": "confirmed", "evidence": {"a": 1.5},
                     "figure": "fig-1"}])
    page = "".join(section.parts)
    assert "<pre>" not in page and "<td>a</td><td>1.5</td>" in page and 'href="#fig-1"' in page
