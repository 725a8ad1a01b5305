"""Temporary files of atomic writes: named after their writer (``.<name>.<pid>-<random>.tmp``), removed when a
write fails (a stage's SIGTERM included), and those of a SIGKILLed writer removed by the next write into their
folder; a live writer's are never touched."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import yaml

from rnr.io.atomic import atomic_dir, atomic_write_bytes, remove_stale_temps
from tests.reliability.tiny_project import TINY_PARAMS, stage_env

# Opens the atomic file, writes part of it, says so and waits to be killed.
_HALF_WRITER = """
import sys, time
from rnr.io.atomic import atomic_open
with atomic_open(sys.argv[1]) as fh:
    fh.write(b"n" * 100_000)
    fh.flush()
    print("half", flush=True)
    time.sleep(60)
"""

# The same inside a stage's run_stage: SIGTERM unwinds the write (and the process still dies of SIGTERM).
_HALF_WRITING_STAGE = """
import sys, time
from rnr.io.atomic import atomic_open
from stages._common import run_stage

def body(cfg):
    with atomic_open(sys.argv[1]) as fh:
        fh.write(b"n" * 100_000)
        fh.flush()
        print("half", flush=True)
        time.sleep(60)
    return "done"

run_stage("half_writer", body, argv=[])
"""


def _child(code: str, target: Path, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", code, str(target)], cwd=cwd, env=stage_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _others(target: Path) -> list[str]:
    return sorted(p.name for p in target.parent.iterdir() if p != target)


def test_a_sigkilled_writers_temp_file_is_removed_by_the_next_write(tmp_path):
    target = tmp_path / "out" / "model.pt"
    target.parent.mkdir()
    target.write_bytes(b"old")
    proc = _child(_HALF_WRITER, target, tmp_path)
    assert proc.stdout.readline().strip() == "half"
    (temp,) = _others(target)
    assert temp.startswith(f".model.pt.{proc.pid}-") and temp.endswith(".tmp")
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert _others(target) == [temp] and target.read_bytes() == b"old"  # SIGKILL: nothing could clean up

    live = f".model.pt.{os.getpid()}-abcdefgh.tmp"  # a live writer's (this process): kept
    old_form = ".model.pt.x1y2z3w4.tmp"  # the previous naming names no writer: kept
    for name in (live, old_form):
        (target.parent / name).write_bytes(b"x")
    (target.parent / "notes.txt").write_bytes(b"mine")
    atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"new"
    assert _others(target) == sorted([live, old_form, "notes.txt"])


def test_a_sigkilled_writers_temp_folder_is_removed_and_a_sweep_is_once_per_folder(tmp_path):
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = tmp_path / f".bag.{dead.pid}-q1w2e3r4.tmp"
    (stale / "sub").mkdir(parents=True)
    (stale / "sub" / "f").write_bytes(b"x")
    with atomic_dir(tmp_path / "bag") as tmp:
        assert Path(tmp).name.startswith(f".bag.{os.getpid()}-")
        (Path(tmp) / "f").write_bytes(b"y")
    assert not stale.exists() and (tmp_path / "bag" / "f").read_bytes() == b"y"
    again = tmp_path / f".other.{dead.pid}-a1b2c3d4.tmp"
    again.write_bytes(b"x")
    assert remove_stale_temps(tmp_path) == []  # swept already by this process
    assert remove_stale_temps(tmp_path, force=True) == [again] and not again.exists()


def test_sigterm_in_a_stage_removes_the_temp_file_of_its_write(tmp_path):
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(TINY_PARAMS))
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    proc = _child(_HALF_WRITING_STAGE, target, tmp_path)
    assert proc.stdout.readline().strip() == "half"
    assert len(_others(target)) == 2  # params.yaml and the temp file
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGTERM
    assert "half_writer: terminated (SIGTERM)" in err
    assert _others(target) == ["params.yaml"] and target.read_bytes() == b"old"
