"""Cost of transport against speed, per gait, of the foot-space Go1's open-loop gaits (the
figure of AllGaits and DeepTransition): every gait preset at a sweep of step amplitudes and
frequencies, one episode each, with the gait its feet actually make (agents.gait).

    python -m benchmarks.gait_cot [--steps 500] [--out docs]

Each point: ``cpg_env/Go1Foot-v0`` with ``gait=G``, open loop (``mu`` and ``f`` fixed on all
legs), seed 0, ``--steps`` env steps, the command held at zero (the task's command does not
move the open loop); speed is the path walked in the plane over the time, the cost of
transport ``sum |joint power| dt / (m g d)`` over that path (agents.metrics). Episodes that
fell are drawn hollow and left out of the table's best row. Writes ``gait_cot.png`` and
``gait_cot.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

GAITS = ("trot", "walk", "pace", "bound", "pronk")
AMPLITUDES = (1.2, 1.4, 1.6, 1.8)  # mu: half steps of 3 to 12 cm
FREQUENCIES = (2.0, 3.0)  # Hz


def point(gait: str, mu: float, f: float, steps: int) -> dict[str, Any]:
    from agents.episodes import evaluate
    from agents.open_loop import open_loop_agent

    params = {"make_kwargs": {"gait": gait, "command": (0.0, 0.0, 0.0)}, "amplitude": mu,
              "frequency": f}  # fmt: skip
    result = evaluate(open_loop_agent("cpg_env/Go1Foot-v0", params), 1, 0, episode_steps=steps)
    episode = result["episodes"][0]
    time = episode["length"] * 0.02
    return {
        "gait": gait, "amplitude": mu, "frequency": f, "fell": bool(episode["fell"]),
        "speed": episode["distance"] / time, "cost_of_transport": episode["cost_of_transport"],
        "gait_read": episode["gait"]["gait"],
    }  # fmt: skip


def figure(points: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100, layout="constrained")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, gait in enumerate(GAITS):
        for p in (p for p in points if p["gait"] == gait):
            marker = "o" if p["frequency"] == 3.0 else "s"
            face = "none" if p["fell"] else colours[k]
            ax.scatter(p["speed"], p["cost_of_transport"], s=40, marker=marker, facecolors=face,
                       edgecolors=colours[k])  # fmt: skip
        ax.scatter([], [], color=colours[k], label=gait)
    ax.scatter([], [], marker="o", color="grey", label="3 Hz")
    ax.scatter([], [], marker="s", color="grey", label="2 Hz")
    ax.scatter([], [], marker="o", facecolors="none", edgecolors="grey", label="fell")
    ax.set_xlabel("speed, path walked over time (m/s)")
    ax.set_ylabel("cost of transport")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    ax.set_title("Go1Foot-v0, open-loop gait presets (one episode each)", fontsize=10)
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.gait_cot")
    parser.add_argument("--steps", type=int, default=500, help="env steps per episode")
    parser.add_argument("--out", type=Path, default=Path("docs"), help="folder of the figure")
    args = parser.parse_args(argv)
    points = []
    for gait in GAITS:
        for f in FREQUENCIES:
            for mu in AMPLITUDES:
                p = point(gait, mu, f, args.steps)
                points.append(p)
                print(f"{gait:<6} mu {mu:.1f} f {f:.0f} Hz: {p['speed']:.3f} m/s, CoT "
                      f"{p['cost_of_transport']:.2f}, feet: {p['gait_read']}"
                      f"{', fell' if p['fell'] else ''}", flush=True)  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "gait_cot.json").write_text(json.dumps(points, indent=1))
    figure(points, args.out / "gait_cot.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
