"""agents.config directly: overrides, sections, and which errors answer before a trainer loads."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from agents.config import ConfigError, load_config

ROOT = Path(__file__).resolve().parents[2]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "config.yaml"
    path.write_text(text)
    return path


def test_an_empty_mapping_empties_a_section_and_a_mapping_merges(tmp_path):
    text = "env_kwargs: {mu: 5.0, kp: 200}\nppo: {policy_kwargs: {net_arch: [8]}}\n"
    path = write(tmp_path, text)
    assert load_config(path, ["env_kwargs={}"])["env_kwargs"] == {}
    merged = load_config(path, ["env_kwargs={kd: 1}"])["env_kwargs"]
    assert merged == {"mu": 5.0, "kp": 200, "kd": 1}
    assert load_config(path, ["ppo.policy_kwargs={}"])["ppo"] == {"policy_kwargs": {}}
    # where the section was not set, {} sets it empty, as any value would
    assert load_config(path, ["log_std_schedule={}"])["log_std_schedule"] == {}


@pytest.mark.parametrize(
    "override, message",
    [
        ("eval={}", "eval needs freq and episodes, got {}"),
        ("seed={}", "seed must be a number, got {}"),
        ("nope={}", "unknown config key 'nope'"),
        ("torch_threads=-1", "torch_threads must be >= 0 (0: torch's default), got -1"),
    ],
)
def test_emptying_what_is_not_an_optional_section_is_one_clear_error(tmp_path, override, message):
    with pytest.raises(ConfigError, match="^" + message.replace("(", r"\(").replace(")", r"\)")):
        load_config(write(tmp_path, ""), [override])


def test_torch_threads_defaults_to_one(tmp_path):
    assert load_config(write(tmp_path, ""))["torch_threads"] == 1


# Each of these is found before Stable-Baselines3 (and torch) is imported: seconds saved on a
# busy machine, for the most common mistakes. The ppo section itself needs SB3's signature.
EARLY = [
    "n_env: 4\nppo: {n_steps: 64}\n",
    "ppo: {n_steps: 64}\nenv_kwargs: {kpp: 1}\n",
    "ppo: {n_steps: 64}\nseed: x\n",
    "ppo: {n_steps: 64}\neval: {every: 3}\n",
    "ppo: {n_steps: 64}\nenv_id: cpg_env/Snake-v0\n",
]


@pytest.mark.parametrize("text", EARLY)
def test_config_errors_answer_before_the_trainer_is_imported(tmp_path, text):
    script = (
        "import sys\n"
        "from agents.config import ConfigError, load_config\n"
        "try:\n"
        f"    load_config({str(write(tmp_path, text))!r})\n"
        "except ConfigError:\n"
        "    print(sorted(m for m in ('torch', 'stable_baselines3', 'ray') if m in sys.modules))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=60
    )
    assert done.stdout.strip() == "[]", done.stdout + done.stderr


def test_a_ppo_typo_is_still_found(tmp_path):
    with pytest.raises(ConfigError, match="unknown config key 'ppo.n_step'"):
        load_config(write(tmp_path, "ppo: {n_step: 64}\n"))


def test_batched_vec_env_needs_a_native_vector_env_and_says_so_before_a_run_starts(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("env_id: cpg_env/QuadrupedsFoot-v0\nvec_env: batched\n")
    with pytest.raises(ConfigError, match=r"^vec_env: batched needs an id with a native vector "
                                          r"env \(cpg_env.vector\); cpg_env/QuadrupedsFoot-v0 "
                                          r"has none: use vec_env dummy or subproc$"):  # fmt: skip
        load_config(path)
    path.write_text("env_id: cpg_env/SpotFoot-v0\nvec_env: batched\n")
    assert load_config(path)["vec_env"] == "batched"
