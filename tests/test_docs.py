"""The README's generated parts match what the code says."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "figures"))

import action_tables  # noqa: E402

import cpg_env  # noqa: E402


def test_readme_action_tables_are_current():
    readme = (ROOT / "README.md").read_text()
    for env_id in cpg_env.ENV_IDS:
        assert action_tables.action_table(env_id) in readme, f"regenerate the table of {env_id}"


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
