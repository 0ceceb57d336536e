"""Every variant of the learning benchmark resolves to a config that builds its env."""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path

import gymnasium as gym
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

learning = pytest.importorskip("benchmarks.learning")
maintenance = pytest.importorskip("benchmarks.maintenance")
studies = pytest.importorskip("benchmarks.studies")

VARIANTS = [(robot, name) for robot, names in studies.read_variants().items() for name in names]


@pytest.mark.parametrize(("robot", "variant"), VARIANTS, ids=[f"{r}-{v}" for r, v in VARIANTS])
def test_variant_resolves_and_builds_its_env(robot, variant):
    config = studies.variant_config(robot, variant, seed=0, total=1000)
    arm, _ = studies.variant_spec(robot, variant)
    # cpg_* changes the CPG arm's config, raw_* the raw arm's; the command-following study's
    # arms (cmd_*, prior_*, gaits_*) name theirs among their words (cmd_steer* is the CPG's),
    # and a raw arm around the prior is a foot-space id whose action is a joint-target
    # residual; another algorithm's variant ends in its name
    from agents.sb3.algorithms import ALGOS

    head, _, algo = variant.rpartition("_")
    if algo in ALGOS and head:
        assert config["algo"] == algo
        variant = head
    assert arm in variant.split("_") or variant.startswith("cmd_steer")
    residual = config["env_kwargs"].get("joint_residual") is not None
    assert (config["env_id"].endswith("Raw-v0") or residual) == (arm == "raw")
    env = gym.make(config["env_id"], **config["env_kwargs"])
    try:
        env.reset(seed=0)
        env.step(env.action_space.sample())
    finally:
        env.close()


@pytest.mark.slow  # hashes every variant's config and reads every results file
def test_every_committed_result_is_of_its_variants_current_config():
    # The report reads only results stamped with their variant's current config hash. A config
    # changed without keeping its results under a variant that pins it would drop them silently.
    out = studies.ROOT / "benchmarks" / "results"
    variant_sha = functools.cache(studies.variant_sha)  # a config per variant, not per file
    checked = 0
    for path in sorted(out.glob("*_s*.jsonl")):
        records = studies.read_results(path)
        if not records or records[0].get("robot") not in studies.ROBOT_KEYS:
            continue  # not a result file of this benchmark (benchmarks/rllib_learning.py's)
        first = records[0]
        sha = variant_sha(first["robot"], first["variant"])
        stale = [r["checkpoint"] for r in records if r.get("config_sha") != sha]
        assert not stale, f"{path.name}: checkpoints {stale} are not of the current config"
        checked += 1
    for path in sorted(out.glob("final/*.json")):
        parts = studies.split_run_name(path.stem)
        assert parts is not None, f"{path.name} is not named <robot>_<variant>__s<seed>"
        robot, variant, _ = parts
        sha = variant_sha(robot, variant)
        assert json.loads(path.read_text()).get("config_sha") == sha, path.name
        checked += 1
    assert checked > 0


# Logged before config_sha hashed only the learning keys; its settings are its variant's.
OLDER_HASH = {("ant", "cpg_logstd_m1_lr1e4")}


@pytest.mark.slow  # hashes every variant's config and reads every results file
def test_every_logged_tuning_trial_resolves_to_its_variant():
    # A trial's variant must say what ran, so the log can be checked: each variant still defined
    # resolves to the hash logged with its trial (the oldest trials, scored otherwise, are history
    # under hist_* names without a definition).
    log = studies.read_results(studies.ROOT / "benchmarks" / "results" / "tuning.jsonl")
    variants = studies.read_variants()
    variant_sha = functools.cache(studies.variant_sha)  # the seed is not hashed
    checked = 0
    for trial in log:
        robot, variant = trial["robot"], trial["variant"]
        if (robot, variant) in OLDER_HASH:
            continue
        if variant not in variants.get(robot, {}):
            assert variant.startswith("hist_"), f"{robot} {variant}: logged, but not defined"
            continue
        sha = variant_sha(robot, variant)
        assert sha == trial["config_sha"], f"{robot} {variant}: resolves to {sha}"
        checked += 1
    assert checked >= 30


def test_run_dirs_that_cannot_be_continued_are_moved_aside(tmp_path):
    import yaml

    config = studies.variant_config("swimmer", "cpg", seed=0, total=1000)
    sha = studies.config_sha(config)
    other = studies.config_sha(studies.variant_config("swimmer", "cpg_amplitude15", 0, 1000))
    runs = {}
    for name, with_model in [("ok", True), ("interrupted", False), ("old", True)]:
        run_dir = runs[name] = tmp_path / name
        run_dir.mkdir()
        (run_dir / "config.yaml").write_text(yaml.safe_dump(config))
        if with_model:
            (run_dir / "model.zip").write_bytes(b"")
    (tmp_path / "empty").mkdir()
    learning._fresh_run_dir(runs["ok"], sha)
    learning._fresh_run_dir(runs["interrupted"], sha)  # its first segment saved no model
    learning._fresh_run_dir(runs["old"], other)  # trained with another config
    learning._fresh_run_dir(tmp_path / "empty", sha)
    left = sorted(p.name.split("__stale_")[0] + ("*" if "__stale_" in p.name else "")
                  for p in tmp_path.iterdir())  # fmt: skip
    assert left == ["empty", "interrupted*", "ok", "old*"]


