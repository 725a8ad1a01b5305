"""A tiny project folder for running the real stage scripts in a subprocess: params.yaml with tiny
model sizes and ``data/resized`` holding one small generated scene (40 x 30 pixels, f = 32)."""

from __future__ import annotations

import json
import os
import shlex
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from rnr.data.resize import map_frame_indices
from rnr.data.store import SceneFrames, save_scene
from rnr.data.synthetic import intrinsics_matrix, make_scene, make_trajectory
from tests.conftest import REPO
from tests.dvc_stages import expand

TINY_PARAMS = {
    "data_seed": 0,  # as in the shipped params.yaml: ruamel reads a 0 as its own ScalarInt (a resume once broke on it)
    "device": "cpu",
    "model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 8, "pe_bands": 2},
              "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 8}},
    "train_autoencoder": {"steps": 8, "rays": 64, "clip_frames": 4, "clip_stride": 1, "checkpoint_every": 3},
    "eval_recon": {"lpips": False, "full_stride": 3},
}


def tiny_frames(seed: int = 11, frames: int = 12) -> SceneFrames:
    """Noise-free frames of a generated one-room scene at 40 x 30 pixels."""
    from rnr.config import SyntheticConfig

    cfg = SyntheticConfig(width=40, height=30, fx=32.0, fy=32.0, cx=19.5, cy=14.5, frames_per_scene=frames,
                          max_rooms=1)
    scene = make_scene(cfg, seed=seed)
    poses = make_trajectory(scene, cfg, np.random.default_rng(seed))
    K = intrinsics_matrix(cfg)
    renders = [scene.render(T, K, 40, 30) for T in poses]
    return SceneFrames(
        name=f"tiny{seed}", rgb=np.stack([r[0] for r in renders]),
        depth=np.stack([np.round(r[1] * 1000).astype(np.uint16) for r in renders]), poses=poses, K=K,
        frame_ids=np.arange(len(poses)), map_frames=map_frame_indices(len(poses), 0.25), T_align=np.eye(4))


def deep_update(base: dict, overlay: dict) -> dict:
    out = dict(base)
    for k, v in overlay.items():
        out[k] = deep_update(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def make_project(root: Path, scenes: dict[str, list[SceneFrames]], params: dict | None = None) -> Path:
    """``root`` with params.yaml (TINY_PARAMS updated by ``params``) and data/resized/{index.json, <split>/*.npz}."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "params.yaml").write_text(yaml.safe_dump(deep_update(TINY_PARAMS, params or {})))
    index = {"splits": {}}
    for split, frames in scenes.items():
        for scene in frames:
            save_scene(root / "data/resized" / split / f"{scene.name}.npz", scene)
        index["splits"][split] = {"scenes": [{"name": s.name, "file": f"{s.name}.npz"} for s in frames]}
    (root / "data/resized/index.json").write_text(json.dumps(index))
    return root


def stage_env() -> dict[str, str]:
    """The environment a stage subprocess runs in: this repository importable, two threads at most."""
    return dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
                PYTHONHASHSEED="0")


def dvc_arguments(stage: str, *args: str) -> list[str]:
    """The arguments dvc.yaml's ``cmd`` gives ``stages.<stage>`` in the expansion whose leading arguments are
    ``args`` (``train_autoencoder true false`` -> those and its ``--resized ... --figure ...`` paths)."""
    for entry in expand(REPO / "dvc.yaml"):
        for cmd in entry.cmds:
            words = shlex.split(cmd)
            if words[1:3] == ["-m", f"stages.{stage}"] and words[3:3 + len(args)] == list(args):
                return words[3:]
    raise KeyError(f"dvc.yaml runs no stages.{stage} with arguments {' '.join(args)}")


def stage_cmd(stage: str, *args: str, nproc: int = 1) -> list[str]:
    """The stage as dvc.yaml runs it (``python -m stages.<stage> args --paths ...``), or the same under torchrun
    with ``nproc`` CPU processes."""
    argv = dvc_arguments(stage, *args)
    if nproc == 1:
        return [sys.executable, "-m", f"stages.{stage}", *argv]
    return [sys.executable, "-m", "torch.distributed.run", f"--nproc_per_node={nproc}", "--nnodes=1",
            f"--master_port={free_port()}", "-m", f"stages.{stage}", *argv]


def run_stage(project: Path, stage: str, *args: str, nproc: int = 1,
              timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(stage_cmd(stage, *args, nproc=nproc), cwd=project, env=stage_env(), capture_output=True,
                          text=True, timeout=timeout)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
