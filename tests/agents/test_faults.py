"""Fault injection: tiny training runs really killed (SIGKILL at random moments, inside a save,
between the two renames of a snapshot; SIGTERM; two signals; a full disk), two writers on one
run directory, crafted pickles and damaged files. After each, the run directory must resume
and evaluate, hold no half-written file, and keep logs that agree with its model."""

from __future__ import annotations

import base64
import json
import os
import pickle
import random
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "swimmer_cpg.yaml"
EVAL_FREQ, CHECKPOINT_FREQ, ROLLOUT = 256, 512, 256  # 4 envs x 64 steps per rollout
TINY = [
    "--no-progress",
    "--set", "ppo.n_steps=64",
    "--set", "ppo.batch_size=64",
    "--set", f"eval.freq={EVAL_FREQ}",
    "--set", "eval.episodes=1",
    "--set", f"checkpoint_freq={CHECKPOINT_FREQ}",
    "--set", "env_kwargs.max_episode_steps=100",
]  # fmt: skip
LONG = ["--total-timesteps", "10000000"]
# train.py with agents.rundir's writes slowed down where FAULT names a file being written:
# it writes half of it, touches FAULT_MARK and sleeps, so that a test can kill it there.
FAULTY_TRAIN = """
import os, runpy, sys, time
from pathlib import Path
import agents.rundir as rundir
target, mark = os.environ["FAULT"], Path(os.environ["FAULT_MARK"])
write, rename = rundir._write_synced, os.rename
def slow_write(path, data):
    if target in str(path) and not mark.exists():
        with open(path, "wb") as f:
            f.write(data[: len(data) // 2])
        mark.touch()
        time.sleep(float(os.environ.get("FAULT_SLEEP", "60")))
    write(path, data)
def slow_rename(src, dst):
    rename(src, dst)
    if target == "aside" and rundir.ASIDE in str(dst) and not mark.exists():
        mark.touch()
        time.sleep(60)
rundir._write_synced, rundir.os.rename = slow_write, slow_rename
sys.argv = [sys.argv[1], *sys.argv[2:]]
runpy.run_path(sys.argv[0], run_name="__main__")
"""


def env(**extra: str) -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT), **extra}


def default_signals() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def popen(*args: str, cwd: Path, faulty: bool = False, **extra: str) -> subprocess.Popen:
    prefix = ["-c", FAULTY_TRAIN] if faulty else []
    return subprocess.Popen(
        [sys.executable, *prefix, str(ROOT / "train.py"), *args],
        cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=env(**extra), preexec_fn=default_signals,
    )  # fmt: skip


def run(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    args = tuple(str(ROOT / "train.py") if a == "train.py" else a for a in args)
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env())  # fmt: skip


def wait_for(condition, timeout: float = 90) -> None:
    deadline = time.time() + timeout
    while not condition():
        if time.time() > deadline:
            raise AssertionError("timed out waiting")
        time.sleep(0.05)


def checkpoints(run_dir: Path) -> list[Path]:
    return sorted((run_dir / "checkpoints").glob("step_*"))


def check_run_directory(run_dir: Path) -> int:
    """No half-written file: every snapshot complete (by its manifest) or a leftover that
    the next writer removes; the logs readable. Returns the newest snapshot's step count."""
    from agents.rundir import SnapshotError, find_snapshot, read_snapshot
    from agents.sb3.training import read_evaluations

    assert yaml.safe_load((run_dir / "config.yaml").read_text())["env_id"]
    for place in [run_dir / "model", run_dir / "best_model", *checkpoints(run_dir)]:
        if place.exists():
            read_snapshot(place)  # a damaged one raises
    read_evaluations(run_dir / "eval" / "evaluations.npz", None)
    try:
        return find_snapshot(run_dir)[0].steps
    except SnapshotError:
        return 0


