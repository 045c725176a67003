"""The README stays a two-minute read: short, the two commands first, and no dead links."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: [text](target) with a relative target (no scheme, not an in-page #anchor)
LINK = re.compile(r"\[[^\]]*\]\((?!\w+://|#|mailto:)([^)\s]+)\)")
#: a docs page named in the text, e.g. `docs/tuning.md` or docs/tuning.md
DOC_PATH = re.compile(r"\b(docs/[\w./-]+\.(?:md|png))\b")


def _targets(path: Path):
    text = path.read_text()
    for m in LINK.finditer(text):
        yield m.group(1).split("#", 1)[0], (path.parent / m.group(1).split("#", 1)[0])
    if path == README:
        for m in DOC_PATH.finditer(text):
            yield m.group(1), ROOT / m.group(1)


def test_readme_is_short_and_opens_with_the_two_commands():
    lines = README.read_text().splitlines()
    assert len(lines) <= 200, f"README.md has {len(lines)} lines: move detail to docs/"
    assert lines[0].startswith("# ")
    assert lines[2] == "```sh"
    assert lines[3].startswith("make run "), lines[3]
    assert lines[4].startswith("make test "), lines[4]
    assert lines[5] == "```"


def test_every_doc_link_of_the_readme_resolves():
    found = list(_targets(README))
    assert any(t.startswith("docs/") for t, _ in found)
    dead = sorted({t for t, p in found if not p.exists()})
    assert not dead, f"README.md links to missing files: {dead}"


@pytest.mark.parametrize("page", sorted((ROOT / "docs").glob("*.md")), ids=lambda p: p.name)
def test_every_relative_link_of_the_docs_resolves(page):
    dead = [t for t, p in _targets(page) if t and not p.exists()]
    assert not dead, f"{page.name} links to missing files: {dead}"
