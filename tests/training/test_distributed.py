"""Data-parallel training: the shares of a step tile it, N shares give the whole step's
gradient, and ``torchrun --nproc_per_node=2`` (gloo, CPU) trains to the result of one process."""

import json

import numpy as np
import pytest
import torch

from rnr.config import ConfigError, from_dict
from rnr.model import RNRMapModel, Variant
from rnr.training.autoencoder import ClipPieces, draw_clip, piece_loss, training_step
from rnr.training.distributed import env_ranks, resolve_device, shard_clips, shard_range
from tests.reliability.tiny_project import TINY_PARAMS, make_project, run_stage, tiny_frames


@pytest.fixture(scope="module")
def scenes():
    return [tiny_frames(11), tiny_frames(12)]


def test_shards_tile_the_step_exactly_once():
    for n, world in ((10, 3), (7, 7), (1024, 4)):
        parts = [shard_range(n, r, world) for r in range(world)]
        assert parts[0][0] == 0 and parts[-1][1] == n
        assert all(a[1] == b[0] for a, b in zip(parts[:-1], parts[1:], strict=True))
        assert max(b - a for a, b in parts) - min(b - a for a, b in parts) <= 1
    for clips, rays, world in ((1, 64, 2), (2, 64, 2), (3, 64, 2), (2, 64, 3), (4, 16, 4)):
        seen = {c: np.zeros(rays, int) for c in range(clips)}
        for r in range(world):
            for c, a, b in shard_clips(clips, rays, r, world):
                seen[c][a:b] += 1
        assert all((v == 1).all() for v in seen.values())
    assert shard_clips(4, 16, 1, 4) == [(1, 0, 16)]  # as many clips as ranks: one whole clip (scene) each
    with pytest.raises(ValueError):
        shard_range(1, 0, 2)


def test_torchrun_environment_and_devices():
    assert env_ranks({}) == (0, 1, 0)
    assert env_ranks({"RANK": "1", "WORLD_SIZE": "2", "LOCAL_RANK": "1"}) == (1, 2, 1)
    with pytest.raises(ConfigError, match="RANK=2, WORLD_SIZE=2"):
        env_ranks({"RANK": "2", "WORLD_SIZE": "2"})
    assert resolve_device("cpu") == torch.device("cpu")
    if not torch.cuda.is_available():
        assert resolve_device("auto") == torch.device("cpu")
        with pytest.raises(ConfigError, match="cuda"):
            resolve_device("cuda")


@pytest.mark.parametrize(("clips", "world"), [(1, 2), (1, 3), (2, 2), (3, 2)])
def test_shares_of_a_step_sum_to_the_whole_step(scenes, clips, world):
    """The reference: the whole step in one piece per clip.  Every rank's pieces (computed here one
    rank after another) must give the same loss and, summed, the same gradient."""
    cfg = from_dict({**TINY_PARAMS, "train_autoencoder": {**TINY_PARAMS["train_autoencoder"],
                                                          "clips_per_step": clips, "colour_retention": 0.0}})
    tcfg = cfg.train_autoencoder
    torch.manual_seed(0)
    model = RNRMapModel(cfg.model, Variant(True, True))

    def grads_of(pieces_per_rank):
        model.zero_grad()
        total = 0.0
        for pieces in pieces_per_rank:
            draws = {c: draw_clip(scenes, tcfg, cfg.model, 3, 5, c) for c, _, _ in pieces}
            preds = ClipPieces(model)(draws, pieces, torch.device("cpu"))
            loss = sum(piece_loss(p, draws[c].rays, a, b, tcfg.depth_weight)[0]
                       for p, (c, a, b) in zip(preds, pieces, strict=True)) / clips
            loss.backward()
            total += float(loss.detach())
        return total, {k: p.grad.clone() for k, p in model.named_parameters()}

    whole_loss, whole = grads_of([[(c, 0, tcfg.rays) for c in range(clips)]])
    shared_loss, shared = grads_of([shard_clips(clips, tcfg.rays, r, world) for r in range(world)])
    assert shared_loss == pytest.approx(whole_loss, rel=1e-5)
    for k in whole:
        torch.testing.assert_close(shared[k], whole[k], rtol=1e-4, atol=1e-6, msg=k)
    if clips == 1:  # one process, one clip: exactly the old single-clip step
        loss, stats = training_step(model, scenes, tcfg, 3, 5)
        assert float(loss.detach()) == stats["loss"] == pytest.approx(whole_loss, rel=1e-6)


