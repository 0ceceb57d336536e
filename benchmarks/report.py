"""The learning benchmark's report: IQM with stratified bootstrap CIs and the probability of
improvement (rliable), learning curves, smoothness and energy, every target met or missed.

    python -m benchmarks.learning --report

Statistics as Agarwal et al. 2021 ("Deep Reinforcement Learning at the Edge of the Statistical
Precipice", NeurIPS) recommend, computed with their ``rliable`` library: per robot and
checkpoint, the interquartile mean (IQM) over seeds of each run's 10-episode mean return, its
95 % stratified bootstrap confidence interval, and the probability that a CPG run beats a raw
run, P(CPG > raw), with its 95 % interval. A difference counts as significant when that
interval excludes 0.5. Across robots the same statistics run on scores normalised by the raw
arm's IQM at its last checkpoint.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.stats import REPS, improvement_ci, interval_estimates, iqm_ci, verdict
from benchmarks.stats import iqm as iqm_point
from benchmarks.studies import (
    ARMS,
    CHECKPOINTS,
    RESULTS,
    ROBOT_KEYS,
    is_current_final,
    read_results,
    read_variants,
    variant_sha,
    writes_docs,
)

ROOT = Path(__file__).resolve().parents[1]
MARK_START, MARK_END = "<!-- learning:start -->", "<!-- learning:end -->"
SUMMARY_START, SUMMARY_END = "<!-- summary:start -->", "<!-- summary:end -->"
# Published raw PPO returns at 1M steps the raw arms must reach (mean over seeds): RL
# Baselines3 Zoo's PPO on Swimmer-v3, HalfCheetah-v3 and Ant-v3 (rounded down, as the evidence
# standard of docs/benchmarks.md states), and on Hopper-v3 (2410) and Walker2d-v3 (3479).
# Swimmer5 has none; the Swimmer's number applies.
PUBLISHED_RAW_1M = {
    "swimmer": 280.0, "swimmer5": 280.0, "halfcheetah": 5000.0, "ant": 1300.0,
    "hopper": 2400.0, "walker2d": 3400.0,
}  # fmt: skip
# The budget of the published returns: the aggregate over robots takes those with runs to it.
FULL_BUDGET = 1_000_000


def load_scores(
    out: Path, robot: str, variant: str, key: str = "mean_return"
) -> dict[int, dict[int, float]]:
    """``{checkpoint: {seed: value of key}}`` (the mean return by default) of the variant's
    current config; records without ``key`` are left out."""
    sha = variant_sha(robot, variant)
    scores: dict[int, dict[int, float]] = {}
    for path in sorted(out.glob(f"{robot}_{variant}_s*.jsonl")):
        for r in read_results(path):
            if r.get("config_sha") == sha and key in r:
                scores.setdefault(r["checkpoint"], {})[r["seed"]] = r[key]
    return scores


# Of a velocity-command task: lower is better for each, (record key, header, format).
TRACKING = (
    ("mean_tracking_error_lin_vel", "planar velocity error (m/s)", "{:.3f}"),
    ("mean_tracking_error_ang_vel", "yaw rate error (rad/s)", "{:.3f}"),
    ("fall_rate", "episodes fallen", "{:.0%}"),
)


def tracking_lines(out: Path, robot: str, targets: list[str]) -> list[str]:
    """Tracking errors and falls per checkpoint (IQM over seeds, and the targets), for a robot
    whose records have them (the Go1); nothing for the others."""
    data = {(key, arm): load_scores(out, robot, arm, key) for key, *_ in TRACKING for arm in ARMS}
    steps = sorted(set().union(*(set(v) for v in data.values())))
    if not steps or not any(data[(TRACKING[0][0], arm)] for arm in ARMS):
        return []  # falls alone (the Hopper's) are no velocity tracking
    header = " | ".join(f"{arm} {label}" for _, label, _ in TRACKING for arm in ARMS)
    lines = [
        "",
        "Velocity tracking (the evaluation episodes' commands are drawn from the task's ranges, "
        "the same seeds for both arms), IQM over seeds; lower is better:",
        "",
        f"| steps | {header} |",
        "| ---: |" + " ---: |" * (2 * len(TRACKING)),
    ]
    iqm: dict[tuple[str, str, int], float] = {}
    for step in steps:
        cells = []
        for key, _, fmt in TRACKING:
            for arm in ARMS:
                values = data[(key, arm)].get(step, {})
                if values:
                    iqm[(key, arm, step)] = float(iqm_ci(np.array(list(values.values())))[0])
                    cells.append(f"{fmt.format(iqm[(key, arm, step)])} (n={len(values)})")
                else:
                    cells.append("")
        lines.append(f"| {step:,} | " + " | ".join(cells) + " |")
    key = "mean_tracking_error_lin_vel"
    both = [s for s in steps if (key, "cpg", s) in iqm and (key, "raw", s) in iqm]
    early = [s for s in both if s <= 200_000]
    behind = [s for s in early if iqm[(key, "cpg", s)] >= iqm[(key, "raw", s)]]
    spec = ROBOT_KEYS[robot]

    def pair(s: int, k: str = key, fmt: str = "{:.3f}") -> str:
        return f"{s:,}: {fmt.format(iqm[(k, 'cpg', s)])} vs {fmt.format(iqm[(k, 'raw', s)])}"

    targets.append(
        f"- {spec.env_id} tracks better than the raw arm (lower planar velocity error) at 50k to "
        "200k: "
        + ("**not yet measured**" if not early else "**missed**" if behind else "**met**")
        + (f" ({'; '.join(pair(s) for s in early)})." if early else ".")
    )
    if 1_000_000 in both:
        ok = iqm[(key, "cpg", 1_000_000)] <= iqm[(key, "raw", 1_000_000)]
        verdict_1m = f"**{'met' if ok else 'missed'}** ({pair(1_000_000)})"
    else:
        verdict_1m = f"**not yet measured** (runs reach {max(both, default=0):,} steps)"
    targets.append(f"- {spec.env_id} tracks at least as well at 1M: {verdict_1m}.")
    last = max(
        (s for s in steps if ("fall_rate", "cpg", s) in iqm and ("fall_rate", "raw", s) in iqm),
        default=None,
    )
    if last is not None:
        ok = iqm[("fall_rate", "cpg", last)] <= iqm[("fall_rate", "raw", last)]
        targets.append(
            f"- {spec.env_id} falls less often at its last checkpoint: "
            f"**{'met' if ok else 'missed'}** ({pair(last, 'fall_rate', '{:.0%}')})."
        )
    return lines


def final_metrics(out: Path, robot: str, variant: str) -> list[dict[str, Any]]:
    sha = variant_sha(robot, variant)
    finals = []
    for path in sorted(out.glob(f"final/{robot}_{variant}__s*.json")):
        data = json.loads(path.read_text())
        if is_current_final(data, sha):
            finals.append(data)
    return finals


def _cell(values: dict[int, float]) -> str:
    if not values:
        return ""
    iqm, lo, hi = iqm_ci(np.array(list(values.values())))
    return f"{iqm:.1f} [{lo:.1f}, {hi:.1f}] (n={len(values)})"


def robot_section(
    out: Path, robot: str, targets: list[str], figures: Path
) -> tuple[list[str], dict[str, Any]]:
    """The table, plot and target lines of one robot; also its numbers for the summary."""
    spec = ROBOT_KEYS[robot]
    curves = {arm: load_scores(out, robot, arm) for arm in ARMS}
    steps = sorted(set(curves["cpg"]) | set(curves["raw"]))
    lines = [f"### {spec.env_id} against `{spec.raw_env_id}`", ""]
    if not steps:  # a robot whose study has not run: said so, no empty table
        return [*lines, "No benchmark runs yet.", ""], {"iqm": {}, "wins": [], "losses": []}
    lines += [
        "| steps | CPG IQM [95% CI] | raw IQM [95% CI] | P(CPG > raw) [95% CI] | verdict |",
        "| ---: | ---: | ---: | ---: | --- |",
    ]
    summary: dict[str, Any] = {"iqm": {}, "wins": [], "losses": []}
    for step in steps:
        cpg, raw = curves["cpg"].get(step, {}), curves["raw"].get(step, {})
        cells = [_cell(cpg), _cell(raw)]
        if len(cpg) >= 2 and len(raw) >= 2:
            p, lo, hi = improvement_ci(np.array(list(cpg.values())), np.array(list(raw.values())))
            cells += [f"{p:.2f} [{lo:.2f}, {hi:.2f}]", verdict(lo, hi)]
            cpg_iqm, raw_iqm = (
                iqm_ci(np.array(list(cpg.values())))[0],
                iqm_ci(np.array(list(raw.values())))[0],
            )
            summary["iqm"][step] = (cpg_iqm, raw_iqm)
            (summary["wins"] if cpg_iqm >= raw_iqm else summary["losses"]).append(step)
        else:
            cells += ["", "too few seeds"]
        lines.append(f"| {step:,} | " + " | ".join(cells) + " |")
    open_loop = [r["mean_return"] for r in read_results(out / f"{robot}_open_loop.jsonl")]
    if open_loop:
        lines += ["", f"Open-loop CPG baseline (no learning): {open_loop[-1]:.1f}."]
    lines += tracking_lines(out, robot, targets)
    lines += _smoothness_lines(out, robot, summary)
    if any(curves.values()):  # a robot without results gets no figure
        lines += ["", f"![{robot} learning curves](learning_{robot}.png)", ""]
        _plot(robot, curves, open_loop[-1] if open_loop else None, figures)

    raw_last = max(curves["raw"], default=None)
    if robot not in PUBLISHED_RAW_1M:
        targets.append(
            f"- {spec.raw_env_id}: no published raw PPO return at 1M steps to compare with (its "
            "task and reward are this package's), so the raw arm's strength rests on its tuning."
        )
    elif raw_last == 1_000_000:
        raw_mean = float(np.mean(list(curves["raw"][raw_last].values())))
        ok = raw_mean >= PUBLISHED_RAW_1M[robot]
        targets.append(
            f"- {spec.raw_env_id} at 1M >= {PUBLISHED_RAW_1M[robot]:.0f} (published raw PPO): "
            f"**{'met' if ok else 'missed'}**, mean {raw_mean:.1f} over "
            f"{len(curves['raw'][raw_last])} seed(s)."
        )
    else:
        targets.append(
            f"- {spec.raw_env_id} at 1M >= {PUBLISHED_RAW_1M[robot]:.0f} (published raw PPO): "
            f"**not yet measured** (raw runs reach {raw_last or 0:,} steps)."
        )
    compared = sorted(summary["iqm"])
    losses = ", ".join(
        f"{s:,} ({summary['iqm'][s][0]:.0f} vs {summary['iqm'][s][1]:.0f})"
        for s in summary["losses"]
    )
    targets.append(
        f"- {spec.env_id}, CPG IQM >= raw IQM at every checkpoint: "
        + (
            "**met** at " + ", ".join(f"{s:,}" for s in compared)
            if compared and not summary["losses"]
            else f"**missed** at {losses}"
            if summary["losses"]
            else "**not yet measured**"
        )
        + (f" (checkpoints measured: {len(compared)} of 5)" if len(compared) < 5 else "")
        + "."
    )
    targets += summary.pop("targets", [])
    return lines, summary


def _budgets(finals: list[dict[str, Any]]) -> str:
    """How many runs ended at which checkpoint, e.g. ``3 at 1M and 2 at 200k``."""
    counts: dict[int, int] = {}
    for f in finals:  # a run trains a little past its checkpoint (whole rollouts)
        step = min(CHECKPOINTS, key=lambda c: abs(c - f["timesteps"]))
        counts[step] = counts.get(step, 0) + 1
    return " and ".join(f"{n} at {_steps(s)}" for s, n in sorted(counts.items(), reverse=True))


def _steps(step: int) -> str:
    return f"{step // 1_000_000}M" if step % 1_000_000 == 0 else f"{step // 1000}k"


def _smoothness_lines(out: Path, robot: str, summary: dict[str, Any]) -> list[str]:
    finals = {arm: final_metrics(out, robot, arm) for arm in ARMS}
    if not (finals["cpg"] and finals["raw"]):
        summary["targets"] = [
            f"- {ROBOT_KEYS[robot].env_id}, Sm 5x lower and lower cost of transport: "
            "**not yet measured** (no final evaluations with these metrics)."
        ]
        return []
    for arm in ARMS:  # Sm's part up to 10 Hz: the gait's frequencies and first harmonics
        for f in finals[arm]:
            f["sm_to_10hz"] = f["mean_smoothness_sm"] - f["mean_smoothness_sm_above_10hz"]
    keys = (
        ("mean_return", "return", "{:.1f}"),
        ("mean_smoothness_sm", "smoothness Sm", "{:.3g}"),
        ("sm_to_10hz", "Sm to 10 Hz", "{:.3g}"),
        ("mean_smoothness_sm_above_10hz", "Sm above 10 Hz", "{:.3g}"),
        ("mean_command_jerk", "command jerk", "{:.3g}"),
        ("mean_max_command_jump", "largest jump", "{:.3f}"),
        ("mean_saturated_fraction", "forces at limit", "{:.0%}"),
        ("mean_cost_of_transport", "cost of transport", "{:.3f}"),
        ("flipped_fraction", "episodes flipped", "{:.0%}"),
    )
    compared = ("mean_smoothness_sm", "sm_to_10hz", "mean_smoothness_sm_above_10hz",
                "mean_command_jerk", "mean_max_command_jump", "mean_cost_of_transport")  # fmt: skip
    mean = {arm: {k: float(np.mean([f[k] for f in finals[arm]])) for k, *_ in keys} for arm in ARMS}
    lines = [
        "",
        f"Final policies (the last model of each run, CPG {_budgets(finals['cpg'])}, raw "
        f"{_budgets(finals['raw'])}; means over runs of 10 episodes each; commands are the "
        "applied actuator forces at physics rate):",
        "",
        "| | " + " | ".join(label for _, label, _ in keys) + " |",
        "| --- |" + " ---: |" * len(keys),
    ]
    for arm in ARMS:
        lines.append(
            f"| {arm} | " + " | ".join(fmt.format(mean[arm][k]) for k, _, fmt in keys) + " |"
        )
    ratio = {
        k: mean["raw"][k] / mean["cpg"][k]
        for k in compared
        if mean["cpg"][k] > 0 and np.isfinite(mean["raw"][k]) and np.isfinite(mean["cpg"][k])
    }  # a cost of transport of inf (an episode that did not move forward) has no ratio
    cells = [f"{ratio[k]:.1f}x" if k in ratio else "" for k, *_ in keys[1:]]
    lines.append("| raw / CPG | | " + " | ".join(cells) + " |")
    sm_ok = ratio.get("mean_smoothness_sm", 0) >= 5
    cot_ok = mean["cpg"]["mean_cost_of_transport"] < mean["raw"]["mean_cost_of_transport"]
    ret_ok = mean["cpg"]["mean_return"] >= mean["raw"]["mean_return"]
    summary["sm_ratio"] = ratio.get("mean_smoothness_sm")
    summary["cot"] = (mean["cpg"]["mean_cost_of_transport"], mean["raw"]["mean_cost_of_transport"])
    summary["targets"] = [
        f"- {ROBOT_KEYS[robot].env_id}, Sm at least 5x lower: **{'met' if sm_ok else 'missed'}** "
        f"({ratio.get('mean_smoothness_sm', float('nan')):.1f}x); lower cost of transport: "
        f"**{'met' if cot_ok else 'missed'}** "
        f"({summary['cot'][0]:.3f} vs {summary['cot'][1]:.3f}); "
        f"at equal or higher return: **{'met' if ret_ok else 'missed'}** "
        f"({mean['cpg']['mean_return']:.1f} vs {mean['raw']['mean_return']:.1f})."
    ]
    return lines


def _plot(
    robot: str,
    curves: dict[str, dict[int, dict[int, float]]],
    open_loop: float | None,
    figures: Path,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=80)
    for arm, color in (("cpg", "C3"), ("raw", "0.4")):
        points = [(s, iqm_ci(np.array(list(v.values())))) for s, v in sorted(curves[arm].items())]
        if not points:
            continue
        x = np.array([s for s, _ in points])
        iqm, lo, hi = (np.array([p[i] for _, p in points]) for i in range(3))
        ax.plot(x, iqm, "o-", color=color, label=f"{arm} PPO (IQM)")
        ax.fill_between(x, lo, hi, color=color, alpha=0.2, lw=0)
        for step, seeds in sorted(curves[arm].items()):
            if len(seeds) < 3:  # an IQM of one or two runs: say so beside the point
                value = iqm[list(x).index(step)]
                ax.annotate(f"n={len(seeds)}", (step, value), textcoords="offset points",
                            xytext=(-6, -12), ha="right", fontsize=7, color=color)  # fmt: skip
    if open_loop is not None:
        ax.axhline(open_loop, color="C0", ls="--", lw=1, label="open-loop CPG")
    ax.set(xlabel="environment steps", ylabel="return (10 episodes)")
    ax.set_title(f"{ROBOT_KEYS[robot].env_id}: IQM over seeds, 95% bootstrap CI", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(figures / f"learning_{robot}.png")
    plt.close(fig)


def aggregate_section(out: Path) -> list[str]:
    """The benchmark robots of :data:`PUBLISHED_RAW_1M` at once, scores normalised by the raw
    arm's IQM at its last checkpoint (a robot of its own task, the Go1, is reported apart)."""
    per_robot, short = {}, []
    for robot in (r for r in ROBOT_KEYS if r in PUBLISHED_RAW_1M):
        curves = {arm: load_scores(out, robot, arm) for arm in ARMS}
        if not curves["raw"] or max(curves["raw"]) < FULL_BUDGET:
            short.append(robot)  # no runs to 1M yet: the steps common to all would stop short
            continue
        last = max(curves["raw"])
        norm = iqm_ci(np.array(list(curves["raw"][last].values())))[0]
        per_robot[robot] = (curves, norm, last)
    if len(per_robot) < 2:
        return []
    steps = sorted(
        set.intersection(*(set(c["cpg"]) & set(c["raw"]) for c, _, _ in per_robot.values()))
    )
    lines = [
        "### All robots",
        "",
        f"The {len(per_robot)} benchmark robots with runs to {FULL_BUDGET:,} steps (the Go1's "
        "task has no published reference"
        + (f"; {', '.join(short)} left out until they have them" if short else "")
        + "); scores divided by each robot's raw IQM at its last checkpoint ("
        + ", ".join(f"{r} {n:.1f} at {last:,}" for r, (_, n, last) in per_robot.items())
        + "); seeds common to all robots.",
        "",
        "| steps | CPG IQM [95% CI] | raw IQM [95% CI] | P(CPG > raw) [95% CI] | verdict |",
        "| ---: | ---: | ---: | ---: | --- |",
    ]
    for step in steps:
        seeds = sorted(set.intersection(*(
            set(c["cpg"][step]) & set(c["raw"][step]) for c, _, _ in per_robot.values()
        )))  # fmt: skip
        if len(seeds) < 2:
            continue
        arrays = {
            arm: np.array([[c[arm][step][s] / n for c, n, _ in per_robot.values()] for s in seeds])
            for arm in ARMS
        }
        point, interval = interval_estimates(arrays, iqm_point, REPS)
        p, lo, hi = improvement_ci(arrays["cpg"], arrays["raw"])
        cells = [
            f"{point[a][0]:.2f} [{interval[a][0, 0]:.2f}, {interval[a][1, 0]:.2f}]" for a in ARMS
        ]
        lines.append(
            f"| {step:,} | {cells[0]} | {cells[1]} | {p:.2f} [{lo:.2f}, {hi:.2f}] | "
            f"{verdict(lo, hi)} (n={len(seeds)}) |"
        )
    return lines + [""]


