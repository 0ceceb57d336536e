"""CPG versus raw actions under PPO: learning curves, measured fresh at fixed checkpoints.

    python benchmarks/learning.py [--robots swimmer swimmer5 halfcheetah ant] [--seeds 0 1 2]
        [--checkpoints 50000 100000 200000] [--variants cpg raw] [--jobs 2]
        [--out benchmarks/results]
    python benchmarks/learning.py --report

For every robot, variant (configs/<robot>_cpg.yaml, configs/<robot>_raw.yaml) and seed, PPO
trains up to each checkpoint in turn (continuing the same run with train.py's resume), and the
model at each checkpoint is evaluated fresh: deterministic, 10 episodes, seeds 10000+. The
open-loop CPG baseline is evaluated once per robot. Results go to one JSON-lines file per job
as they come, so an interrupted benchmark resumes where it stopped. ``--report`` turns them into
the table and plots of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

ROBOTS = ("swimmer", "swimmer5", "halfcheetah", "ant")
ENV_IDS = {
    "swimmer": "cpg_env/Swimmer-v0",
    "swimmer5": "cpg_env/Swimmer5-v0",
    "halfcheetah": "cpg_env/HalfCheetah-v0",
    "ant": "cpg_env/Ant-v0",
}
EVAL_SEED = 10_000
# Periodic evaluation inside training is replaced by the fresh evaluations here.
TRAIN_OVERRIDES = ["eval.freq=100000000", "eval.episodes=1", "checkpoint_freq=100000000"]
MARK_START, MARK_END = "<!-- learning:start -->", "<!-- learning:end -->"


def results_path(out: Path, robot: str, variant: str, seed: int | None = None) -> Path:
    name = f"{robot}_{variant}" + ("" if seed is None else f"_s{seed}")
    return out / f"{name}.jsonl"


def read_results(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def append(path: Path, record: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps(record) + "\n")


def run_job(robot: str, variant: str, seed: int, checkpoints: list[int], out: Path,
            episodes: int) -> None:  # fmt: skip
    """Train one (robot, variant, seed) through all checkpoints, evaluating at each."""
    from agents.build import load_agent
    from agents.config import load_config
    from agents.evaluate import evaluate
    from agents.training import train

    path = results_path(out, robot, variant, seed)
    done = {r["checkpoint"] for r in read_results(path)}
    run_dir = out / "runs" / f"{robot}_{variant}__s{seed}"
    wall = max([r["train_wall_s"] for r in read_results(path)], default=0.0)
    for checkpoint in checkpoints:
        if checkpoint in done:
            continue
        if (run_dir / "model.zip").is_file():
            summary = train(None, run_dir, resume=True, total_timesteps=checkpoint,
                            progress_bar=False)  # fmt: skip
        else:
            config = load_config(
                ROOT / "configs" / f"{robot}_{variant}.yaml",
                [f"seed={seed}", f"total_timesteps={checkpoint}", *TRAIN_OVERRIDES],
            )
            summary = train(config, run_dir, progress_bar=False)
        wall += summary["wall_time_s"]
        result = evaluate(load_agent(run_dir), episodes=episodes, seed=EVAL_SEED)
        append(path, {
            "robot": robot, "variant": variant, "seed": seed, "checkpoint": checkpoint,
            "timesteps": summary["timesteps"], "train_wall_s": wall,
            **{k: result[k] for k in ("mean_return", "std_return", "mean_length",
                                      "mean_forward_speed", "mean_command_change")},
        })  # fmt: skip
        print(f"{robot} {variant} s{seed} {checkpoint}: {result['mean_return']:.1f}", flush=True)
    write_final(run_dir, out, episodes)


def write_final(run_dir: Path, out: Path, episodes: int) -> None:
    """Evaluate a run's final model once more, keeping every number (smoothness included)."""
    from agents.build import load_agent
    from agents.evaluate import evaluate

    path = out / "final" / f"{run_dir.name}.json"
    if path.is_file() or not (run_dir / "model.zip").is_file():
        return
    result = evaluate(load_agent(run_dir), episodes=episodes, seed=EVAL_SEED)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1))


