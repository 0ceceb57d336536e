"""The command-following study of the Go1: four arms on MuJoCo Playground's command schedule,
each checkpoint evaluated on the command suite (agents.commands); tables, a figure and the
targets into docs/go1.md, and a table at 1M into the README (between their ``go1-commands``
markers).

    python -m benchmarks.go1_commands [--out benchmarks/results]

The arms (variants of benchmarks/variants.yaml): ``cmd_raw``, the joint-target twin around
home; ``cmd_steer``, the foot-space CPG with learned step directions; ``prior_raw``, the twin
as joint-target residuals around the command prior's trot; ``prior_cpg``, the foot-space CPG
around the prior. ``prior_raw_short`` and ``prior_cpg_short`` are the two prior arms' configs
trained after the prior's step directions were made to turn the short way; the targets are
theirs. ``prior_raw_short_epochs5`` and ``prior_cpg_short_logstd_m2``, the configs before the
third tuning round, were trained after the fix too, to 3M. ``prior_raw``, ``prior_cpg`` (and
their configs before their tuning, log_std -1, trained to 3M: ``prior_raw_logstd_m1`` and
``prior_cpg_logstd_m1``) were trained before. Errors
and falls are IQMs over seeds of each run's mean over the suite's 29 episodes, with 95 %
stratified bootstrap intervals; P(X better) is the probability of improvement on the planar
error (lower is better), rliable's, with its interval. The references: the prior open loop
(action 0 of ``prior_cpg``, and of ``prior_raw``: the same trajectory) and standing at home
(action 0 of the twin), on the same suite. Smoothness and energy of the applied forces
(agents.metrics, IQM over seeds): Sm, CAPS smoothness (lower is smoother), jerk, the mean
|second difference| of the forces per physics step (N m), and the cost of transport over the
path walked.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.report import replace_block
from benchmarks.stats import improvement_ci, iqm_ci
from benchmarks.studies import (
    RESULTS,
    config_sha,
    read_results,
    results_path,
    variant_config,
    writes_docs,
)

__all__ = ["ARMS", "first_reached", "main"]

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- go1-commands:start -->", "<!-- go1-commands:end -->"
ARMS = {
    "cmd_raw": "joint targets",
    "cmd_steer": "foot-space CPG, steering",
    "prior_raw_short": "prior + joint residuals",
    "prior_cpg_short": "prior + foot-space CPG",
}
# The prior arms whose targets the study checks (the configs after the direction fix).
PRIOR_RAW, PRIOR_CPG = "prior_raw_short", "prior_cpg_short"
# The configs before the third tuning round, after the direction fix (to 3M); trained before
# the prior's step directions turned the short way: the same two configs, and the prior arms'
# configs before their tuning (log_std -1), whose runs went on to 3M.
EARLIER = {
    "prior_raw_short_epochs5": "prior + joint residuals, 5 epochs",
    "prior_cpg_short_logstd_m2": "prior + foot-space CPG, log_std -2",
    "prior_raw": "prior + joint residuals, before the fix",
    "prior_cpg": "prior + foot-space CPG, before the fix",
    "prior_raw_logstd_m1": "prior + joint residuals, log_std -1, before the fix",
    "prior_cpg_logstd_m1": "prior + foot-space CPG, log_std -1, before the fix",
}
SHOWN = {**ARMS, **EARLIER}
# The two prior arms under CrossQ (configs/go1_prior_<arm>_crossq.yaml), at off-policy budgets.
OFF_POLICY = {
    "prior_raw_crossq": "prior + joint residuals, CrossQ",
    "prior_cpg_crossq": "prior + foot-space CPG, CrossQ",
    # the first trial: the warm-up taken by the policy (gSDE, small initial noise)
    "prior_raw_crossq_sde": "prior + joint residuals, CrossQ, policy warm-up",
    "prior_cpg_crossq_sde": "prior + foot-space CPG, CrossQ, policy warm-up",
}
OFF_POLICY_TEXT = (
    "The two prior arms under CrossQ (sb3-contrib; `configs/go1_prior_<arm>_crossq.yaml`: one "
    "env, one gradient step per env step after 5000 random ones, untuned), at the budgets "
    "off-policy learners are run at on a CPU (Gait in Eight: 2e4 steps). Scored on the same "
    "suite; wall time is the training's on one core of the 2-core machine, beside another run. "
    '"Policy warm-up": the 5000 warm-up steps taken by the policy with gSDE\'s small initial '
    "noise (`use_sde`, `use_sde_at_warmup`; about action 0, the prior's trot) instead of "
    "uniform random actions; its wall time is beside three other runs. "
    "PPO's rows above start at 100k."
)
TUNING_TEXT = (
    "Under the protocol of [benchmarks.md](benchmarks.md): the same trials for both prior "
    "arms, seed 100 (not a benchmark seed), each scored on the command suite (planar error "
    "m/s, yaw-rate error rad/s, falls). First round (`prior_*_base`: log_std -1, the config of "
    "the day; `_logstd_m2`, `_wide`) at 200k and 1M: the best at 200k, log_std -2, became both "
    "arms' config. Second round from those configs (`_lr1e3`, `_epochs10`, `_narrow`) at 200k "
    "only. Both rounds ran before the prior's step directions turned the short way and were "
    "not adopted past the first. Third round (`_r3_`), after the fix, from the configs of the "
    "day (log_std -2, 5 epochs), at 200k and 1M, scored at 1M, where the CPG arm's targets "
    "are: log_std -1 became the CPG arm's config (0.167 m/s against 0.210) and 10 epochs the "
    "twin's (0.107 against 0.131; at 200k too, 0.161 against 0.167). At 200k the CPG arm's "
    "trials were within 0.02 m/s of each other (0.233 to 0.252), where the rule of the first "
    "round would have picked 10 epochs (0.233 against 0.237)."
)
SEEDS = range(10)
TARGET = 0.25  # m/s of planar error: "follows its commands"
LONG_RUN = 3_000_000  # the best CPG arm and the best twin trained on to here
# The prior arms' pairs of configs (CPG arm, twin) trained on to LONG_RUN, newest first.
LONG_RUNS = (
    ("after the fix", (PRIOR_CPG, PRIOR_RAW)),
    ("after the fix, their configs before the third tuning round",
     ("prior_cpg_short_logstd_m2", "prior_raw_short_epochs5")),
    ("before the fix", ("prior_cpg_logstd_m1", "prior_raw_logstd_m1")),
)  # fmt: skip
LIN, YAW = "mean_tracking_error_lin_vel", "mean_tracking_error_ang_vel"
REFERENCES = {
    "prior open loop": "go1_prior_open_loop_suite.json",
    "standing at home": "go1_stand_suite.json",
}


def runs(
    out: Path, variants: Mapping[str, str] = SHOWN, robot: str = "go1"
) -> dict[str, dict[int, dict[int, dict[str, Any]]]]:
    """``{variant: {seed: {checkpoint: record}}}`` of the current configs."""
    found: dict[str, dict[int, dict[int, dict[str, Any]]]] = {}
    for variant in variants:
        sha = config_sha(variant_config(robot, variant, 0, 1))
        per_seed: dict[int, dict[int, dict[str, Any]]] = {}
        for seed in SEEDS:
            records = [r for r in read_results(results_path(out, robot, variant, seed))
                       if r.get("config_sha") == sha]  # fmt: skip
            if records:
                per_seed[seed] = {int(r["checkpoint"]): r for r in records}
        found[variant] = per_seed
    return found


def at(per_seed: dict[int, dict[int, dict[str, Any]]], step: int) -> list[dict[str, Any]]:
    return [by_step[step] for by_step in per_seed.values() if step in by_step]


def first_reached(by_step: dict[int, dict[str, Any]], target: float = TARGET) -> tuple[int, float]:
    """The first checkpoint whose planar error is at most ``target`` and its training wall
    time (s); ``(0, nan)`` if none is.

    Example:
        >>> first_reached({100: {LIN: 0.3, "train_wall_s": 5.0}, 200: {LIN: 0.2,
        ...                "train_wall_s": 9.0}})
        (200, 9.0)
    """
    for step in sorted(by_step):
        if by_step[step][LIN] <= target:
            return step, float(by_step[step]["train_wall_s"])
    return 0, float("nan")


def _cell(records: list[dict[str, Any]], key: str, scale: float = 1.0, fmt: str = ".3f") -> str:
    if not records:
        return ""
    point, lo, hi = iqm_ci(np.array([scale * r[key] for r in records]))
    return f"{point:{fmt}} [{lo:{fmt}}, {hi:{fmt}}]"


def _p_better(x: list[dict[str, Any]], y: list[dict[str, Any]]) -> tuple[float, float, float]:
    return improvement_ci(-np.array([r[LIN] for r in x]), -np.array([r[LIN] for r in y]))


def references(out: Path) -> dict[str, dict[str, Any]]:
    found = {}
    for name, file in REFERENCES.items():
        path = out / file
        if path.is_file():
            found[name] = json.loads(path.read_text())
    return found


def tables(found: dict[str, dict[int, dict[int, dict[str, Any]]]], refs: dict[str, Any]) -> str:
    steps = sorted({s for per_seed in found.values() for by in per_seed.values() for s in by})
    lines = []
    for key, what in ((LIN, "planar velocity error (m/s)"), (YAW, "yaw-rate error (rad/s)")):
        lines += [
            "| steps | " + " | ".join(f"{name}: {what}" for name in SHOWN.values()) + " |",
            "| ---: " * (len(SHOWN) + 1) + "|",
        ]
        for step in steps:
            cells = [_cell(at(found[v], step), key) for v in SHOWN]
            counts = {len(at(found[v], step)) for v in SHOWN} - {0}
            n = f" (n={'/'.join(str(len(at(found[v], step))) for v in SHOWN)})" if counts else ""
            lines.append(f"| {step:,}{n} | " + " | ".join(cells) + " |")
        for name, ref in refs.items():
            lines.append(f"| {name} | " + " | ".join([f"{ref[key]:.3f}"] * len(SHOWN)) + " |")
        lines.append("")
    lines += [
        "| steps | " + " | ".join(f"{name}: Sm, jerk, CoT" for name in SHOWN.values()) + " |",
        "| ---: " * (len(SHOWN) + 1) + "|",
    ]
    for step in steps:
        cells = []
        for v in SHOWN:
            records = at(found[v], step)
            cells.append(", ".join(
                f"{iqm_ci(np.array([r[k] for r in records]))[0]:{fmt}}"
                for k, fmt in (("mean_smoothness_sm", ".4f"), ("mean_command_jerk", ".3f"),
                               ("mean_cost_of_transport", ".2f"))
            ) if records else "")  # fmt: skip
        lines.append(f"| {step:,} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| steps | " + " | ".join(f"{name}: fallen, return" for name in SHOWN.values()) + " |",
        "| ---: " * (len(SHOWN) + 1) + "|",
    ]
    for step in steps:
        cells = []
        for v in SHOWN:
            records = at(found[v], step)
            fallen, ret = _cell(records, "fall_rate", 100, ".1f"), _cell(records, "mean_return")
            cells.append(f"{fallen} %, {ret}" if records else "")
        lines.append(f"| {step:,} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def reach_table(found: dict[str, dict[int, dict[int, dict[str, Any]]]]) -> str:
    lines = [
        f"| arm | seeds at {TARGET} m/s or better | first checkpoint per seed | training wall "
        "time per seed (s) |",
        "| --- | ---: | --- | --- |",
    ]
    for v, name in SHOWN.items():
        reached = [first_reached(by) for by in found[v].values()]
        if not reached:
            continue
        ok = [r for r in reached if r[0]]
        steps = ", ".join(f"{s:,}" if s else "not reached" for s, _ in reached)
        walls = ", ".join(f"{w:.0f}" if s else "-" for s, w in reached)
        lines.append(f"| {name} | {len(ok)} of {len(reached)} | {steps} | {walls} |")
    return "\n".join(lines)


def targets(found: dict[str, dict[int, dict[int, dict[str, Any]]]], refs: dict[str, Any]) -> str:
    """The study's targets, each met or missed with its number."""

    def verdict(ok: bool) -> str:
        return "**met**" if ok else "**missed**"

    out = []
    prior = refs.get("prior open loop")
    if prior is not None:
        stand = next(r for r in prior["suite"] if r["label"] == "stand")
        drift = next(e for e in prior["episodes"] if e.get("label") == "stand")["forward_speed"]
        out.append(
            f"- Open loop, action 0 with the prior, over the suite: planar error "
            f"{prior[LIN]:.3f} m/s (target 0.30: {verdict(prior[LIN] <= 0.30)}), yaw error "
            f"{prior[YAW]:.3f} rad/s (0.45: {verdict(prior[YAW] <= 0.45)}), falls "
            f"{100 * prior['fall_rate']:.0f} % (none: {verdict(prior['fall_rate'] == 0)}), "
            f"standing: planar error {stand['tracking_error_lin_vel']:.3f} m/s, forward drift "
            f"{abs(drift):.3f} m/s (0.05: "
            f"{verdict(stand['tracking_error_lin_vel'] <= 0.05)})."
        )
    cpg, raw = found[PRIOR_CPG], found[PRIOR_RAW]
    last = max((s for by in cpg.values() for s in by if s <= 1_000_000), default=None)
    if last is not None:
        records = at(cpg, last)
        lin, yaw = (iqm_ci(np.array([r[k] for r in records]))[0] for k in (LIN, YAW))
        falls = iqm_ci(np.array([r["fall_rate"] for r in records]))[0]
        out.append(
            f"- {PRIOR_CPG} at {last:,} (n={len(records)}): planar error {lin:.3f} m/s (target "
            f"0.20: {verdict(lin <= 0.20)}), yaw error {yaw:.3f} rad/s (0.25: "
            f"{verdict(yaw <= 0.25)}), falls {100 * falls:.1f} % (2 %: {verdict(falls <= 0.02)})."
        )
    for when, names in LONG_RUNS:
        cells = []
        for v in names:
            records = at(found.get(v, {}), LONG_RUN)
            if records:
                lin, yaw, falls = (iqm_ci(np.array([r[k] for r in records]))[0]
                                   for k in (LIN, YAW, "fall_rate"))  # fmt: skip
                cells.append(f"{v} (n={len(records)}) planar error {lin:.3f} m/s, yaw error "
                             f"{yaw:.3f} rad/s, falls {100 * falls:.1f} %")  # fmt: skip
        if cells:
            out.append(f"- At {LONG_RUN:,} steps, the best CPG arm and the best twin, {when}: "
                       f"{'; '.join(cells)}.")  # fmt: skip
    twins = {v: found[v] for v in ("cmd_raw", PRIOR_RAW) if found[v]}
    if twins and cpg:
        cpg_steps = [first_reached(by)[0] for by in cpg.values()]
        best_twin, twin_steps = None, []
        for v, per_seed in twins.items():
            steps = [first_reached(by)[0] for by in per_seed.values()]
            if best_twin is None or _median_reach(steps) < _median_reach(twin_steps):
                best_twin, twin_steps = v, steps
        c, t = _median_reach(cpg_steps), _median_reach(twin_steps)
        out.append(
            f"- {PRIOR_CPG} reaches {TARGET} m/s in at most a third of the steps of the best twin "
            f"({best_twin}): {verdict(c <= t / 3)} (median first checkpoint {_steps(c)} against "
            f"{_steps(t)})."
        )
    if at(cpg, 200_000) and at(raw, 200_000):
        p, lo, hi = _p_better(at(cpg, 200_000), at(raw, 200_000))
        out.append(
            f"- {PRIOR_CPG} ahead of {PRIOR_RAW} at 200k with P(improvement) > 0.75 on the planar "
            f"error: {verdict(p > 0.75)} (P = {p:.2f} [{lo:.2f}, {hi:.2f}])."
        )
    return "\n".join(out)


