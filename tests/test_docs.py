"""The docs' generated parts match what the code says; the README stays a short first read
whose links and markers the tools rely on."""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "figures"))

import action_tables  # noqa: E402

import cpg_env  # noqa: E402

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)|src=\"([^\"]+)\"")


def test_action_tables_are_current():
    robots = (ROOT / "docs" / "robots.md").read_text()
    for env_id in cpg_env.ENV_IDS:
        assert action_tables.action_table(env_id) in robots, f"regenerate the table of {env_id}"


def _anchors(page: Path) -> set[str]:
    """GitHub's anchors of a page's headings (outside code blocks)."""
    found: set[str] = set()
    fenced = False
    for line in page.read_text().splitlines():
        fenced ^= line.startswith("```")
        if fenced or not line.startswith("#"):
            continue
        slug = re.sub(r"[^\w\- ]", "", line.lstrip("#").strip().lower()).replace(" ", "-")
        n = 0
        while (anchor := slug if n == 0 else f"{slug}-{n}") in found:
            n += 1
        found.add(anchor)
    return found


def test_relative_links_reach_files_and_headings():
    broken = []
    for page in PAGES:
        for match in LINK.finditer(page.read_text()):
            target = match.group(1) or match.group(2)
            if re.match(r"[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
            elif anchor and file.suffix == ".md" and anchor not in _anchors(file):
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, "broken links: " + ", ".join(broken)


def test_docs_index_lists_every_page():
    index = (ROOT / "docs" / "index.md").read_text()
    pages = sorted(p.name for p in (ROOT / "docs").glob("*.md") if p.name != "index.md")
    missing = [name for name in pages if f"]({name})" not in index]
    assert not missing, f"docs/index.md does not list {', '.join(missing)}"


def test_readme_is_a_short_first_read_with_its_markers():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 250, "the reference belongs in docs/, the README is a start"
    # .ci/run mirrors these two commands; benchmarks/report.py rewrites between the summary
    # markers; the command-following study fills the Go1 section between its markers.
    for line in (
        'pip install torch==2.13.0 && pip install -e ".[dev]"',
        "python -m pytest -q",
        "<!-- summary:start -->",
        "<!-- summary:end -->",
        "<!-- go1-commands:start -->",
        "<!-- go1-commands:end -->",
    ):
        assert line in readme.splitlines(), line
    assert "](docs/index.md)" in readme


def _scripts() -> list[Path]:
    folders = ("agents", "benchmarks", "examples", "docs/figures")
    return [ROOT / "train.py", *(p for f in folders for p in sorted((ROOT / f).rglob("*.py")))]


def test_every_command_line_flag_says_what_it_does():
    import ast

    missing = []
    for path in _scripts():
        for node in ast.walk(ast.parse(path.read_text())):
            if not (
                isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "add_argument"
            ):
                continue
            if not any(k.arg == "help" for k in node.keywords):
                missing.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not missing, f"add_argument without help: {', '.join(missing)}"


def test_agents_and_benchmarks_import_without_a_cycle():
    import subprocess

    script = ROOT / "docs" / "figures" / "import_graph.py"
    done = subprocess.run([sys.executable, str(script), "--check"], capture_output=True,
                          text=True, timeout=60)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith("no cycle")