def run_open_loop(robot: str, out: Path, episodes: int) -> None:
    from agents.evaluate import evaluate
    from agents.open_loop import open_loop_agent

    path = results_path(out, robot, "open_loop")
    if read_results(path):
        return
    result = evaluate(open_loop_agent(ENV_IDS[robot]), episodes=episodes, seed=EVAL_SEED)
    append(path, {
        "robot": robot, "variant": "open_loop", "seed": None, "checkpoint": 0, "timesteps": 0,
        "train_wall_s": 0.0,
        **{k: result[k] for k in ("mean_return", "std_return", "mean_length",
                                  "mean_forward_speed", "mean_command_change")},
    })  # fmt: skip


def run_all(args: argparse.Namespace) -> None:
    for robot in args.robots:
        run_open_loop(robot, args.out, args.episodes)
    # Seed by seed, so that an interrupted benchmark has every robot at the first seeds.
    jobs = [(r, v, s) for s in args.seeds for r in args.robots for v in args.variants]
    running: list[subprocess.Popen] = []
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    for robot, variant, seed in jobs:
        while len(running) >= args.jobs:
            running = [p for p in running if p.poll() is None]
            time.sleep(1.0)
        cmd = [
            sys.executable, __file__, "--job", robot, variant, str(seed), "--out", str(args.out),
            "--episodes", str(args.episodes), "--checkpoints", *map(str, args.checkpoints),
        ]  # fmt: skip
        running.append(subprocess.Popen(cmd, env=env))
    for p in running:
        p.wait()


# ---------------------------------------------------------------------------- report
def _aggregate(records: list[dict]) -> dict[int, dict]:
    import numpy as np

    by_step: dict[int, list[dict]] = {}
    for r in records:
        by_step.setdefault(r["checkpoint"], []).append(r)
    out = {}
    for step, rows in sorted(by_step.items()):
        returns = np.array([r["mean_return"] for r in rows])
        out[step] = {
            "mean": float(returns.mean()),
            "std": float(returns.std()),
            "n": len(rows),
            "wall": float(np.mean([r["train_wall_s"] for r in rows])),
            "change": float(np.mean([r["mean_command_change"] for r in rows])),
        }
    return out


def _final_smoothness(out: Path, robot: str, variant: str) -> tuple[float, float, int] | None:
    import numpy as np

    finals = [json.loads(p.read_text()) for p in out.glob(f"final/{robot}_{variant}__s*.json")]
    if not finals:
        return None
    change = float(np.mean([f["mean_command_change"] for f in finals]))
    jerk = float(np.mean([f["mean_command_jerk"] for f in finals]))
    return change, jerk, len(finals)