def test_torchrun_two_cpu_processes_train_like_one(tmp_path, scenes):
    """The real stage under torchrun (gloo): 2 processes share each step's 3 clips (rank 0: clip 0 and
    half of clip 1's rays, rank 1: the other half and clip 2) and end where 1 process ends, up to float
    summation order."""
    clips = 3
    params = {"train_autoencoder": {"steps": 6, "checkpoint_every": 6, "clips_per_step": clips}}
    runs = {}
    for nproc in (1, 2):
        project = make_project(tmp_path / f"p{nproc}", {"train": scenes}, params)
        result = run_stage(project, "train_autoencoder", "true", "true", nproc=nproc)
        assert result.returncode == 0, result.stdout + result.stderr
        assert result.stdout.count("train_autoencoder: RNR-Map++") == 1  # rank 0 alone reports
        runs[nproc] = (json.loads((project / "reports/stages/train_autoencoder_true_true.json").read_text()),
                       torch.load(project / "models/autoencoder/true_true.pt", weights_only=True)["state"])
    (m1, w1), (m2, w2) = runs[1], runs[2]
    assert (m1["processes"], m2["processes"]) == (1, 2) and m1["steps"] == m2["steps"] == 6
    assert m2["final_loss"] == pytest.approx(m1["final_loss"], rel=1e-4)
    for k in w1:
        torch.testing.assert_close(w2[k], w1[k], rtol=1e-3, atol=1e-5, msg=k)


def test_torchrun_two_cpu_processes_train_the_localizer_like_one(tmp_path, scenes):
    """``train_localizer`` under torchrun (gloo): 2 processes take 2 of each step's 4 queries each and end
    where 1 process ends, up to float summation order; rank 0 alone writes and reports."""
    import shutil

    params = {"localizer": {"window": 12, "rotations": 8, "feature_dim": 4, "unet_width": 4, "unet_levels": 1,
                            "head_width": 2},
              "train_localizer": {"steps": 6, "batch": 4, "lr": 0.01, "checkpoint_every": 3, "origin_shift_cells": 3,
                                  "query_pool": 0, "eval_queries": 2, "warmup_steps": 1, "validate_every": 0}}
    base = make_project(tmp_path / "base", {"train": scenes}, params)
    result = run_stage(base, "train_autoencoder", "true", "true")
    assert result.returncode == 0, result.stdout + result.stderr
    runs = {}
    for nproc in (1, 2):
        project = shutil.copytree(base, tmp_path / f"p{nproc}")
        result = run_stage(project, "train_localizer", "proposed", nproc=nproc)
        assert result.returncode == 0, result.stdout + result.stderr
        assert result.stdout.count("train_localizer: proposed") == 1  # rank 0 alone reports
        runs[nproc] = (json.loads((project / "reports/stages/train_localizer_proposed.json").read_text()),
                       torch.load(project / "models/localizer/proposed.pt", weights_only=True)["state"])
    (m1, w1), (m2, w2) = runs[1], runs[2]
    assert (m1["processes"], m2["processes"]) == (1, 2) and m1["steps"] == m2["steps"] == 6
    assert m1["skipped_queries"] == m2["skipped_queries"]
    assert m2["first_loss"] == pytest.approx(m1["first_loss"], rel=1e-5)
    assert m2["final_loss"] == pytest.approx(m1["final_loss"], rel=1e-4)
    assert m2["heldout_top1_1m"] == m1["heldout_top1_1m"]
    for k in w1:
        torch.testing.assert_close(w2[k], w1[k], rtol=1e-3, atol=1e-5, msg=k)
    assert m1["final_loss"] != m1["first_loss"]  # it trained


def test_steps_from_lazily_read_scenes_equal_steps_from_a_list(tmp_path, scenes):
    """``runtime.scene_cache``: a LazyScenes holding one scene at a time gives the very same steps."""
    from rnr.data.store import LazyScenes, save_scene

    paths = [tmp_path / f"{s.name}.npz" for s in scenes]
    for s, p in zip(scenes, paths, strict=True):
        save_scene(p, s)
    cfg = from_dict(TINY_PARAMS)
    lazy = LazyScenes(paths, cache=1)
    for step in range(4):
        torch.manual_seed(0)
        a, _ = training_step(RNRMapModel(cfg.model, Variant(True, True)), scenes, cfg.train_autoencoder, 3, step)
        torch.manual_seed(0)
        b, _ = training_step(RNRMapModel(cfg.model, Variant(True, True)), lazy, cfg.train_autoencoder, 3, step)
        assert torch.equal(a, b)
    assert lazy.loads >= 1 and len(lazy._loaded) == 1
