"""Regenerate the five CPG figures of docs/cpg.md and the README as PNGs in docs/.

    python docs/figures/cpg_figures.py [--out docs]

Five chained channels with the typical parameters (omega = 0.1 rad per update, mu = 0.5,
a = 0.1, one update per time unit), 600 updates with switches at updates 200 and 400.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cpg_env.cpg import CPG  # noqa: E402

N, STEPS, SWITCHES = 5, 600, (200, 400)

# name -> (title, setter name, values before, after the first and after the second switch)
FIGURES = {
    "cpg_phase_shift": ("Phase shift by pi/5", None, ()),
    "cpg_frequency": ("Frequency change 0.1 -> 0.2 -> 0.05", "set_freq", (0.2, 0.05)),
    "cpg_amplitude": ("Amplitude change 1 -> 2 -> 3", "set_amp", (2.0, 3.0)),
    "cpg_frequency_amplitude": (
        "Frequency 0.1 -> 0.2 -> 0.05 and amplitude 1 -> 2 -> 3",
        ("set_freq", "set_amp"),
        ((0.2, 2.0), (0.05, 3.0)),
    ),
    "cpg_phase_shift_change": (
        "Phase shift pi/5 -> pi/2 -> pi",
        "set_phase_shift",
        (math.pi / 2, math.pi),
    ),
}


def simulate(setters: str | tuple[str, ...] | None, values: tuple) -> np.ndarray:
    """The outputs after each of STEPS updates, switching inputs at SWITCHES."""
    cpg = CPG(N, R=1.0, omega=0.1, mu=0.5, a=0.1, dp=math.pi / 5)
    setters = (setters,) if isinstance(setters, str) else setters
    x = np.empty((STEPS, N))
    for k in range(STEPS):
        if setters and k in SWITCHES:
            value = values[SWITCHES.index(k)]
            value = value if isinstance(value, tuple) else (value,)
            for name, v in zip(setters, value, strict=True):
                getattr(cpg, name)(v)
        cpg.update()
        x[k] = cpg.output().ravel()
    return x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).resolve().parents[1], help="folder for the PNGs"
    )
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, (title, setters, values) in FIGURES.items():
        x = simulate(setters, values)
        fig, ax = plt.subplots(figsize=(8, 3), dpi=80)
        for ch in range(N):
            ax.plot(np.arange(1, STEPS + 1), x[:, ch], lw=1.2, label=f"x{ch + 1}")
        if setters:
            for k in SWITCHES:
                ax.axvline(k, color="0.6", ls="--", lw=0.8)
        ax.set(title=title, xlabel="update", ylabel="output x")
        ax.legend(loc="upper right", ncols=N, fontsize=7)
        fig.tight_layout()
        path = args.out / f"{name}.png"
        fig.savefig(path)
        plt.close(fig)
        print(path)


if __name__ == "__main__":
    main()
