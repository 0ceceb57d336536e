"""benchmarks/gait_command.py on briefly trained policies (a gaits run and per-gait twins,
through train.py): the coupled switch of the gait command has no jump where an instantaneous
phase reset jumps, per-gait rows cover every gait, and bad input gets one line and exit 2."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks import gait_command

ROOT = Path(__file__).resolve().parents[2]


def _train(config: str, run_dir: Path, *sets: str) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    args = [sys.executable, "train.py", f"configs/{config}.yaml", "--total-timesteps", "1024",
            "--n-envs", "2", "--run-dir", str(run_dir), "--no-progress",
            "--set", "vec_env=dummy", "--set", "ppo.batch_size=256"]  # fmt: skip
    for s in sets:
        args += ["--set", s]
    return subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env=env)  # fmt: skip


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("gait_command")
    out = {g: base / g for g in ("gaits", "trot", "bound", "learned")}
    # two gaits keep it short: the sequence trot, bound, trot; the four train side by side
    jobs = [_train("go1_gaits_cpg", out["gaits"], "env_kwargs.gaits=[trot, bound]")]
    jobs += [_train("go1_prior_raw", out[g], f"env_kwargs.gait={g}") for g in ("trot", "bound")]
    jobs.append(_train("go1_cpg", out["learned"], "env_id=cpg_env/Go1Foot-v0",
                       "env_kwargs.gait=null"))  # fmt: skip
    for job in jobs:
        _, err = job.communicate(timeout=120)
        assert job.returncode == 0, err
    return out


@pytest.mark.slow  # three short trainings through the CLI, then a few episodes
def test_switches_and_per_gait_rows(runs, monkeypatch):
    from agents.backends import load_agent

    monkeypatch.setattr(gait_command, "COMMANDS", {"forward 0.4": (0.4, 0.0, 0.0)})
    monkeypatch.setattr(gait_command, "EPISODE_S", 1.0)
    gaits = load_agent(runs["gaits"])
    row = gait_command.held(gaits, "bound", seed=0)
    assert row["gait"] == "bound" and len(row["rows"]) == 1 and 0.0 <= row["agreement"] <= 1.0
    same = {"trot": gaits, "bound": gaits}
    order = ["trot", "bound", "trot"]
    coupled = gait_command.switches(same, order, "coupled", 1.5, seed=0)
    reset = gait_command.switches(same, order, "reset", 1.5, seed=0)
    # the first switch: the same steps up to it, then a jump only where the phases reset
    (c_before, _, c_after, _), (r_before, _, r_after, _) = (
        coupled["per_switch"][0], reset["per_switch"][0])  # fmt: skip
    assert c_before == r_before
    assert c_after < 2.5 * c_before
    assert r_after > 10 * r_before
    twins = {g: load_agent(runs[g]) for g in ("trot", "bound")}
    swap = gait_command.switches(twins, order, "swap", 1.5, seed=0)
    assert len(swap["classified"]) == 3 and swap["trace"]


@pytest.mark.slow
def test_the_cli_refuses_missing_twins_and_a_run_without_gaits(runs, tmp_path, capsys):
    code = gait_command.main(["--gaits-run", str(runs["gaits"]), "--twins",
                              f"trot={runs['trot']}", "--out", str(tmp_path)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "lacks a run for ['bound']" in err
    code = gait_command.main(["--gaits-run", str(runs["trot"]), "--twins", f"trot={runs['trot']}"])
    err = capsys.readouterr().err
    assert code == 2 and "not trained with gaits" in err
    code = gait_command.main(["--gaits-run", str(tmp_path / "none"), "--twins", "trot"])
    assert code == 2 and "run directory not found" in capsys.readouterr().err


@pytest.mark.slow
def test_a_learned_phases_policy_is_analysed_per_speed(runs, monkeypatch):
    from agents.backends import load_agent

    monkeypatch.setattr(gait_command, "SPEEDS", (0.4, 0.8))
    monkeypatch.setattr(gait_command, "EPISODE_S", 1.0)
    rows = gait_command.by_speed(load_agent(runs["learned"]), seed=0)
    assert [r["command"] for r in rows] == [0.4, 0.8]
    from agents.gait import GAIT_NAMES

    assert all(r["gait"] in GAIT_NAMES and len(r["duty_factor"]) == 4 for r in rows)
    text = gait_command.tables({"gaits": [], "twins": [], "switches": [], "learned": rows})
    assert "| 0.4 |" in text and "| 0.8 |" in text