def check_resumes_and_evaluates(run_dir: Path, more: int = ROLLOUT) -> None:
    """Resume to ``more`` steps past the newest snapshot, then evaluate; the logs agree with
    the model and lie on their grids."""
    steps = check_run_directory(run_dir)
    done = run("train.py", "--resume", str(run_dir), "--total-timesteps", str(steps + more),
               "--no-progress", cwd=run_dir.parent)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    final = json.loads((run_dir / "model" / "state.json").read_text())["num_timesteps"]
    assert final == steps + more
    evaluations = np.load(run_dir / "eval" / "evaluations.npz")["timesteps"]
    assert list(evaluations) == list(range(EVAL_FREQ, final + 1, EVAL_FREQ))
    for path in checkpoints(run_dir):
        step = int(path.name.split("_")[1])
        assert step % ROLLOUT == 0 and step <= final, path.name
    for csv in (run_dir / "monitor").glob("*.monitor.csv"):
        rows = csv.read_text().splitlines()[2:]
        times = [float(r.split(",")[2]) for r in rows]
        assert times == sorted(times), csv  # one clock for all sessions
    done = run("-m", "agents.evaluate", str(run_dir), "--episodes", "1", cwd=run_dir.parent)
    assert done.returncode == 0, done.stderr
    assert f"using model/ ({final} steps)" in done.stderr


@pytest.mark.slow
def test_sigkill_at_random_moments_then_resume_and_evaluate(tmp_path):
    rng = random.Random(21)
    run_dir = tmp_path / "run"
    proc = popen(str(CONFIG), "--run-dir", str(run_dir), *TINY, *LONG, cwd=tmp_path)
    wait_for(lambda: list((run_dir / "tb").glob("PPO_*")))
    time.sleep(rng.uniform(0.5, 3.0))
    proc.kill()
    proc.communicate()
    first = check_run_directory(run_dir)
    # killed again during its resume, at another random moment
    proc = popen("--resume", str(run_dir), *LONG[:1], "10000000", "--no-progress", cwd=tmp_path)
    wait_for(lambda: len(list((run_dir / "tb").glob("PPO_*"))) == 2)
    time.sleep(rng.uniform(0.5, 3.0))
    proc.kill()
    _, stderr = proc.communicate()
    assert f"at {first} steps" in stderr or "training from step 0" in stderr, stderr
    check_resumes_and_evaluates(run_dir)


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["policy.pt", "manifest.json", "aside"])
def test_sigkill_inside_a_save_keeps_the_previous_snapshot(fault, tmp_path):
    # policy.pt: half written; manifest.json: all files there but the manifest; aside: the old
    # snapshot renamed aside, the new one not yet in place. The first saves pass untouched.
    run_dir = tmp_path / "run"
    train = run("train.py", str(CONFIG), "--run-dir", str(run_dir), *TINY,
                "--total-timesteps", "512", cwd=tmp_path)  # fmt: skip
    assert train.returncode == 0, train.stderr
    mark = tmp_path / "mark"
    proc = popen("--resume", str(run_dir), "--total-timesteps", "1024", "--no-progress",
                 cwd=tmp_path, faulty=True, FAULT=fault if fault == "aside" else f"/{fault}",
                 FAULT_MARK=str(mark))  # fmt: skip
    wait_for(mark.exists)
    proc.kill()
    proc.communicate()
    assert check_run_directory(run_dir) >= 512
    check_resumes_and_evaluates(run_dir)
    assert not list(run_dir.rglob(".*tmp-*")) and not list(run_dir.rglob(".*old-*"))


@pytest.mark.slow
def test_sigterm_saves_says_one_line_and_resumes_on_the_grid(tmp_path):
    run_dir = tmp_path / "run"
    proc = popen(str(CONFIG), "--run-dir", str(run_dir), *TINY, *LONG, cwd=tmp_path)
    wait_for(lambda: checkpoints(run_dir))
    time.sleep(0.7)  # inside a rollout
    proc.terminate()
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stderr
    assert "Traceback" not in stderr
    assert stdout.strip().splitlines()[-1].startswith("interrupted, saved: ")
    steps = json.loads((run_dir / "model" / "state.json").read_text())["num_timesteps"]
    assert steps % ROLLOUT == 0  # the state at the start of the rollout under way
    check_resumes_and_evaluates(run_dir, more=3 * ROLLOUT)


