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
