"""The documentation: size budgets, relative links that resolve, and no development-log references
in any tracked text."""
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Characters, not bytes (the pages use non-ASCII symbols).
BUDGETS = {"README.md": 15_000, "models/MODEL_CARD.md": 12_000, "docs/experiments.md": 10_000}
DOCS_PAGE_BUDGET = 10_000

LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)\)")
DEV_LOG = r"session [0-9]|sessions [0-9]|stop [0-9]+\b|issue #[0-9]"


def _pages() -> list[Path]:
    pages = [ROOT / "README.md", ROOT / "models" / "MODEL_CARD.md", ROOT / "CHANGELOG.md"]
    return pages + sorted((ROOT / "docs").glob("*.md"))


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.+?)\s*#*$", text, flags=re.M)}


def _links(page: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)   # code blocks are not links
    text = re.sub(r"`[^`\n]*`", "", text)
    return LINK.findall(text) + IMAGE.findall(text)


def test_pages_exist_and_fit_their_budgets():
    for name in BUDGETS:
        assert (ROOT / name).is_file(), name
    topics = {"lattice-corpus", "model", "decoding", "runtime", "performance", "testing", "training"}
    have = {p.stem for p in (ROOT / "docs").glob("*.md")}
    assert topics <= have, f"missing docs pages: {sorted(topics - have)}"
    for page in _pages():
        rel = page.relative_to(ROOT).as_posix()
        budget = BUDGETS.get(rel, DOCS_PAGE_BUDGET if rel.startswith("docs/") else None)
        if budget is None:
            continue
        n = len(page.read_text(encoding="utf-8"))
        assert n <= budget, f"{rel}: {n} characters, budget {budget}"


def test_every_relative_link_resolves():
    bad = []
    for page in _pages():
        for target in _links(page):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):   # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            dest = page if not path else (page.parent / path).resolve()
            if not dest.exists():
                bad.append(f"{page.relative_to(ROOT)}: {target} (no such file)")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                bad.append(f"{page.relative_to(ROOT)}: {target} (no such heading)")
    assert not bad, "\n".join(bad)


def test_link_checker_catches_a_broken_link(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("# Top\n[ok](#top) [gone](missing.md) `[code](x.md)`\n```\n[block](y.md)\n```\n")
    assert _links(page) == ["#top", "missing.md"]
    assert "top" in _anchors(page)


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="needs a git checkout")
def test_no_development_log_references_in_tracked_text():
    """No numbered rounds of work, stops or issue numbers anywhere in the tree (code included)."""
    r = subprocess.run(["git", "grep", "-n", "-i", "-E", DEV_LOG], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode in (0, 1), r.stderr          # 1 = no match
    assert r.stdout == "", "development-log references:\n" + r.stdout


def test_the_pattern_matches_what_it_should():
    pat = re.compile(DEV_LOG, re.I)
    # built from parts, so that this file does not match its own check
    for text in ("Sess" + "ion 31: beam", "sess" + "ions 27-30", "after st" + "op 11's run", "see iss" + "ue #4"):
        assert pat.search(text), text
    for text in ("stop_at_dead_end", "a session of work", "stops at 4 nats", "the stop token"):
        assert not pat.search(text), text
