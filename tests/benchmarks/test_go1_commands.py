"""benchmarks/go1_commands.py on results written by hand: the checkpoint each seed first reaches
the planar-error target, the targets' verdicts and the tables."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

go1_commands = pytest.importorskip("benchmarks.go1_commands")
studies = pytest.importorskip("benchmarks.studies")


def write(out: Path, variant: str, seed: int, errors: dict[int, float]) -> None:
    sha = studies.config_sha(studies.variant_config("go1", variant, seed, 1))
    lines = [
        json.dumps(
            {
                "robot": "go1",
                "variant": variant,
                "seed": seed,
                "checkpoint": step,
                "train_wall_s": step / 1000,
                "config_sha": sha,
                "mean_return": 10.0,
                "fall_rate": 0.0,
                "mean_tracking_error_lin_vel": err,
                "mean_tracking_error_ang_vel": err,
                "mean_smoothness_sm": 0.002,
                "mean_command_jerk": 0.04,
                "mean_cost_of_transport": 3.0,
            }
        )  # fmt: skip
        for step, err in errors.items()
    ]
    (out / f"go1_{variant}_s{seed}.jsonl").write_text("\n".join(lines) + "\n")


@pytest.mark.slow  # rliable's bootstraps, a few seconds each
def test_first_reached_and_the_targets_verdicts(tmp_path):
    # the CPG arm reaches 0.25 at 100k on both seeds, the twin at 500k and never
    for seed in (1, 2):
        write(tmp_path, "prior_cpg_short", seed, {100_000: 0.24, 200_000: 0.2, 1_000_000: 0.15})
    write(tmp_path, "prior_raw_short", 1, {100_000: 0.4, 200_000: 0.3, 500_000: 0.25})
    write(tmp_path, "prior_raw_short", 2, {100_000: 0.5, 200_000: 0.45, 500_000: 0.3})
    found = go1_commands.runs(tmp_path)
    assert go1_commands.first_reached(found["prior_raw_short"][1]) == (500_000, 500.0)
    assert go1_commands.first_reached(found["prior_raw_short"][2])[0] == 0
    text = go1_commands.targets(found, {})
    assert "_short at 1,000,000 (n=2): planar error 0.150 m/s (target 0.20: **met**)" in text
    assert "(prior_raw_short): **met** (median first checkpoint 100,000 against not" in text
    assert "P(improvement) > 0.75 on the planar error: **met** (P = 1.00" in text
    reach = go1_commands.reach_table(found)
    assert "| prior + joint residuals | 1 of 2 | 500,000, not reached | 500, - |" in reach
    tables = go1_commands.tables(found, {})
    assert "| 1,000,000 (n=0/0/0/2/0/0/0/0/0/0) |" in tables  # the four arms, then the earlier ones


def test_records_of_another_config_are_left_out(tmp_path):
    write(tmp_path, "prior_cpg", 1, {100_000: 0.2})
    path = tmp_path / "go1_prior_cpg_s1.jsonl"
    record = json.loads(path.read_text())
    record["config_sha"] = "0000000000"
    path.write_text(json.dumps(record) + "\n")
    assert go1_commands.runs(tmp_path)["prior_cpg"] == {}


@pytest.mark.slow  # rliable's bootstraps
def test_the_off_policy_table_shows_each_crossq_checkpoint(tmp_path):
    assert go1_commands.off_policy_table(go1_commands.runs(tmp_path, go1_commands.OFF_POLICY)) == ""
    for seed in (1, 2):
        write(tmp_path, "prior_cpg_crossq", seed, {20_000: 0.3, 50_000: 0.2})
    table = go1_commands.off_policy_table(go1_commands.runs(tmp_path, go1_commands.OFF_POLICY))
    rows = [line for line in table.splitlines() if "CrossQ" in line]
    assert len(rows) == 2  # the CPG arm's two checkpoints; the twin has no runs
    assert rows[1].startswith("| prior + foot-space CPG, CrossQ | 50,000 | 2 | 0.200 [0.200")
    assert rows[1].endswith("| 50 |")  # median wall time of the records (step / 1000)


@pytest.mark.slow  # rliable's bootstraps
def test_the_long_runs_after_the_fix_replace_those_before_it_in_the_summary(tmp_path):
    for variant, err in (("prior_cpg_logstd_m1", 0.19), ("prior_raw_logstd_m1", 0.09)):
        write(tmp_path, variant, 1, {1_000_000: err + 0.05, 3_000_000: err})
    write(tmp_path, "prior_cpg_short", 1, {1_000_000: 0.2})
    found = go1_commands.runs(tmp_path)
    summary = go1_commands.summary(found, {})
    assert "(`prior_cpg_logstd_m1`) | 3M | 1 | 0.190 |" in summary  # none after the fix ran on
    assert "`prior_cpg_short`) | 3M" not in summary
    write(tmp_path, "prior_cpg_short_logstd_m2", 1, {1_000_000: 0.22, 3_000_000: 0.17})
    summary = go1_commands.summary(go1_commands.runs(tmp_path), {})
    assert "(`prior_cpg_short_logstd_m2`) | 3M | 1 | 0.170 |" in summary  # the newer configs
    assert "logstd_m1" not in summary
    for variant, err in (("prior_cpg_short", 0.15), ("prior_raw_short", 0.08)):
        write(tmp_path, variant, 1, {1_000_000: err + 0.05, 3_000_000: err})
    found = go1_commands.runs(tmp_path)
    summary = go1_commands.summary(found, {})
    assert "(`prior_cpg_short`) | 3M | 1 | 0.150 |" in summary
    assert "(`prior_raw_short`) | 3M | 1 | 0.080 |" in summary
    assert "logstd_m1" not in summary
    text = go1_commands.targets(found, {})
    assert "after the fix: prior_cpg_short (n=1) planar error 0.150 m/s" in text
    assert "before the fix: prior_cpg_logstd_m1 (n=1) planar error 0.190 m/s" in text