@pytest.mark.slow
def test_a_second_signal_during_the_save_waits_for_it(tmp_path):
    run_dir, mark = tmp_path / "run", tmp_path / "mark"
    proc = popen(str(CONFIG), "--run-dir", str(run_dir), *TINY, *LONG, cwd=tmp_path,
                 faulty=True, FAULT="/.model.tmp-", FAULT_MARK=str(mark),
                 FAULT_SLEEP="2")  # fmt: skip
    wait_for(lambda: checkpoints(run_dir))  # inside learn
    proc.terminate()  # the first: save and stop
    wait_for(mark.exists)  # now inside the save of model/
    proc.send_signal(signal.SIGINT)
    proc.terminate()
    proc.communicate(timeout=60)
    assert proc.returncode in (-signal.SIGTERM, 143, 130)
    check_resumes_and_evaluates(run_dir)


@pytest.mark.slow
def test_one_writer_per_run_directory(tmp_path):
    run_dir = tmp_path / "run"
    both = [popen(str(CONFIG), "--run-dir", str(run_dir), *TINY, "--total-timesteps", "512",
                  cwd=tmp_path) for _ in range(2)]  # fmt: skip
    outs = [p.communicate(timeout=120) for p in both]
    codes = sorted(p.returncode for p in both)
    assert codes == [0, 2], outs
    refused = outs[[p.returncode for p in both].index(2)][1].strip().splitlines()
    assert len(refused) == 1 and (
        "is in use by process" in refused[0] or "exists and is not empty" in refused[0]
    )
    # a resume while a run writes the directory is refused, naming the writer
    proc = popen("--resume", str(run_dir), *LONG, "--no-progress", cwd=tmp_path)
    wait_for(lambda: len(list((run_dir / "tb").glob("PPO_*"))) == 2)
    done = run("train.py", "--resume", str(run_dir), "--no-progress", cwd=tmp_path)
    proc.terminate()
    proc.communicate(timeout=60)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert f"is in use by process {proc.pid}" in done.stderr.strip().splitlines()[0]
    # the writer is gone: its lock file, with its pid still in it, does not block
    assert (run_dir / ".lock").read_text().strip() == str(proc.pid)
    check_resumes_and_evaluates(run_dir)


def test_the_lock_names_its_holder_and_goes_with_it(tmp_path):
    from agents.config import ConfigError
    from agents.rundir import RunLock

    with RunLock(tmp_path):
        with pytest.raises(ConfigError, match=f"in use by process {os.getpid()} "):
            RunLock(tmp_path).__enter__()
        held = subprocess.run([sys.executable, "-c", "from agents.rundir import RunLock\n"
                               f"RunLock({str(tmp_path)!r}).__enter__()"],
                              capture_output=True, text=True, env=env())  # fmt: skip
        assert held.returncode != 0 and f"in use by process {os.getpid()}" in held.stderr
    (tmp_path / ".lock").write_text("999999999\n")  # a dead holder's file
    with RunLock(tmp_path):
        assert (tmp_path / ".lock").read_text() == f"{os.getpid()}\n"


MOUNT = "/tmp/cpg_env_faults_tmpfs"


@pytest.mark.slow
def test_a_full_disk_keeps_the_last_complete_snapshot(tmp_path):
    mount = Path(MOUNT)
    mount.mkdir(exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64m", "tmpfs", MOUNT],
                          capture_output=True, text=True)  # fmt: skip
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        run_dir = mount / "run"
        proc = popen(str(CONFIG), "--run-dir", str(run_dir), *TINY, *LONG, cwd=tmp_path)
        wait_for(lambda: len(checkpoints(run_dir)) >= 2)
        filler = mount / "filler"
        with open(filler, "wb") as f:  # fill the disk
            while True:
                try:
                    f.write(b"\0" * 65536)
                    f.flush()
                except OSError:
                    break
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 2, stderr
        assert "No space left on device" in stderr.strip().splitlines()[-1]
        filler.unlink()
        check_resumes_and_evaluates(run_dir)
        assert not list(run_dir.rglob(".*tmp-*"))
    finally:
        subprocess.run(["umount", "-l", MOUNT], capture_output=True)