def tuning_table(out: Path) -> str:
    """The prior arms' tuning trials (results/tuning.jsonl, scored on the suite), per budget."""
    trials = [r for r in read_results(out / "tuning.jsonl")
              if r["robot"] == "go1" and r["variant"].startswith("prior_")
              and LIN in r]  # fmt: skip
    if not trials:
        return ""
    budgets = sorted({int(r["budget"]) for r in trials})
    lines = [
        "| arm | trial | changed | " + " | ".join(
            f"{b // 1000:,}k: planar, yaw, falls" for b in budgets) + " |",
        "| --- | --- | --- |" + " ---: |" * len(budgets),
    ]  # fmt: skip
    for variant in dict.fromkeys(r["variant"] for r in trials):
        rows = {int(r["budget"]): r for r in trials if r["variant"] == variant}
        first = next(iter(rows.values()))
        changed = ", ".join(f"`{c}`" for c in first["changed"]) or "(the config of the day)"
        cells = [f"{rows[b][LIN]:.3f}, {rows[b][YAW]:.3f}, {100 * rows[b]['fall_rate']:.0f} %"
                 if b in rows else "" for b in budgets]  # fmt: skip
        lines.append(f"| {first['arm']} | {variant} | {changed} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _median_reach(steps: list[int]) -> float:
    """The median first checkpoint over seeds, a seed that never reached counting as inf."""
    return float(np.median([s if s else np.inf for s in steps])) if steps else np.inf


def _steps(value: float) -> str:
    return "not reached" if not np.isfinite(value) else f"{value:,.0f}"


def figure(found: dict[str, dict[int, dict[int, dict[str, Any]]]], refs: dict[str, Any],
           path: Path) -> None:  # fmt: skip
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), dpi=100, layout="constrained")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    keys = ((LIN, "planar velocity error (m/s)", 1.0), (YAW, "yaw-rate error (rad/s)", 1.0),
            ("fall_rate", "episodes fallen (%)", 100.0))  # fmt: skip
    for ax, (key, label, scale) in zip(axes, keys, strict=True):
        for k, (v, name) in enumerate(SHOWN.items()):
            steps = sorted({s for by in found[v].values() for s in by})
            if not steps:
                continue
            mids = [iqm_ci(np.array([scale * r[key] for r in at(found[v], s)]))[0] for s in steps]
            ax.plot(steps, mids, "-o", color=colours[k], label=name, lw=1.5, ms=4)
            for by in found[v].values():
                xs = sorted(by)
                ax.plot(xs, [scale * by[s][key] for s in xs], color=colours[k], alpha=0.25, lw=0.8)
        for j, (name, ref) in enumerate(refs.items()):
            ax.axhline(scale * ref[key], color="grey", ls=("--", ":")[j % 2], lw=1, label=name)
        if key == LIN:
            ax.axhline(TARGET, color="black", lw=0.8, alpha=0.5)
        ax.set_xscale("log")
        ax.set_xlabel("PPO steps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Go1 on Playground's command schedule, evaluated on the command suite "
                 "(IQM over seeds; thin lines: seeds)", fontsize=11)  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def off_policy_table(found: dict[str, dict[int, dict[int, dict[str, Any]]]]) -> str:
    """Each CrossQ arm at each of its checkpoints: IQMs over seeds, and the median training
    wall time; empty without runs."""
    lines = [
        "| arm | steps | seeds | planar error (m/s) | yaw-rate error (rad/s) | fallen | "
        "training wall time, median (s) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for variant, name in OFF_POLICY.items():
        steps = sorted({s for by_step in found.get(variant, {}).values() for s in by_step})
        for step in steps:
            records = at(found[variant], step)
            wall = float(np.median([r["train_wall_s"] for r in records]))
            lines.append(
                f"| {name} | {step:,} | {len(records)} | {_cell(records, LIN)} | "
                f"{_cell(records, YAW)} | {_cell(records, 'fall_rate', 100.0, '.1f')} % | "
                f"{wall:.0f} |"
            )
    return "\n".join(lines) if len(lines) > 2 else ""


def summary(found: dict[str, dict[int, dict[int, dict[str, Any]]]], refs: dict[str, Any]) -> str:
    """The README's table: the four arms at 1M, the prior arms at 3M (IQM over seeds; the
    newest pair of LONG_RUNS with results there), and the references."""
    lines = [
        "| arm (suite) | steps | seeds | planar error (m/s) | yaw-rate error (rad/s) | "
        "fallen | Sm of the forces |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    rows = [(v, 1_000_000) for v in ARMS]
    # the prior arms' longest runs: the newest pair of configs that went on to LONG_RUN
    pair = next((names for _, names in LONG_RUNS if any(at(found[v], LONG_RUN) for v in names)), ())
    rows += [(v, LONG_RUN) for v in pair]
    for v, step in rows:
        name = SHOWN[v]
        records = at(found[v], step)
        if not records:
            continue
        lin, yaw, falls, sm = (iqm_ci(np.array([r[k] for r in records]))[0] for k in
                               (LIN, YAW, "fall_rate", "mean_smoothness_sm"))  # fmt: skip
        lines.append(f"| {name} (`{v}`) | {step // 1_000_000}M | {len(records)} | {lin:.3f} | "
                     f"{yaw:.3f} | {100 * falls:.0f} % | {sm:.4f} |")  # fmt: skip
    for name, ref in refs.items():
        falls, sm = 100 * ref["fall_rate"], ref["mean_smoothness_sm"]
        lines.append(f"| {name} | | | {ref[LIN]:.3f} | {ref[YAW]:.3f} | {falls:.0f} % | "
                     f"{sm:.4f} |")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument(
        "--out", type=Path, default=RESULTS, help="results folder (docs/go1.md is written from "
        "the committed results only)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    found, refs = runs(args.out), references(args.out)
    parts = [
        "![command tracking of the four arms](go1_commands.png)",
        tables(found, refs),
        reach_table(found),
        targets(found, refs),
    ]
    off_policy = off_policy_table(runs(args.out, OFF_POLICY))
    if off_policy:
        parts += ["#### Off-policy: CrossQ at small budgets", OFF_POLICY_TEXT, off_policy]
    tuning = tuning_table(args.out)
    if tuning:
        parts += ["#### Tuning the prior arms", TUNING_TEXT, tuning]
    body = "\n\n".join(parts)
    docs = writes_docs(args.out)
    figure(found, refs, (ROOT / "docs" if docs else args.out) / "go1_commands.png")
    if docs:
        replace_block(ROOT / "docs" / "go1.md", START, END, body)
        replace_block(ROOT / "README.md", START, END, summary(found, refs))
    print(body)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