def report(out: Path) -> str:
    """Markdown for docs/benchmarks.md, and one learning-curve PNG per robot in docs/."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    lines = []
    for robot in ROBOTS:
        records = [r for f in sorted(out.glob(f"{robot}_*.jsonl")) for r in read_results(f)
                   if r["robot"] == robot]  # fmt: skip
        if not records:
            continue
        curves = {v: _aggregate([r for r in records if r["variant"] == v]) for v in ("cpg", "raw")}
        open_loop = [r["mean_return"] for r in records if r["variant"] == "open_loop"]
        steps = sorted(set(curves["cpg"]) | set(curves["raw"]))
        lines += [f"### {ENV_IDS[robot]} against `{ENV_IDS[robot].replace('-v0', 'Raw-v0')}`", ""]
        lines += ["| steps | CPG return | raw return | CPG wall (s) | raw wall (s) |",
                  "| ---: | ---: | ---: | ---: | ---: |"]  # fmt: skip
        for step in steps:
            cells = []
            for v in ("cpg", "raw"):
                c = curves[v].get(step)
                cells.append("" if c is None else f"{c['mean']:.1f} ± {c['std']:.1f} (n={c['n']})")
            walls = [f"{curves[v][step]['wall']:.0f}" if step in curves[v] else ""
                     for v in ("cpg", "raw")]  # fmt: skip
            lines.append(f"| {step:,} | {cells[0]} | {cells[1]} | {walls[0]} | {walls[1]} |")
        if open_loop:
            lines += ["", f"Open-loop CPG baseline (no learning): {open_loop[0]:.1f}."]
        if curves["raw"] and curves["cpg"]:
            raw_final_step = max(curves["raw"])
            raw_final = curves["raw"][raw_final_step]["mean"]
            reach = [s for s in sorted(curves["cpg"]) if curves["cpg"][s]["mean"] >= raw_final]
            reached = f"{reach[0]:,} steps" if reach else "not within the budget"
            lines += [
                "",
                f"Steps for CPG-PPO to reach raw PPO's final return ({raw_final:.1f} at "
                f"{raw_final_step:,}): {reached}.",
            ]
            smooth = {v: _final_smoothness(out, robot, v) for v in ("cpg", "raw")}
            if smooth["cpg"] and smooth["raw"]:
                (c1, c2, nc), (r1, r2, nr) = smooth["cpg"], smooth["raw"]
                lines += [
                    "",
                    f"Applied joint commands of the final policies, per physics step (mean over "
                    f"{nc} CPG and {nr} raw runs): |change| CPG {c1:.4f}, raw {r1:.4f} "
                    f"({r1 / c1:.1f}x less with the CPG); |second difference| CPG {c2:.5f}, "
                    f"raw {r2:.5f} ({r2 / c2:.1f}x less).",
                ]
        lines += ["", f"![{robot} learning curves](learning_{robot}.png)", ""]

        fig, ax = plt.subplots(figsize=(6, 3.5), dpi=80)
        for v, color in (("cpg", "C3"), ("raw", "0.4")):
            c = curves[v]
            if not c:
                continue
            x = np.array(sorted(c))
            m = np.array([c[s]["mean"] for s in x])
            s = np.array([c[s]["std"] for s in x])
            ax.plot(x, m, "o-", color=color, label=f"{v} PPO")
            ax.fill_between(x, m - s, m + s, color=color, alpha=0.2)
        if open_loop:
            ax.axhline(open_loop[0], color="C0", ls="--", lw=1, label="open-loop CPG")
        ax.set(xlabel="environment steps", ylabel="return (10 episodes)", title=ENV_IDS[robot])
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(ROOT / "docs" / f"learning_{robot}.png")
        plt.close(fig)
    return "\n".join(lines)


def write_report(out: Path) -> None:
    doc = ROOT / "docs" / "benchmarks.md"
    text = doc.read_text()
    block = f"{MARK_START}\n{report(out)}\n{MARK_END}"
    if MARK_START in text:
        head, _, rest = text.partition(MARK_START)
        _, _, tail = rest.partition(MARK_END)
        text = head + block + tail
    else:
        text += "\n" + block + "\n"
    doc.write_text(text)
    print(f"wrote {doc}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robots", nargs="+", choices=ROBOTS, default=list(ROBOTS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--checkpoints", nargs="+", type=int, default=[50_000, 100_000, 200_000])
    parser.add_argument("--variants", nargs="+", choices=("cpg", "raw"), default=["cpg", "raw"])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2, help="training runs at a time")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    parser.add_argument("--report", action="store_true", help="only write docs from results")
    parser.add_argument(
        "--final", action="store_true", help="evaluate every run's final model, then report"
    )
    parser.add_argument(
        "--job", nargs=3, metavar=("ROBOT", "VARIANT", "SEED"), help=argparse.SUPPRESS
    )
    args = parser.parse_args()
    if args.final:
        for run_dir in sorted((args.out / "runs").iterdir()):
            write_final(run_dir, args.out, args.episodes)
        write_report(args.out)
    elif args.report:
        write_report(args.out)
    elif args.job:
        robot, variant, seed = args.job
        run_job(robot, variant, int(seed), sorted(args.checkpoints), args.out, args.episodes)
    else:
        run_all(args)
        write_report(args.out)


if __name__ == "__main__":
    main()
