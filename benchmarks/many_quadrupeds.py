"""One foot-space policy for the Go1, Spot and Barkour (``cpg_env/QuadrupedsFoot-v0``,
configs/quadrupeds_cpg.yaml) against the policies trained on each robot alone (the
``cmd_steer`` arms of benchmarks/learning.py: the same layer, command schedule and PPO), on the
command suite of each robot; tables into docs/quadrupeds.md (between its ``many-quadrupeds``
markers).

    python -m benchmarks.many_quadrupeds [--seeds 0] [--total 1000000] [--out benchmarks/results]
        [--report]

Trains the shared policy through ``train.py`` (one run per seed, resumed where a run directory
exists: ``<out>/runs/quadrupeds_cpg__s<seed>``), then evaluates it on each robot alone (its
env with ``robots=[name]``: the same observation, the robot's size included) on the command
suite, into ``<out>/many_quadrupeds/s<seed>.jsonl`` (one line per robot; a folder of its own,
apart from benchmarks/learning.py's ``<robot>_<variant>_s<seed>.jsonl``). ``--report`` only
writes the tables. The single-robot arms' columns are their committed results (IQM over seeds)
at 200k, 500k and 1M steps; each robot saw about a third of the shared run's steps.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from benchmarks.go1_commands import LIN, YAW, _cell, at, runs
from benchmarks.report import replace_block
from benchmarks.studies import RESULTS, writes_docs

__all__ = ["ROBOTS", "main"]

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- many-quadrupeds:start -->", "<!-- many-quadrupeds:end -->"
ROBOTS = {"go1": "Go1", "spot": "Spot", "barkour": "Barkour"}
CONFIG = ROOT / "configs" / "quadrupeds_cpg.yaml"
ALONE = (200_000, 500_000, 1_000_000)  # the single-robot arms' checkpoints shown


def train(out: Path, seed: int, total: int) -> Path:
    """Train (or resume) the shared policy of ``seed`` to ``total`` steps through train.py."""
    run = out / "runs" / f"quadrupeds_cpg__s{seed}"
    cmd = [sys.executable, str(ROOT / "train.py")]
    if (run / "model").is_dir():
        cmd += ["--resume", str(run), "--total-timesteps", str(total)]
    else:
        cmd += [str(CONFIG), "--seed", str(seed), "--total-timesteps", str(total),
                "--run-dir", str(run)]  # fmt: skip
    subprocess.run(cmd, check=True, cwd=ROOT)
    return run


def evaluate_run(run: Path, seed: int, out: Path) -> list[dict[str, Any]]:
    """The shared policy on each robot's command suite, one record per robot."""
    from agents.backends import load_agent
    from agents.commands import SUITE_STEPS, command_suite
    from agents.config import EVAL_SEED
    from agents.episodes import evaluate

    manifest = json.loads((run / "model" / "manifest.json").read_text())
    records = []
    for key, name in ROBOTS.items():
        agent = load_agent(run)
        agent.env_kwargs = {**agent.env_kwargs, "robots": [name]}
        result = evaluate(agent, seed=EVAL_SEED, suite=command_suite(), episode_steps=SUITE_STEPS)
        records.append({
            "robot": key, "seed": seed, "timesteps": int(manifest["num_timesteps"]),
            **{k: result[k] for k in (LIN, YAW, "fall_rate", "mean_return")},
        })  # fmt: skip
    path = out / "many_quadrupeds" / f"s{seed}.jsonl"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    return records


def table(out: Path) -> str:
    shared: dict[str, list[dict[str, Any]]] = {key: [] for key in ROBOTS}
    for path in sorted((out / "many_quadrupeds").glob("s*.jsonl")):
        for line in path.read_text().splitlines():
            record = json.loads(line)
            shared[record["robot"]].append(record)
    steps = [r["timesteps"] for rs in shared.values() for r in rs if r.get("timesteps")]
    total = max(steps) if steps else 1_000_000
    lines = [
        f"| robot | one policy for three, {total:,} steps ({total // len(ROBOTS):,} per robot): "
        "planar (m/s), yaw (rad/s), fallen | "
        + " | ".join(f"trained alone, {step:,}" for step in ALONE)
        + " |",
        "| --- | --- |" + " --- |" * len(ALONE),
    ]
    for key, name in ROBOTS.items():
        alone = runs(out, {"cmd_steer": ""}, key)["cmd_steer"]
        cells = [_cells(shared[key])] + [_cells(at(alone, step)) for step in ALONE]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _cells(records: list[dict[str, Any]]) -> str:
    if not records:
        return "(not run)"
    fallen = _cell(records, "fall_rate", 100, ".1f")
    return f"{_cell(records, LIN)}, {_cell(records, YAW)}, {fallen} % (n={len(records)})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="training seeds")
    parser.add_argument("--total", type=int, default=1_000_000, help="env steps per run")
    parser.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    parser.add_argument("--report", action="store_true", help="only write the tables")
    args = parser.parse_args(argv)
    if not args.report:
        for seed in args.seeds:
            evaluate_run(train(args.out, seed, args.total), seed, args.out)
    body = table(args.out)
    if writes_docs(args.out):
        replace_block(ROOT / "docs" / "quadrupeds.md", START, END, body)
    print(body)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