def test_a_segment_stopped_short_of_its_checkpoint_is_not_recorded(tmp_path, monkeypatch):
    """A SIGTERM'd training segment returns (snapshot saved) before its checkpoint: the job
    stops without evaluating that model as the checkpoint's."""
    import agents.backends

    class Stopped:
        def start(self, config, run_dir, options):
            return {"timesteps": 30_720, "rollout_steps": 2048, "interrupted": True,
                    "wall_time_s": 1.0}  # fmt: skip

    monkeypatch.setattr(agents.backends, "backend_of", lambda config: Stopped())
    monkeypatch.setattr(agents.backends, "load_agent", lambda run_dir: pytest.fail("evaluated"))
    with pytest.raises(SystemExit) as stop:
        learning.run_job("swimmer", "cpg", 0, [50_000, 100_000], tmp_path, episodes=1)
    assert stop.value.code == 1
    assert not studies.results_path(tmp_path, "swimmer", "cpg", 0).exists()


def _sha(robot, variant):
    return studies.variant_sha(robot, variant)


def test_pin_keeps_an_arms_results_under_the_variant_of_their_old_config(tmp_path):
    # swimmer's cpg_amplitude15 gives the CPG config as it was before amplitudes went to 1.75
    old = _sha("swimmer", "cpg_amplitude15")
    record = {"robot": "swimmer", "variant": "cpg", "seed": 0, "checkpoint": 50000}
    (tmp_path / "swimmer_cpg_s0.jsonl").write_text(json.dumps({**record, "config_sha": old}) + "\n")
    (tmp_path / "swimmer5_cpg_s0.jsonl").write_text("{}\n")  # another robot: untouched
    (tmp_path / "swimmer_cpg_stiff_s0.jsonl").write_text("{}\n")  # another variant: untouched
    (tmp_path / "final").mkdir()
    (tmp_path / "final" / "swimmer_cpg__s0.json").write_text(json.dumps({"config_sha": old}))
    (tmp_path / "runs" / "swimmer_cpg__s0").mkdir(parents=True)
    (tmp_path / "runs" / "swimmer_cpg__s0__stale_1").mkdir()  # moved aside: left alone
    maintenance.pin(tmp_path, "swimmer", "cpg", "cpg_amplitude15")
    pinned = studies.read_results(tmp_path / "swimmer_cpg_amplitude15_s0.jsonl")
    assert pinned == [{**record, "variant": "cpg_amplitude15", "config_sha": old}]
    assert sorted(p.name for p in tmp_path.glob("*.jsonl")) == [
        "swimmer5_cpg_s0.jsonl", "swimmer_cpg_amplitude15_s0.jsonl",
        "swimmer_cpg_stiff_s0.jsonl"]  # fmt: skip
    assert [p.name for p in (tmp_path / "final").iterdir()] == ["swimmer_cpg_amplitude15__s0.json"]
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == [
        "swimmer_cpg__s0__stale_1", "swimmer_cpg_amplitude15__s0"]  # fmt: skip
    # and back: a variant's results become the arm's only if the arm gives their config
    with pytest.raises(SystemExit, match="swimmer_cpg_amplitude15_s0.jsonl was trained with"):
        maintenance.pin(tmp_path, "swimmer", "cpg_amplitude15", "cpg")


def test_pin_refuses_results_of_another_config_and_moves_nothing(tmp_path):
    now = {"robot": "swimmer", "variant": "cpg", "config_sha": _sha("swimmer", "cpg")}
    (tmp_path / "swimmer_cpg_s0.jsonl").write_text(json.dumps(now) + "\n")
    with pytest.raises(SystemExit, match="swimmer_cpg_s0.jsonl was trained with config"):
        maintenance.pin(tmp_path, "swimmer", "cpg", "cpg_amplitude15")
    with pytest.raises(SystemExit, match="must be two names of one arm of swimmer"):
        maintenance.pin(tmp_path, "swimmer", "raw", "cpg_amplitude15")
    with pytest.raises(SystemExit, match="no results of swimmer's cpg_amplitude15"):
        maintenance.pin(tmp_path, "swimmer", "cpg_amplitude15", "cpg")
    assert [p.name for p in tmp_path.iterdir()] == ["swimmer_cpg_s0.jsonl"]


def test_run_names_split_into_robot_variant_and_seed():
    assert studies.split_run_name("halfcheetah_raw_rlzoo__s2") == ("halfcheetah", "raw_rlzoo", 2)
    for name in ("ant_cpg__s0__stale_17", "rllib_ant_s0", "ant_cpg", "ant___s1"):
        assert studies.split_run_name(name) is None, name
