"""benchmarks/quadrupeds.py on results written by hand: only the current configs' runs count,
the tables' IQMs, the probability of improvement and the references."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

quadrupeds = pytest.importorskip("benchmarks.quadrupeds")
studies = pytest.importorskip("benchmarks.studies")


def write(out: Path, robot: str, variant: str, seed: int, errors: dict[int, float],
          sha: str | None = None) -> None:  # fmt: skip
    sha = sha or studies.config_sha(studies.variant_config(robot, variant, seed, 1))
    lines = [
        json.dumps(
            {
                "robot": robot,
                "variant": variant,
                "seed": seed,
                "checkpoint": step,
                "train_wall_s": 1.0,
                "config_sha": sha,
                "mean_return": 10.0,
                "fall_rate": 0.0,
                "mean_tracking_error_lin_vel": err,
                "mean_tracking_error_ang_vel": err / 2,
            }
        )  # fmt: skip
        for step, err in errors.items()
    ]
    (out / f"{robot}_{variant}_s{seed}.jsonl").write_text("\n".join(lines) + "\n")


@pytest.mark.slow  # rliable's bootstraps, a few seconds each
def test_the_table_reads_the_current_runs_and_scores_the_cpg_against_the_twin(tmp_path):
    for seed in (0, 1, 2):
        write(tmp_path, "spot", "cmd_steer", seed, {100_000: 0.6, 200_000: 0.3 + 0.01 * seed})
        write(tmp_path, "spot", "cmd_raw", seed, {100_000: 0.5, 200_000: 0.5})
    write(tmp_path, "spot", "cmd_raw", 3, {100_000: 0.0}, sha="an-older-config")  # ignored
    (tmp_path / "spot_stand_suite.json").write_text(json.dumps({
        "mean_tracking_error_lin_vel": 0.545, "mean_tracking_error_ang_vel": 0.232,
        "fall_rate": 0.0, "mean_return": 11.6}))  # fmt: skip
    found = quadrupeds.runs(tmp_path, quadrupeds.ARMS, "spot")
    assert sorted(found["cmd_raw"]) == [0, 1, 2]
    text = quadrupeds.table("spot", found, quadrupeds.references(tmp_path, "spot"))
    rows = {line.split(" |")[0]: line for line in text.splitlines() if line.startswith("| ")}
    assert "0.310 [" in rows["| 200,000 (n=3/3)"]  # the IQM of 0.30, 0.31, 0.32
    assert rows["| 200,000 (n=3/3)"].endswith("| 1.00 [1.00, 1.00] |")  # CPG lower every seed
    assert rows["| 100,000 (n=3/3)"].endswith("| 0.00 [0.00, 0.00] |")
    assert "0.545, 0.232, 0.0 %, 11.6" in rows["| standing at home"]


@pytest.mark.slow  # rliable's bootstraps, a few seconds each
def test_main_writes_its_report_beside_results_that_are_not_the_committed_ones(tmp_path):
    for seed in (0, 1):
        for variant in ("cmd_steer", "cmd_raw"):
            write(tmp_path, "barkour", variant, seed, {100_000: 0.5})
    assert quadrupeds.main(["--out", str(tmp_path)]) == 0
    report = (tmp_path / "report_quadrupeds.md").read_text()
    assert "**Barkour**" in report and "| 100,000 (n=2/2) |" in report
    assert (tmp_path / "quadrupeds.png").stat().st_size > 0