class Marker:
    """Unpickling it runs a shell command: what a crafted file in a run directory could do."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (os.system, (f"touch {self.path}",))


def crafted_run(tmp_path: Path, marker: Path) -> Path:
    """A run directory of the older format whose model.zip and vecnormalize.pkl would run a
    command when unpickled (SB3 cloudpickles fields of model.zip's data)."""
    run_dir = tmp_path / "crafted"
    run_dir.mkdir()
    (run_dir / "config.yaml").write_text(yaml.safe_dump({"env_id": "cpg_env/Swimmer-v0"}))
    payload = base64.b64encode(pickle.dumps(Marker(marker))).decode()
    data = {"policy_class": {":type:": "<class 'abc.ABCMeta'>", ":serialized:": payload}}
    with zipfile.ZipFile(run_dir / "model.zip", "w") as archive:
        archive.writestr("data", json.dumps(data))
    (run_dir / "vecnormalize.pkl").write_bytes(pickle.dumps(Marker(marker)))
    return run_dir


@pytest.mark.slow
def test_crafted_pickles_are_not_loaded_without_trust_pickle(tmp_path):
    marker = tmp_path / "marker"
    run_dir = crafted_run(tmp_path, marker)
    for args in (["-m", "agents.evaluate", str(run_dir), "--episodes", "1"],
                 ["train.py", "--resume", str(run_dir), "--no-progress"]):  # fmt: skip
        done = run(*args, cwd=tmp_path)
        assert done.returncode == 2 and "Traceback" not in done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "--trust-pickle" in lines[0], done.stderr
        assert "pickles, which can run any code" in lines[0]
        assert not marker.exists()
    # the negative control: trusted, the same file does run its command
    run("-m", "agents.evaluate", str(run_dir), "--trust-pickle", cwd=tmp_path)
    assert marker.exists()


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("faults") / "run"
    done = run("train.py", str(CONFIG), "--run-dir", str(run_dir), *TINY,
               "--total-timesteps", "1024", cwd=run_dir.parent)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return run_dir


def copy_run(run_dir: Path, tmp_path: Path) -> Path:
    import shutil

    return Path(shutil.copytree(run_dir, tmp_path / "run"))


def damage(path: Path, how: str) -> None:
    data = path.read_bytes()
    path.write_bytes(b"" if how == "empty" else data[: len(data) // 2])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["policy.pt", "vecnormalize.npz", "manifest.json"])
@pytest.mark.parametrize("how", ["empty", "truncated"])
def test_a_damaged_model_falls_back_to_the_latest_checkpoint(trained, name, how, tmp_path):
    run_dir = copy_run(trained, tmp_path)
    damage(run_dir / "model" / name, how)
    done = run("-m", "agents.evaluate", str(run_dir), "--episodes", "1", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    line = [x for x in done.stderr.splitlines() if x.startswith("agents.evaluate: using")]
    assert line[0].startswith("agents.evaluate: using checkpoints/step_000001024/ (1024 steps)")
    assert f"model/{name}" in line[0] and "damaged" in line[0]


@pytest.mark.slow
def test_damaged_files_give_one_line_naming_them(trained, tmp_path):
    run_dir = copy_run(trained, tmp_path)
    damage(run_dir / "best_model" / "policy.pt", "truncated")
    damage(run_dir / "eval" / "evaluations.npz", "truncated")
    for snapshot in [run_dir / "model", *checkpoints(run_dir)]:
        damage(snapshot / "vecnormalize.npz", "empty")
    cases = [
        (["-m", "agents.evaluate", str(run_dir), "--best"], "best_model/policy.pt is damaged"),
        (["-m", "agents.evaluate", str(run_dir)], "model/vecnormalize.npz is damaged"),
        (["train.py", "--resume", str(run_dir)], "model/vecnormalize.npz is damaged"),
    ]
    for args, message in cases:
        done = run(*args, cwd=tmp_path)
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
        assert len(lines) == 1 and message in lines[0], done.stderr
    # with a good model again, the damaged evaluation log is the one named
    import shutil

    shutil.rmtree(run_dir / "model")
    shutil.copytree(trained / "model", run_dir / "model")
    done = run("train.py", "--resume", str(run_dir), "--total-timesteps", "2048", cwd=tmp_path)
    assert done.returncode == 2 and "eval/evaluations.npz is damaged" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 2  # the "resuming from" line, the error


@pytest.mark.slow
def test_a_crafted_weights_file_is_refused(trained_quick, tmp_path):
    """torch.load(weights_only=True): a policy.pt that would run a command is not loaded,
    even with a manifest that vouches for it."""
    import hashlib

    marker = tmp_path / "marker"
    run_dir = trained_quick
    policy = pickle.dumps(Marker(marker), protocol=2)
    manifest = json.loads((run_dir / "model" / "manifest.json").read_text())
    (run_dir / "model" / "policy.pt").write_bytes(policy)
    manifest["files"]["policy.pt"] = {"size": len(policy),
                                      "sha256": hashlib.sha256(policy).hexdigest()}  # fmt: skip
    (run_dir / "model" / "manifest.json").write_text(json.dumps(manifest))
    done = run("-m", "agents.evaluate", str(run_dir), "--episodes", "1", cwd=tmp_path)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert "model/policy.pt cannot be loaded" in done.stderr.strip().splitlines()[-1]
    assert not marker.exists()


@pytest.fixture
def trained_quick(tmp_path) -> Path:
    """A run directory written in process from an untrained model (no training run)."""
    from agents.config import load_config
    from agents.sb3 import checkpoint
    from agents.sb3.envs import make_training_env
    from agents.sb3.model import make_model

    config = load_config(CONFIG, ["ppo.n_steps=64", "ppo.batch_size=64", "n_envs=2"])
    run_dir = tmp_path / "quick"
    run_dir.mkdir()
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config))
    venv = make_training_env(config)
    checkpoint.save(make_model(config, venv), run_dir / "model")
    venv.close()
    return run_dir


@pytest.mark.slow  # builds a model and writes its run directory first
def test_a_diverged_update_stops_the_run_and_keeps_the_last_good_model(trained_quick):
    import torch

    from agents.rundir import load_run_config
    from agents.sb3 import checkpoint
    from agents.sb3.callbacks import RunKeeper, boundary_of, finite_parameters
    from agents.sb3.envs import make_training_env
    from agents.sb3.model import make_model

    config = load_run_config(trained_quick)
    venv = make_training_env(config)
    model = make_model(config, venv)
    checkpoint.restore(model, trained_quick / "model")
    keeper = RunKeeper(config, trained_quick, boundary_of(model))
    keeper.init_callback(model)
    assert finite_parameters(model) and keeper._on_step()
    with torch.no_grad():
        next(model.policy.parameters())[0] = float("nan")
    keeper._on_rollout_start()
    assert keeper.diverged_at == 0 and not keeper._on_step()
    keeper.save(trained_quick / "model")  # the remembered, good state
    checkpoint.restore(model, trained_quick / "model")
    assert finite_parameters(model)
    venv.close()


def test_sigterm_asks_to_stop_and_signals_wait_for_a_save():
    from agents.interrupt import StopRequest, deferred_signals

    inherited = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with StopRequest((signal.SIGINT, signal.SIGTERM)) as stop:
            with deferred_signals():  # a save: the signal waits for its end
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.01)
                assert not stop.requested
            time.sleep(0.01)
            assert stop.requested and stop.signum == signal.SIGTERM
            # the first one put the previous handlers back: a second Ctrl-C interrupts, but
            # only once the save under way is complete
            with pytest.raises(KeyboardInterrupt), deferred_signals():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.01)
                saved = True
            assert saved
    finally:
        for signum, handler in inherited.items():
            signal.signal(signum, handler)