def ablation_section(out: Path) -> list[str]:
    """Variants of benchmarks/variants.yaml run on the benchmark seeds, beside both arms."""
    lines: list[str] = []
    for robot, variants in read_variants().items():
        rows = []
        for variant in variants:
            if variants[variant].get("suite"):
                continue  # scored on the command suite's 10 s episodes: docs/go1.md has them
            scores = load_scores(out, robot, variant) if variant not in ARMS else {}
            for step, by_seed in sorted(scores.items()):
                rows.append(f"| {variant} | {step:,} | {_cell(by_seed)} |")
        if not rows:
            continue
        base = load_scores(out, robot, "cpg")
        for step, by_seed in sorted(base.items()):
            if any(f"| {step:,} |" in r for r in rows):
                rows.append(f"| cpg (the config) | {step:,} | {_cell(by_seed)} |")
        lines += [
            f"### Variants on the benchmark seeds: {ROBOT_KEYS[robot].env_id}",
            "",
            "Each variant changes its arm's config as `benchmarks/variants.yaml` says "
            "(`cpg_*` the CPG arm's, `raw_*` the raw arm's).",
            "",
            "| variant | steps | IQM [95% CI] |",
            "| --- | ---: | ---: |",
            *rows,
            "",
        ]
    return lines


def tuning_section(out: Path) -> list[str]:
    """How many trials each arm got, and the best, from results/tuning.jsonl."""
    # The command-following arms are scored on the command suite, not by return: their trials
    # are docs/go1.md's.
    trials = [r for r in read_results(out / "tuning.jsonl")
              if "mean_tracking_error_lin_vel" not in r]  # fmt: skip
    if not trials:
        return []
    lines = [
        "### Tuning trials",
        "",
        "Every trial, both arms, is a line of "
        "[benchmarks/results/tuning.jsonl](../benchmarks/results/tuning.jsonl) (robot, arm, "
        "variant, changed keys, budget, seed, return, how it was evaluated). The Go1's "
        "command-following arms are scored on the command suite instead: their trials are in "
        "[go1.md](go1.md#tuning-the-prior-arms).",
        "",
        "| robot | arm | trials | best trial | its return | budget |",
        "| --- | --- | ---: | --- | ---: | ---: |",
    ]
    for robot in ROBOT_KEYS:
        for arm in ARMS:
            # A trial is a variant on a seed, scored at its largest budget (a trial evaluated
            # on the way there has a line per checkpoint).
            last: dict[tuple[str, int], dict[str, Any]] = {}
            for r in trials:
                key = (r["variant"], r["seed"])
                if (
                    r["robot"] == robot
                    and r["arm"] == arm
                    and (key not in last or r["budget"] > last[key]["budget"])
                ):
                    last[key] = r
            rows = list(last.values())
            if not rows:
                lines.append(f"| {robot} | {arm} | 0 | | | |")
                continue
            best = max(rows, key=lambda r: r["mean_return"])
            lines.append(
                f"| {robot} | {arm} | {len(rows)} | {best['variant']} | "
                f"{best['mean_return']:.1f} | {best['budget']:,} |"
            )
    return lines + [""]


