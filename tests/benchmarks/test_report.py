"""The benchmark report's statistics against values computed by hand."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

report = pytest.importorskip("benchmarks.report")
stats = pytest.importorskip("benchmarks.stats")


@pytest.mark.slow  # rliable's bootstraps
def test_iqm_is_the_mean_of_the_middle_half():
    scores = np.array([0.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 100.0])
    iqm, lo, hi = stats.iqm_ci(scores, reps=500)
    assert iqm == pytest.approx(12.5)  # 11, 12, 13, 14: the outer quarters are cut
    assert lo <= iqm <= hi and hi - lo < 100


@pytest.mark.slow  # rliable's bootstraps
def test_intervals_are_the_same_on_every_call():
    scores = np.array([246.6, 250.0, 230.0, 263.2, 258.7])
    first = stats.iqm_ci(scores, reps=500)
    stats._iqm_ci.cache_clear()
    np.random.seed(123)  # noqa: NPY002  (whatever the global state)
    assert stats.iqm_ci(scores, reps=500) == first
    x, y = np.array([1.0, 3.0, 5.0]), np.array([2.0, 2.5, 4.0])
    assert stats.improvement_ci(x, y, reps=500) == stats.improvement_ci(x, y, reps=500)


@pytest.mark.slow  # rliable's bootstraps
def test_probability_of_improvement_and_verdict():
    better, worse = np.array([5.0, 6.0, 7.0, 8.0]), np.array([1.0, 2.0, 3.0, 4.0])
    p, lo, hi = stats.improvement_ci(better, worse, reps=500)
    assert (p, lo, hi) == (1.0, 1.0, 1.0)
    assert stats.verdict(lo, hi) == "CPG better"
    p, lo, hi = stats.improvement_ci(np.array([1.0, 3.0]), np.array([2.0, 2.0]), reps=500)
    assert p == 0.5 and stats.verdict(lo, hi) == "not significant"


def _final(out, robot, arm, seed, **numbers):
    from benchmarks.studies import POWER_SAMPLING, config_sha, variant_config

    record = {"config_sha": config_sha(variant_config(robot, arm, 0, 1)), **numbers}
    record["power_sampling"] = POWER_SAMPLING
    path = out / "final" / f"{robot}_{arm}__s{seed}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record))


def test_final_policy_table_gives_the_hand_computed_means_ratios_and_flips(tmp_path):
    common = {"mean_command_jerk": 0.01, "mean_max_command_jump": 0.1, "timesteps": 1_000_448}
    _final(tmp_path, "halfcheetah", "cpg", 0, mean_return=3000.0, mean_smoothness_sm=0.01,
           mean_smoothness_sm_above_10hz=0.004, mean_saturated_fraction=0.1,
           mean_cost_of_transport=2.0, flipped_fraction=1.0, **common)  # fmt: skip
    _final(tmp_path, "halfcheetah", "cpg", 1, mean_return=1000.0, mean_smoothness_sm=0.03,
           mean_smoothness_sm_above_10hz=0.006, mean_saturated_fraction=0.3,
           mean_cost_of_transport=4.0, flipped_fraction=0.0, **common)  # fmt: skip
    _final(tmp_path, "halfcheetah", "raw", 0, mean_return=4000.0, mean_smoothness_sm=0.2,
           mean_smoothness_sm_above_10hz=0.15, mean_saturated_fraction=0.9,
           mean_cost_of_transport=6.0, flipped_fraction=0.1,
           **{**common, "timesteps": 200_192})  # fmt: skip
    # a final without today's metrics (written before they were added) is left out
    _final(tmp_path, "halfcheetah", "raw", 2, mean_return=0.0, mean_smoothness_sm=1.0,
           mean_cost_of_transport=1.0, flipped_fraction=1.0, **common)  # fmt: skip
    # a final of the older power sampling (once per env step) is left out
    _final(tmp_path, "halfcheetah", "raw", 1, mean_return=0.0, mean_smoothness_sm=1.0,
           mean_smoothness_sm_above_10hz=0.5, mean_saturated_fraction=1.0,
           mean_cost_of_transport=1.0, flipped_fraction=1.0, **common)  # fmt: skip
    old = tmp_path / "final" / "halfcheetah_raw__s1.json"
    old.write_text(json.dumps({k: v for k, v in json.loads(old.read_text()).items()
                               if k != "power_sampling"}))  # fmt: skip
    summary = {}
    lines = report._smoothness_lines(tmp_path, "halfcheetah", summary)
    table = [line for line in lines if line.startswith("|")]
    assert "the last model of each run, CPG 2 at 1M, raw 1 at 200k;" in lines[1]
    assert len({line.count("|") for line in table}) == 1  # every row has the header's cells
    # Sm 0.02, of it 0.005 above 10 Hz and 0.015 up to 10 Hz; forces at limit 20 %
    assert table[2].split("|")[2:] == [" 2000.0 ", " 0.02 ", " 0.015 ", " 0.005 ", " 0.01 ",
                                       " 0.100 ", " 20% ", " 3.000 ", " 50% ", ""]  # fmt: skip
    # raw / CPG: Sm 0.2 / 0.02, up to 10 Hz 0.05 / 0.015, above 0.15 / 0.005, jerk 1
    assert table[4].split("|")[3:7] == [" 10.0x ", " 3.3x ", " 30.0x ", " 1.0x "]
    assert summary["cot"] == (3.0, 6.0)
    assert "Sm at least 5x lower: **met** (10.0x)" in summary["targets"][0]
    assert "at equal or higher return: **missed** (2000.0 vs 4000.0)" in summary["targets"][0]


@pytest.mark.slow  # evaluates runs and draws a figure
def test_spectrum_figure_names_the_runs_it_lacks(tmp_path):
    import subprocess

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "spectrum.py"
    done = subprocess.run(
        [sys.executable, str(script), "--runs", str(tmp_path), "--out", str(tmp_path / "x.png")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 1
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith(f"spectrum.py: no trained model in {tmp_path} for swimmer_cpg__s0, ")
    assert not (tmp_path / "x.png").exists()


def _record(out, robot, arm, seed, checkpoint, **numbers):
    from benchmarks.studies import config_sha, variant_config

    record = {"robot": robot, "arm": arm, "variant": arm, "seed": seed, "checkpoint": checkpoint,
              "config_sha": config_sha(variant_config(robot, arm, 0, 1)), **numbers}  # fmt: skip
    with (out / f"{robot}_{arm}_s{seed}.jsonl").open("a") as f:
        f.write(json.dumps(record) + "\n")


@pytest.mark.slow  # seven bootstraps at the report's 2000 resamples
def test_tracking_table_and_targets_of_a_commanded_robot(tmp_path):
    # CPG errors 0.2 and 0.4 at 50k (IQM of two: their mean 0.3), raw 0.5: CPG tracks better;
    # at 200k CPG 0.6 against raw 0.2: missed there. Falls at 200k: CPG 10 %, raw 30 %.
    for seed, (e50, e200) in enumerate(((0.2, 0.6), (0.4, 0.6))):
        _record(
            tmp_path,
            "go1",
            "cpg",
            seed,
            50_000,
            mean_return=1.0,
            mean_tracking_error_lin_vel=e50,
            mean_tracking_error_ang_vel=0.1,
            fall_rate=0.0,
        )
        _record(
            tmp_path,
            "go1",
            "cpg",
            seed,
            200_000,
            mean_return=1.0,
            mean_tracking_error_lin_vel=e200,
            mean_tracking_error_ang_vel=0.1,
            fall_rate=0.1,
        )
        _record(
            tmp_path,
            "go1",
            "raw",
            seed,
            50_000,
            mean_return=1.0,
            mean_tracking_error_lin_vel=0.5,
            mean_tracking_error_ang_vel=0.2,
            fall_rate=0.0,
        )
        _record(
            tmp_path,
            "go1",
            "raw",
            seed,
            200_000,
            mean_return=1.0,
            mean_tracking_error_lin_vel=0.2,
            mean_tracking_error_ang_vel=0.2,
            fall_rate=0.3,
        )
    targets: list[str] = []
    lines = report.tracking_lines(tmp_path, "go1", targets)
    rows = [line for line in lines if line.startswith("| 50,000") or line.startswith("| 200,000")]
    assert rows[0].split("|")[2:4] == [" 0.300 (n=2) ", " 0.500 (n=2) "]
    assert rows[1].split("|")[6:8] == [" 10% (n=2) ", " 30% (n=2) "]
    assert (
        "at 50k to 200k: **missed** (50,000: 0.300 vs 0.500; 200,000: 0.600 vs 0.200)"
        in (targets[0])
    )
    assert "**not yet measured** (runs reach 200,000 steps)" in targets[1]
    assert "falls less often at its last checkpoint: **met** (200,000: 10% vs 30%)" in targets[2]
    # a robot whose records have no tracking errors gets no table
    assert report.tracking_lines(tmp_path, "swimmer", []) == []


def test_a_trial_logged_at_several_budgets_counts_once_at_its_largest(tmp_path):
    rows = [
        {"robot": "go1", "arm": "raw", "variant": "raw_base", "seed": 100, "budget": b,
         "mean_return": r}
        for b, r in ((50_000, 16.0), (200_000, 15.6), (100_000, 15.9))
    ] + [{"robot": "go1", "arm": "raw", "variant": "raw_x", "seed": 100, "budget": 200_000,
          "mean_return": 15.5}]  # fmt: skip
    (tmp_path / "tuning.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    lines = report.tuning_section(tmp_path)
    assert "| go1 | raw | 2 | raw_base | 15.6 | 200,000 |" in lines


@pytest.mark.slow  # a whole report: bootstraps at 2000 resamples
def test_a_report_of_another_results_folder_stays_in_it(tmp_path):
    # A study run into a scratch folder must not overwrite the committed docs and README.
    from benchmarks.studies import ROOT

    docs = {p: p.read_bytes() for p in (ROOT / "README.md", ROOT / "docs" / "benchmarks.md")}
    figure = ROOT / "docs" / "learning_swimmer.png"
    figure_bytes = figure.read_bytes()
    for seed, (cpg, raw) in enumerate(((300.0, 40.0), (320.0, 50.0))):
        _record(tmp_path, "swimmer", "cpg", seed, 50_000, mean_return=cpg)
        _record(tmp_path, "swimmer", "raw", seed, 50_000, mean_return=raw)
    report.write_report(tmp_path)
    text = (tmp_path / "report.md").read_text()
    assert "| Swimmer | 310 | 45 |" in text  # the summary row: IQM of two is their mean
    assert [p.name for p in tmp_path.glob("*.png")] == ["learning_swimmer.png"]
    assert {p: p.read_bytes() for p in docs} == docs
    assert figure.read_bytes() == figure_bytes


@pytest.mark.slow  # bootstraps at the report's 2000 resamples
def test_the_aggregate_leaves_out_robots_without_runs_to_the_full_budget(tmp_path):
    """Two robots with 1M runs and one stopped at 200k: the aggregate keeps its 1M row and
    names the short robot, instead of stopping at the steps all three share."""
    for seed in (0, 1):
        for robot in ("swimmer", "ant", "hopper"):
            for step in (50_000, 200_000, 1_000_000):
                if robot == "hopper" and step > 200_000:
                    continue
                for arm, score in (("cpg", 2.0 + seed), ("raw", 1.0 + seed)):
                    _record(tmp_path, robot, arm, seed, step, mean_return=score * step / 1e5)
    text = "\n".join(report.aggregate_section(tmp_path))
    assert "The 2 benchmark robots with runs to 1,000,000 steps" in text
    left_out = text.split("published reference; ")[1].split(" left out until they have them")[0]
    assert "hopper" in left_out.split(", ") and "ant" not in left_out.split(", ")
    assert "| 1,000,000 |" in text and "| 200,000 |" in text
