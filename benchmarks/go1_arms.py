"""The Go1's arms side by side at every checkpoint of the learning study: the joint-space CPG
(``cpg_env/Go1-v0``, arm ``cpg``), the foot-space CPG (``cpg_env/Go1Foot-v0``, variant
``cpg_foot``), the foot-space CPG with learned step directions (variant ``cpg_foot_steer``) and
the joint-target twin (``cpg_env/Go1Raw-v0``, arm ``raw``); written into docs/go1.md between its
``go1-arms`` markers, with each of the Go1 study's targets met or missed.

    python -m benchmarks.go1_arms [--out benchmarks/results]

Returns are IQMs over seeds with 95 % stratified bootstrap intervals, the probability of
improvement P(X > Y) with its interval (benchmarks.stats, rliable); tracking errors and the
share of episodes fallen are IQMs over seeds of each run's value over its evaluation episodes,
as in docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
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

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- go1-arms:start -->", "<!-- go1-arms:end -->"
ARMS = {
    "cpg": "joint-space CPG",
    "cpg_foot": "foot-space CPG",
    "cpg_foot_steer": "foot space, steering",
    "raw": "joint targets",
}
SEEDS = range(10)


def runs(out: Path) -> dict[str, dict[int, list[dict[str, Any]]]]:
    """``{variant: {checkpoint: [one record per seed]}}`` of the current configs."""
    found: dict[str, dict[int, list[dict[str, Any]]]] = {}
    for variant in ARMS:
        by_step: dict[int, list[dict[str, Any]]] = {}
        for seed in SEEDS:
            sha = config_sha(variant_config("go1", variant, seed, 1_000_000))
            for record in read_results(results_path(out, "go1", variant, seed)):
                if record.get("config_sha") == sha:
                    by_step.setdefault(int(record["checkpoint"]), []).append(record)
        found[variant] = by_step
    return found


def _iqm(records: list[dict[str, Any]], key: str) -> float:
    return iqm_ci(np.array([r[key] for r in records]))[0]


def _falls(records: list[dict[str, Any]]) -> float:
    return _iqm(records, "fall_rate")


def _p(x: list[dict[str, Any]], y: list[dict[str, Any]]) -> str:
    if len(x) < 2 or len(y) < 2:
        return ""
    p, lo, hi = improvement_ci(np.array([r["mean_return"] for r in x]),
                               np.array([r["mean_return"] for r in y]))  # fmt: skip
    return f"{p:.2f} [{lo:.2f}, {hi:.2f}]"


def tables(found: dict[str, dict[int, list[dict[str, Any]]]]) -> str:
    steps = sorted({s for by_step in found.values() for s in by_step})
    lines = [
        "| steps | " + " | ".join(f"{name} return" for name in ARMS.values())
        + " | P(foot > targets) | P(foot > joint CPG) | P(steering > foot) |",
        "| ---: " * (len(ARMS) + 4) + "|",
    ]  # fmt: skip
    for step in steps:
        cells = []
        for variant in ARMS:
            records = found[variant].get(step, [])
            if records:
                point, lo, hi = iqm_ci(np.array([r["mean_return"] for r in records]))
                cells.append(f"{point:.1f} [{lo:.1f}, {hi:.1f}] (n={len(records)})")
            else:
                cells.append("")
        foot, raw, cpg, steer = (
            found[v].get(step, []) for v in ("cpg_foot", "raw", "cpg", "cpg_foot_steer")
        )
        lines.append(
            f"| {step:,} | " + " | ".join(cells)
            + f" | {_p(foot, raw)} | {_p(foot, cpg)} | {_p(steer, foot)} |"
        )  # fmt: skip
    lines += [
        "",
        "| steps | " + " | ".join(
            f"{name} {what}" for what in ("planar error (m/s)", "yaw error (rad/s)", "fallen")
            for name in ARMS.values()
        ) + " |",
        "| ---: " * (3 * len(ARMS) + 1) + "|",
    ]  # fmt: skip
    for step in steps:
        cells = []
        for key in ("mean_tracking_error_lin_vel", "mean_tracking_error_ang_vel", "fall"):
            for variant in ARMS:
                records = found[variant].get(step, [])
                if not records:
                    cells.append("")
                elif key == "fall":
                    cells.append(f"{100 * _falls(records):.0f}%")
                else:
                    cells.append(f"{_iqm(records, key):.3f}")
        lines.append(f"| {step:,} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def targets(found: dict[str, dict[int, list[dict[str, Any]]]]) -> str:
    """The foot-space arm against the Go1 study's targets, each met or missed."""
    foot, cpg, raw = found["cpg_foot"], found["cpg"], found["raw"]
    common = sorted(set(foot) & set(cpg) & set(raw))
    out = []

    def verdict(ok: bool) -> str:
        return "**met**" if ok else "**missed**"

    faster = [(s, _iqm(foot[s], "mean_return"), _iqm(cpg[s], "mean_return")) for s in common]
    out.append(
        f"- The foot-space arm learns at least as fast as the joint-space one (return IQM at "
        f"every checkpoint): {verdict(all(f >= c for _, f, c in faster))} ("
        + "; ".join(f"{s:,}: {f:.1f} vs {c:.1f}" for s, f, c in faster) + ")."
    )  # fmt: skip
    early = [s for s in common if s <= 200_000]
    rows = [(s, _iqm(foot[s], "mean_tracking_error_lin_vel"),
             _iqm(raw[s], "mean_tracking_error_lin_vel")) for s in common]  # fmt: skip
    out.append(
        "- The foot-space arm tracks better than the joint-target twin at 50k to 200k (planar "
        f"velocity error): {verdict(all(f < r for s, f, r in rows if s in early))} ("
        + "; ".join(f"{s:,}: {f:.3f} vs {r:.3f}" for s, f, r in rows if s in early) + ")."
    )  # fmt: skip
    last = common[-1]
    f_last, r_last = rows[-1][1], rows[-1][2]
    out.append(
        f"- ... and at least as well at its last checkpoint, {last:,}: "
        f"{verdict(f_last <= r_last)} ({f_last:.3f} vs {r_last:.3f} m/s)."
    )
    f_falls, r_falls = _falls(foot[last]), _falls(raw[last])
    out.append(
        f"- The foot-space arm falls less often than the twin at {last:,}: "
        f"{verdict(f_falls < r_falls)} ({100 * f_falls:.0f}% vs {100 * r_falls:.0f}% of "
        "episodes" + ("; neither falls" if f_falls == r_falls == 0 else "") + ")."
    )
    steer = found.get("cpg_foot_steer", {})
    both = sorted(set(steer) & set(foot))
    if both:
        s = both[-1]
        keys = ("mean_tracking_error_lin_vel", "mean_tracking_error_ang_vel")
        s_lin, s_yaw = (_iqm(steer[s], key) for key in keys)
        f_lin, f_yaw = (_iqm(foot[s], key) for key in keys)
        out.append(
            f"- Learned step directions track the planar command better than forward steps at "
            f"{s:,} (n={len(steer[s])}): {verdict(s_lin < f_lin)} ({s_lin:.3f} vs {f_lin:.3f} "
            f"m/s; yaw {s_yaw:.3f} vs {f_yaw:.3f} rad/s)."
        )
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument(
        "--out", type=Path, default=RESULTS, help="results folder (docs/go1.md is written from "
        "the committed results only)",
    )  # fmt: skip
    args = parser.parse_args()
    found = runs(args.out)
    body = tables(found) + "\n\n" + targets(found)
    if writes_docs(args.out):
        replace_block(ROOT / "docs" / "go1.md", START, END, body)
    print(body)


if __name__ == "__main__":
    main()