def report(out: Path, figures: Path) -> tuple[str, str]:
    """Markdown for docs/benchmarks.md and for the README's summary table; the learning curves
    go to ``figures``."""
    lines: list[str] = []
    targets: list[str] = []
    rows = []
    for robot in ROBOT_KEYS:
        section, summary = robot_section(out, robot, targets, figures)
        lines += section
        rows.append((robot, summary))
    lines += aggregate_section(out)
    lines += ablation_section(out)
    lines += tuning_section(out)
    lines += ["### Targets", "", *targets, ""]
    summary_lines = [
        "| robot | CPG IQM at 50k | raw IQM at 50k | CPG IQM at 200k | raw IQM at 200k | "
        "CPG / raw at 1M | Sm, raw / CPG |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for robot, s in rows:
        if not s["iqm"]:
            continue  # no runs yet: docs/benchmarks.md says so under its heading

        def at(step: int, i: int, s: dict[str, Any] = s) -> str:
            return f"{s['iqm'][step][i]:.0f}" if step in s["iqm"] else "(not run)"

        one_m = f"{at(1_000_000, 0)} / {at(1_000_000, 1)}" if 1_000_000 in s["iqm"] else "(not run)"
        sm = f"{s['sm_ratio']:.1f}x" if s.get("sm_ratio") else "(not measured)"
        summary_lines.append(
            f"| {ROBOT_KEYS[robot].name} | {at(50_000, 0)} | {at(50_000, 1)} | {at(200_000, 0)} | "
            f"{at(200_000, 1)} | {one_m} | {sm} |"
        )
    return "\n".join(lines), "\n".join(summary_lines)


def replace_block(path: Path, start: str, end: str, body: str) -> None:
    """Put ``body`` between the marker lines ``start`` and ``end`` of a file (appended once)."""
    text = path.read_text()
    block = f"{start}\n{body}\n{end}"
    if start in text:
        head, _, rest = text.partition(start)
        _, _, tail = rest.partition(end)
        text = head + block + tail
    else:
        text += "\n" + block + "\n"
    path.write_text(text)


def write_report(out: Path) -> None:
    """The report of ``out``: into docs/benchmarks.md, docs/learning_*.png and the README's
    summary for the committed results, into ``out`` (report.md, learning_*.png) otherwise."""
    if not writes_docs(out):
        body, summary = report(out, figures=out)
        (out / "report.md").write_text(f"{summary}\n\n{body}\n")
        print(f"wrote {out}/report.md and {out}/learning_*.png (docs are written from {RESULTS})")
        return
    body, summary = report(out, figures=ROOT / "docs")
    replace_block(ROOT / "docs" / "benchmarks.md", MARK_START, MARK_END, body)
    replace_block(ROOT / "README.md", SUMMARY_START, SUMMARY_END, summary)
    print("wrote docs/benchmarks.md, docs/learning_*.png and README.md's summary table")
