"""One writer per checkpoint: a second trainer on a checkpoint that a running one holds refuses to start, naming
the lock file and the holder's PID; a lock file left by a dead holder is taken; a stage dies with its parent
(``dvc`` killed) and its SIGTERM releases the lock."""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rnr.config import load_params
from rnr.data.store import load_split
from rnr.errors import DataError
from rnr.model import Variant
from rnr.training.autoencoder import train_autoencoder
from rnr.training.checkpoint import checkpoint_lock
from tests.reliability.tiny_project import make_project, run_stage, stage_cmd, stage_env, tiny_frames

CKPT = Path("checkpoints/autoencoder/true_false.ckpt")
LOCK = Path("checkpoints/autoencoder/true_false.ckpt.lock")
MODEL = Path("models/autoencoder/true_false.pt")
LONG = {"train_autoencoder": {"steps": 100_000, "checkpoint_every": 50}}  # runs until it is stopped

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="flock and PR_SET_PDEATHSIG: Linux")


def _wait_for(path: Path, proc: subprocess.Popen, timeout: float = 60) -> None:
    t0 = time.monotonic()
    while not (path.exists() and path.read_text().strip()):
        assert proc.poll() is None, f"the run ended before writing {path}: {proc.communicate()}"
        assert time.monotonic() - t0 < timeout, f"no {path} after {timeout} s"
        time.sleep(0.01)


def _alive(pid: int) -> bool:
    """A process that has not ended (a zombie waiting for its reaper has ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def _dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def test_a_second_trainer_is_refused_while_the_first_holds_the_checkpoint(tmp_path):
    project = make_project(tmp_path / "p", {"train": [tiny_frames(11)]}, LONG)
    first = subprocess.Popen(stage_cmd("train_autoencoder", "true", "false"), cwd=project, env=stage_env(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for(project / LOCK, first)
        assert (project / LOCK).read_text().split()[0] == str(first.pid)
        second = run_stage(project, "train_autoencoder", "true", "false")
        assert second.returncode == 2, second.stdout + second.stderr
        assert f"{LOCK}: held by process {first.pid} on " in second.stderr
        assert "resuming" not in second.stdout and not (project / MODEL).exists()
        assert first.poll() is None  # the first goes on
        # SIGTERM ends it cleanly: the lock file is removed, no temporary file is left
        first.send_signal(signal.SIGTERM)
        assert first.wait(timeout=30) == -signal.SIGTERM
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert not (project / LOCK).exists()
    assert not [p.name for p in (project / CKPT).parent.iterdir() if p.name.endswith(".tmp")]


def test_a_held_lock_is_refused_in_process_and_a_stale_lock_file_is_taken(tmp_path):
    project = make_project(tmp_path / "p", {"train": [tiny_frames(11)]})
    cfg = load_params(project / "params.yaml")
    scenes = load_split(project / "data/resized", "train")
    variant = Variant(True, False)
    with checkpoint_lock(project / CKPT) as lock:  # this process holds it, on another open file
        assert lock == project / LOCK and lock.read_text().split()[0] == str(os.getpid())
        with pytest.raises(DataError, match=rf"true_false\.ckpt\.lock: held by process {os.getpid()} "):
            train_autoencoder(cfg, variant, scenes, project / MODEL, project / CKPT, stop_after=1)
    assert not (project / LOCK).exists() and not (project / CKPT).exists()

    dead = _dead_pid()
    (project / LOCK).write_text(f"{dead} somehost\n")  # left by a holder killed with SIGKILL
    done = run_stage(project, "train_autoencoder", "true", "false")
    assert done.returncode == 0, done.stderr
    assert (project / MODEL).exists() and not (project / LOCK).exists()


def test_a_stage_dies_with_its_parent(tmp_path):
    """``dvc`` killed with SIGKILL (here the ``sh`` that started the stage): the stage gets SIGTERM
    (PR_SET_PDEATHSIG) and ends, releasing its checkpoint, instead of training on beside the next run."""
    project = make_project(tmp_path / "p", {"train": [tiny_frames(11)]}, LONG)
    cmd = shlex.join(stage_cmd("train_autoencoder", "true", "false"))
    parent = subprocess.Popen(["sh", "-c", f"{cmd} >stage.out 2>stage.err & echo $!; wait"], cwd=project,
                              env=stage_env(), stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    try:
        _wait_for(project / LOCK, parent)
        assert (project / LOCK).read_text().split()[0] == str(child) and _alive(child)
        parent.kill()
        parent.wait(timeout=10)
        deadline = time.monotonic() + 15
        while _alive(child) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(child), "the stage outlived its parent"
    finally:
        if _alive(child):
            os.kill(child, signal.SIGKILL)
    assert "terminated (SIGTERM)" in (project / "stage.err").read_text()
    assert not (project / LOCK).exists() and not (project / MODEL).exists()
