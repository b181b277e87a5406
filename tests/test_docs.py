"""The documentation holds together: every relative link of README.md and docs/*.md reaches an
existing file (and heading, for a `#anchor`), and every "docs/<page>.md sec. N" that the code,
configs, tests and Modelica library cite names a numbered section that exists on that page.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SKIP = {".git", ".venv", "build", "results", "include"}  # fmus/include: the vendored headers
SUFFIXES = {".py", ".toml", ".c", ".h", ".mo", ".md", ".html", ".js", ".mk"}


def without_code_blocks(text: str) -> str:
    return re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)


def anchors(page: Path) -> set[str]:
    """GitHub's anchors of a page's headings (lowercase, punctuation dropped, spaces -> -)."""
    seen: dict[str, int] = {}
    out = set()
    for m in re.finditer(r"^#{1,6}\s+(.+)$", without_code_blocks(page.read_text()), re.M):
        slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def sections(page: Path) -> set[str]:
    """The numbers of a page's numbered headings ("## 7. ...", "### 7.6 ...")."""
    text = without_code_blocks(page.read_text())
    return {m.group(1) for m in re.finditer(r"^#{2,4}\s+(\d+(?:\.\d+)*)\.?\s", text, re.M)}


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_reach_a_file_and_heading(page):
    bad = []
    for m in re.finditer(r"\]\(([^)\s]+)\)", without_code_blocks(page.read_text())):
        target = m.group(1)
        if re.match(r"^[a-z]+:", target):
            continue
        path, _, fragment = target.partition("#")
        file = (page.parent / path) if path else page
        if not file.exists():
            bad.append(f"{target}: no such file")
        elif fragment and file.suffix == ".md" and fragment not in anchors(file):
            bad.append(f"{target}: no such heading")
    assert not bad, bad


def cited_files() -> list[Path]:
    out = []
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in SKIP and not d.endswith(".egg-info")]
        out += [Path(folder, f) for f in files if Path(f).suffix in SUFFIXES]
    return out


def test_section_citations_name_existing_sections():
    # "docs/case_study.md sec. 7.6", "sec. 1-3", also across a wrapped comment line
    cite = re.compile(r"docs/(\w+)\.md[\s#*/]*sec\.\s*(\d+(?:\.\d+)*)(?:-(\d+(?:\.\d+)*))?")
    bad, found = [], 0
    for path in cited_files():
        for m in cite.finditer(path.read_text(errors="replace")):
            page = ROOT / "docs" / f"{m.group(1)}.md"
            numbers = [n for n in m.groups()[1:] if n]
            found += 1
            if not page.exists():
                bad.append(f"{path.relative_to(ROOT)}: {m.group(0)!r}: no such page")
            elif missing := [n for n in numbers if n not in sections(page)]:
                bad.append(f"{path.relative_to(ROOT)}: {m.group(0)!r}: no section {missing}")
    assert found > 50  # the code does cite the pages
    assert not bad, bad
