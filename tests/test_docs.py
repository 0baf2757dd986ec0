# SPDX-License-Identifier: GPL-3.0-or-later
"""The README and docs/ hold together: every relative link and image points
at a file of this tree, every #anchor at a heading of its file, and the
front page stays a front page."""
from __future__ import annotations

import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _pages() -> list[str]:
    pages = [os.path.join(ROOT, "README.md"), os.path.join(ROOT, "CHANGELOG.md")]
    for folder, _, files in os.walk(os.path.join(ROOT, "docs")):
        pages += [os.path.join(folder, f) for f in sorted(files) if f.endswith(".md")]
    return pages


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(path: str) -> set[str]:
    anchors, fenced = set(), False
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("```"):
                fenced = not fenced
            elif not fenced and line.startswith("#"):
                anchors.add(_slug(line.lstrip("#")))
    return anchors


def _links(path: str) -> list[str]:
    with open(path, encoding="utf-8") as f:
        text = re.sub(r"```.*?```", "", f.read(), flags=re.DOTALL)
    return [m.group(1) for m in LINK.finditer(text)]


def test_the_slug_follows_github():
    assert _slug("Instances and the tracer's compile cost") == "instances-and-the-tracers-compile-cost"
    assert _slug("Lamps, World and materials") == "lamps-world-and-materials"
    assert _slug("`obj.sdf` settings") == "objsdf-settings"


@pytest.mark.parametrize("page", _pages(), ids=lambda p: os.path.relpath(p, ROOT))
def test_every_relative_link_and_anchor_resolves(page):
    links = _links(page) if os.path.exists(page) else ["(this page is missing)"]
    broken = []
    for link in links:
        if re.match(r"[a-z]+:", link):  # https:, mailto:
            continue
        target, _, anchor = link.partition("#")
        full = os.path.normpath(os.path.join(os.path.dirname(page), target)) if target else page
        if not os.path.exists(full):
            broken.append(link)
        elif anchor and full.endswith(".md") and anchor not in _anchors(full):
            broken.append(link)
    assert broken == [], broken


def test_the_readme_is_a_front_page():
    """About 300 lines, a table of contents by its sections, images first."""
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        lines = f.read().split("\n")
    assert len(lines) <= 330  # 284 when written
    sections = [l[3:] for l in lines if l.startswith("## ")]
    for needed in ("Gallery", "Requirements and install", "Quick start: a soft union in five steps", "Concepts",
                   "Farm baking", "Known limitations", "Troubleshooting", "Documentation", "Citation", "License"):
        assert needed in sections, needed
    first_image = next(i for i, l in enumerate(lines) if l.startswith("!["))
    assert first_image < 20
    every_doc = {os.path.relpath(p, ROOT) for p in _pages() if "/docs/" in p}
    assert len(_links(os.path.join(ROOT, "README.md"))) > 40  # 50 when written
    linked = {os.path.normpath(l.partition("#")[0]) for l in _links(os.path.join(ROOT, "README.md"))}
    assert every_doc - linked == set(), "docs pages the README's index does not reach"
