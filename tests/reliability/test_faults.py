"""Faults: a training stage killed with SIGKILL resumes to exactly the uninterrupted result, and a
writer killed mid-write leaves the old file (or nothing), never a half-written one."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import torch

from rnr.data.scannet import ExportReader
from tests.reliability.tiny_project import make_project, run_stage, stage_cmd, stage_env, tiny_frames

PARAMS = {"train_autoencoder": {"steps": 30, "checkpoint_every": 3}}
CKPT = Path("checkpoints/autoencoder/true_false.ckpt")
MODEL = Path("models/autoencoder/true_false.pt")
METRICS = Path("reports/stages/train_autoencoder_true_false.json")


def _timeless(metrics: dict) -> dict:
    return {k: v for k, v in metrics.items() if k not in ("seconds", "seconds_per_step")}


def _wait_for(path: Path, proc: subprocess.Popen, timeout: float = 60) -> None:
    t0 = time.monotonic()
    while not path.exists():
        assert proc.poll() is None, f"the run ended before writing {path}: {proc.communicate()}"
        assert time.monotonic() - t0 < timeout, f"no {path} after {timeout} s"
        time.sleep(0.002)


def test_sigkilled_training_stage_resumes_to_the_uninterrupted_result(tmp_path):
    scenes = {"train": [tiny_frames(11)]}
    plain = make_project(tmp_path / "plain", scenes, PARAMS)
    done = run_stage(plain, "train_autoencoder", "true", "false")
    assert done.returncode == 0, done.stderr

    killed = make_project(tmp_path / "killed", scenes, PARAMS)
    proc = subprocess.Popen(stage_cmd("train_autoencoder", "true", "false"), cwd=killed, env=stage_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for(killed / CKPT, proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / MODEL).exists() and not (killed / METRICS).exists()  # killed mid-run
    step = torch.load(killed / CKPT, weights_only=True)["step"]
    assert 3 <= step < 30

    again = run_stage(killed, "train_autoencoder", "true", "false")
    assert again.returncode == 0, again.stderr
    assert "resuming from step" in again.stdout
    assert _timeless(json.loads((killed / METRICS).read_text())) == _timeless(json.loads((plain / METRICS).read_text()))
    a = torch.load(plain / MODEL, weights_only=True)["state"]
    b = torch.load(killed / MODEL, weights_only=True)["state"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    history = [torch.load(p / CKPT, weights_only=True)["history"] for p in (plain, killed)]
    assert history[0] == history[1]


# A writer that opens the atomic file, writes half its payload, says so on stdout and waits to be killed.
_HALF_WRITER = """
import sys, time
from rnr.io.atomic import atomic_open
with atomic_open(sys.argv[1]) as fh:
    fh.write(b"n" * 1_000_000)
    fh.flush()
    print("half", flush=True)
    time.sleep(60)
    fh.write(b"n" * 1_000_000)
"""

# atomic_write_bytes of a large payload, killed whenever the parent gets to it.
_BIG_WRITER = """
import sys
from rnr.io.atomic import atomic_write_bytes
payload = b"n" * 200_000_000
print("writing", flush=True)
atomic_write_bytes(sys.argv[1], payload)
print("done", flush=True)
"""


def _child(code: str, target: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", code, str(target)], env=stage_env(), stdout=subprocess.PIPE,
                            text=True)


def test_writer_killed_mid_write_leaves_the_old_file(tmp_path):
    target = tmp_path / "color" / "0.jpg"
    target.parent.mkdir()
    target.write_bytes(b"old complete file")
    proc = _child(_HALF_WRITER, target)
    assert proc.stdout.readline().strip() == "half"
    temps = [p for p in target.parent.iterdir() if p != target]
    assert len(temps) == 1 and temps[0].stat().st_size == 1_000_000  # the half-written temp file
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert target.read_bytes() == b"old complete file"
    # a killed process cannot clean up: its temp file stays, hidden and named so no reader takes it
    (temp,) = (p for p in target.parent.iterdir() if p != target)
    assert temp.name.startswith(".0.jpg.") and temp.name.endswith(".tmp")


def test_large_atomic_write_killed_is_old_or_complete(tmp_path):
    target = tmp_path / "big.bin"
    proc = _child(_BIG_WRITER, target)
    assert proc.stdout.readline().strip() == "writing"
    deadline = time.monotonic() + 30
    while not any(tmp_path.iterdir()) and time.monotonic() < deadline:  # the temp file appears
        time.sleep(0.001)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert not target.exists() or target.stat().st_size == 200_000_000


def test_a_leftover_temp_file_is_not_read_as_a_frame(tmp_path, fixture_dir):
    """Export readers list frames by exact name (``<i>.jpg``): a killed writer's ``.<i>.jpg.*.tmp`` is ignored."""
    import shutil

    scene = tmp_path / "scene"
    shutil.copytree(fixture_dir / "export" / "scene_sun3d_studyroom", scene)
    for path in scene.rglob("*"):
        path.chmod(0o644 if path.is_file() else 0o755)
    n = len(ExportReader(scene).frame_ids)
    for sub, name in (("color", "7.jpg"), ("depth", "7.png"), ("pose", "7.txt")):
        (scene / sub / f".{name}.x1y2.tmp").write_bytes(b"half")
    (scene / "color" / ".99.jpg.ab12.tmp").write_bytes(b"half")
    reader = ExportReader(scene)
    assert len(reader.frame_ids) == n and 99 not in reader.frame_ids
    assert reader.read_color(7).shape[2] == 3
