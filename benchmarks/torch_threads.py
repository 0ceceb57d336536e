"""Training speed by torch thread count, on idle cores and on cores other jobs are using.

    python benchmarks/torch_threads.py [--steps 16384] [--hogs 2] [--threads 0 1]

Trains ``configs/swimmer_cpg.yaml`` for ``--steps`` env steps through the real ``train.py``,
once per thread setting (``0``: torch's own default, one thread per core, what train.py did
before ``torch_threads``), first on an idle machine, then beside ``--hogs`` CPU-bound
processes (busy loops, as other training runs or a test suite would be). Prints the wall time
of each run and the ratio loaded / idle, and the load average each run began at. Runs go into
a temporary folder; nothing is kept.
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


def _spin() -> None:
    while True:
        pass


def train_seconds(threads: int, steps: int, run_dir: Path) -> float:
    """Wall time of one train.py run, torch on ``threads`` threads (``0``: its default)."""
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    cmd = [
        sys.executable, str(ROOT / "train.py"), str(ROOT / "configs" / "swimmer_cpg.yaml"),
        "--total-timesteps", str(steps), "--run-dir", str(run_dir), "--no-progress",
        "--torch-threads", str(threads),
    ]  # fmt: skip
    start = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=run_dir.parent, capture_output=True)
    return time.perf_counter() - start


Timings = dict[int, tuple[float, float]]


def measure(threads: list[int], steps: int, label: str, out: Path) -> Timings:
    """``{threads: (seconds, load average at the start)}``."""
    found = {}
    for count in threads:
        load = os.getloadavg()[0]
        seconds = train_seconds(count, steps, out / f"{label}_{count}")
        found[count] = (seconds, load)
        print(f"  {label:>6}, torch threads {count}: {seconds:7.1f} s (load {load:.1f})")
    return found


def main() -> None:
    sys.stdout.reconfigure(line_buffering=True)  # type: ignore[union-attr]
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=16384, help="env steps per run")
    parser.add_argument("--hogs", type=int, default=2, help="CPU-bound processes beside the runs")
    parser.add_argument(
        "--threads", type=int, nargs="+", default=[0, 1], help="torch threads (0: its default)"
    )
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores; Swimmer CPG, {args.steps} steps per run")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        idle = measure(args.threads, args.steps, "idle", out)
        hogs = [multiprocessing.Process(target=_spin, daemon=True) for _ in range(args.hogs)]
        for hog in hogs:
            hog.start()
        try:
            time.sleep(2.0)
            loaded = measure(args.threads, args.steps, "loaded", out)
        finally:
            for hog in hogs:
                hog.terminate()
    print(f"\n| torch threads | idle (s) | beside {args.hogs} busy processes (s) | loaded / idle |")
    print("| --- | ---: | ---: | ---: |")
    for count in args.threads:
        name = f"{count} (torch's default)" if count == 0 else str(count)
        (a, _), (b, _) = idle[count], loaded[count]
        print(f"| {name} | {a:.1f} | {b:.1f} | {b / a:.2f}x |")


if __name__ == "__main__":
    main()
