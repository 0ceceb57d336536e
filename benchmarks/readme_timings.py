"""Wall time of the README's first commands, on idle cores and beside busy processes.

    python benchmarks/readme_timings.py [--hogs 2] [--only train evaluate video plot quick]

Runs each command of the README's "First steps" as a new user would (the repository's
``train.py`` and ``python -m agents.evaluate``, in a temporary folder), first on an idle
machine, then beside ``--hogs`` CPU-bound processes (busy loops, as other jobs on a shared
node), and prints a table of the wall times with the load average each began at. ``quick``
is the quick test loop (``pytest -m "not slow"``), ``tests`` the whole suite (minutes).
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STEPS = ("train", "evaluate", "video", "plot", "quick", "tests")


def commands(run_dir: Path) -> dict[str, list[str]]:
    py, config = sys.executable, str(ROOT / "configs" / "swimmer_cpg.yaml")
    return {
        "train": [py, str(ROOT / "train.py"), config, "--run-dir", str(run_dir), "--no-progress"],
        "evaluate": [py, "-m", "agents.evaluate", str(run_dir)],
        "video": [
            py,
            "-m",
            "agents.evaluate",
            str(run_dir),
            "--episodes",
            "1",
            "--video",
            str(run_dir / "swimmer.mp4"),
        ],  # fmt: skip
        "plot": [
            py,
            "-m",
            "agents.evaluate",
            str(run_dir),
            "--episodes",
            "1",
            "--plot",
            str(run_dir / "swimmer.png"),
        ],  # fmt: skip
        "quick": [py, "-m", "pytest", "-q", "-m", "not slow", "-p", "no:cacheprovider"],
        "tests": [py, "-m", "pytest", "-q", "-p", "no:cacheprovider"],
    }


def _spin() -> None:
    while True:
        pass


def timed(cmd: list[str], cwd: Path) -> tuple[float, float, str]:
    """(seconds, load average at the start, last line printed) of one command."""
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    env["PYTHONPATH"] = str(ROOT)
    load, start = os.getloadavg()[0], time.perf_counter()
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"failed ({done.returncode}): {' '.join(cmd)}\n{done.stderr[-2000:]}")
    lines = done.stdout.strip().splitlines() or [""]
    return seconds, load, lines[-1]


def session(steps: list[str], label: str, tmp: Path) -> dict[str, tuple[float, float, str]]:
    run_dir = tmp / label / "runs" / "swimmer_cpg"
    run_dir.parent.mkdir(parents=True)
    found = {}
    for step in steps:
        cwd = ROOT if step in ("quick", "tests") else run_dir.parent.parent
        found[step] = timed(commands(run_dir)[step], cwd)
        seconds, load, last = found[step]
        print(f"  {label:>6} {step:>8}: {seconds:7.1f} s (load {load:.1f}) | {last[:90]}")
    return found


def main() -> None:
    sys.stdout.reconfigure(line_buffering=True)  # type: ignore[union-attr]
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--hogs", type=int, default=2, help="CPU-bound processes beside them")
    parser.add_argument(
        "--only", nargs="+", choices=STEPS, default=list(STEPS[:5]), help="which commands; "
        "evaluate, video and plot need train before them",
    )  # fmt: skip
    parser.add_argument(
        "--phases", nargs="+", choices=("idle", "busy"), default=["idle", "busy"],
        help="measure on the machine as it is (idle), then beside the hogs (busy)",
    )  # fmt: skip
    args = parser.parse_args()
    found: dict[str, dict[str, tuple[float, float, str]]] = {}
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        if "idle" in args.phases:
            found["idle"] = session(args.only, "idle", tmp)
        if "busy" in args.phases:
            hogs = [multiprocessing.Process(target=_spin, daemon=True) for _ in range(args.hogs)]
            for hog in hogs:
                hog.start()
            try:
                time.sleep(2.0)
                found["busy"] = session(args.only, "busy", tmp)
            finally:
                for hog in hogs:
                    hog.terminate()
    print(f"\n| command | {' | '.join(found)} |  (busy: beside {args.hogs} busy processes)")
    print("| --- |" + " ---: |" * len(found))
    for step in args.only:
        print(f"| {step} | " + " | ".join(f"{t[step][0]:.0f} s" for t in found.values()) + " |")


if __name__ == "__main__":
    main()
