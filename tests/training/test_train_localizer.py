"""Localizer training on a tiny generated scene: resumable, deterministic, it learns, targets are right."""

import dataclasses
import math

import numpy as np
import pytest
import torch

from rnr.config import ConfigError, from_dict
from rnr.data.store import SceneFrames
from rnr.errors import DataError
from rnr.localization.net import load_localization_net
from rnr.localization.pose import planar_pose
from rnr.mapping import MapEncoder
from rnr.training.localizer import (
    method_variant,
    pose_target,
    prepare_scene,
    rotated_scene,
    shift_map,
    train_localizer,
    world_yaw,
)
from tests.conftest import tiny_room

TINY = {
    "model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 4, "pe_bands": 2}},
    "localizer": {"window": 12, "rotations": 8, "feature_dim": 4, "unet_width": 4, "unet_levels": 1, "head_width": 2},
    "train_localizer": {"steps": 12, "batch": 4, "lr": 0.01, "checkpoint_every": 4, "origin_shift_cells": 3,
                        "query_pool": 0, "eval_queries": 3, "warmup_steps": 2, "validate_every": 4},
}


@pytest.fixture(scope="module")
def tiny_scene() -> SceneFrames:
    """Twenty noise-free frames of a generated room at 40 x 30 pixels, f = 32."""
    return tiny_room(20, 0.5)


def _encoder(cfg, method):
    variant, _ = method_variant(cfg, method)
    torch.manual_seed(1)
    return MapEncoder(cfg.model.encoder, weight=variant.weight, pe=variant.pe)


def test_killed_run_resumes_to_the_same_result_and_learns(tiny_scene, tmp_path):
    cfg = from_dict(TINY)
    enc = _encoder(cfg, "proposed")
    full = train_localizer(cfg, "proposed", [tiny_scene], enc, tmp_path / "a.pt", tmp_path / "a.ckpt")
    train_localizer(cfg, "proposed", [tiny_scene], enc, tmp_path / "b.pt", tmp_path / "b.ckpt", stop_after=6)
    assert not (tmp_path / "b.pt").exists()
    resumed = train_localizer(cfg, "proposed", [tiny_scene], enc, tmp_path / "b.pt", tmp_path / "b.ckpt")
    assert [h["loss"] for h in resumed["history"]] == [h["loss"] for h in full["history"]]
    assert resumed["history"] == full["history"]  # learning rates, clipped norms and validations too
    lrs = [h["lr"] for h in full["history"]]
    assert lrs[0] == pytest.approx(0.005) and lrs[1] == pytest.approx(0.01) and lrs[-1] == pytest.approx(0.0005)
    validated = [h["step"] for h in full["history"] if "heldout_top1_1m" in h]
    assert validated == [3, 7]  # every 4 steps, the last one left to the final evaluation
    a = torch.load(tmp_path / "a.pt", weights_only=True)["state"]
    b = torch.load(tmp_path / "b.pt", weights_only=True)["state"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert full["final_loss"] < full["first_loss"]
    assert full["rotation"] == "weighted" and full["variant"] == "true_true" and full["heldout_queries"] == 3
    net, header = load_localization_net(tmp_path / "a.pt", cfg.localizer)
    assert header["method"] == "proposed" and net.rotation == "weighted"


def test_rnr_map_uses_the_plain_variant_and_refuses_another_encoder(tiny_scene, tmp_path):
    cfg = from_dict(TINY)
    assert method_variant(cfg, "rnr_map")[0].tag == "false_false" and method_variant(cfg, "rnr_map")[1] == "plain"
    with pytest.raises(ValueError, match="false_false"):
        train_localizer(cfg, "rnr_map", [tiny_scene], _encoder(cfg, "proposed"), tmp_path / "m.pt", tmp_path / "c")
    with pytest.raises(ValueError, match="method"):
        method_variant(cfg, "loc_nerf")
    short = dataclasses.replace(cfg, train_localizer=dataclasses.replace(cfg.train_localizer, steps=2))
    out = train_localizer(short, "rnr_map", [tiny_scene], _encoder(cfg, "rnr_map"), tmp_path / "m.pt",
                          tmp_path / "m.ckpt")
    assert out["rotation"] == "plain" and (tmp_path / "m.pt").exists()
    other = dataclasses.replace(short.localizer, feature_dim=3)
    with pytest.raises(DataError, match="feature_dim"):
        load_localization_net(tmp_path / "m.pt", other)


def test_proposed_rotation_switch_trains_the_proposed_encoder_with_plain_rotation(tiny_scene, tmp_path):
    cfg = from_dict(TINY)
    assert method_variant(cfg, "proposed") == (method_variant(cfg, "proposed")[0], "weighted")
    plain = dataclasses.replace(cfg, train_localizer=dataclasses.replace(cfg.train_localizer, steps=2),
                                localizer=dataclasses.replace(cfg.localizer, proposed_rotation="plain"))
    variant, rotation = method_variant(plain, "proposed")
    assert (variant.tag, rotation) == ("true_true", "plain")
    assert method_variant(plain, "rnr_map")[1] == "plain"
    out = train_localizer(plain, "proposed", [tiny_scene], _encoder(cfg, "proposed"), tmp_path / "p.pt",
                          tmp_path / "p.ckpt")
    assert out["rotation"] == "plain" and out["variant"] == "true_true"
    net, header = load_localization_net(tmp_path / "p.pt", plain.localizer)
    assert net.rotation == "plain" and header["rotation"] == "plain"
    with pytest.raises(ConfigError, match="localizer.proposed_rotation"):
        from_dict(TINY | {"localizer": TINY.get("localizer", {}) | {"proposed_rotation": "diagonal"}})


def test_target_is_a_gaussian_over_cells_and_linear_between_yaw_bins():
    R, U, V = 8, 10, 12
    xya = np.array([[1.3, 0.6, 2 * math.pi / R * 2.25]])
    t = pose_target(xya, (0.0, 0.0), 0.25, (R, U, V), 0.0)[0]
    assert float(t.sum()) == pytest.approx(1.0)
    assert float(t[2, 5, 2]) == pytest.approx(0.75) and float(t[3, 5, 2]) == pytest.approx(0.25)
    g = pose_target(xya, (0.0, 0.0), 0.25, (R, U, V), 1.0)[0].sum(0)
    u, v = np.unravel_index(int(g.argmax()), g.shape)
    assert (u, v) == (5, 2)


def test_shifting_the_map_equals_moving_the_grid_origin():
    M = torch.arange(2 * 6 * 6, dtype=torch.float32).view(2, 6, 6)
    N = torch.ones(6, 6)
    M2, N2 = shift_map(M, N, 2, -1)  # origin moved +2 cells in x, -1 in y: cell (u, v) is old (u + 2, v - 1)
    assert torch.equal(M2[:, 0, 1], M[:, 2, 0]) and torch.equal(M2[:, 3, 5], M[:, 5, 4])
    assert float(N2[4:].sum()) == 0 and float(N2[:, 0].sum()) == 0 and float(N2.sum()) == 20


def _cell_centres(N: torch.Tensor, origin: tuple[float, float], s: float) -> tuple[np.ndarray, np.ndarray]:
    iu, iv = np.nonzero(N.numpy() > 0)
    return np.stack([origin[0] + (iu + 0.5) * s, origin[1] + (iv + 0.5) * s], 1), np.stack([iu, iv], 1)


@pytest.mark.parametrize("method", ["rnr_map", "proposed"])
def test_a_rotated_key_map_is_the_scene_registered_in_the_turned_world(tiny_scene, method):
    cfg = from_dict(TINY)
    enc = _encoder(cfg, method).eval()
    base = prepare_scene(enc, tiny_scene, cfg, np.random.default_rng(0))
    theta = math.pi / 2  # whole cells map onto whole cells, so cell by cell comparable
    turned = rotated_scene(enc, tiny_scene, base, theta, cfg.model.map)
    s = base.cell_size
    centres, cells = _cell_centres(base.key_N, base.origin_xy, s)
    c, sn = math.cos(theta), math.sin(theta)
    moved = centres @ np.array([[c, sn], [-sn, c]])  # R @ p for each row
    idx = np.floor((moved - np.asarray(turned.origin_xy)) / s).astype(int)
    assert float(turned.key_N.sum()) == pytest.approx(float(base.key_N.sum()), rel=1e-5)
    assert torch.allclose(turned.key_N[idx[:, 0], idx[:, 1]], base.key_N[cells[:, 0], cells[:, 1]], atol=1e-5)
    same_latents = torch.allclose(turned.key_M[:, idx[:, 0], idx[:, 1]], base.key_M[:, cells[:, 0], cells[:, 1]],
                                  atol=1e-5)
    assert same_latents == (method == "rnr_map")  # the positional encoding sees the turned in-cell positions
    assert base.query_M is turned.query_M  # egocentric queries are shared
    truth = planar_pose(world_yaw(theta)[None] @ tiny_scene.poses)
    assert np.allclose(turned.query_xya[:, :2], truth[np.isin(planar_pose(tiny_scene.poses)[:, 0],
                                                                base.query_xya[:, 0])][:, :2])
    dyaw = np.angle(np.exp(1j * (turned.query_xya[:, 2] - base.query_xya[:, 2])))
    assert np.allclose(dyaw, theta)


def test_training_on_turned_key_maps_runs_resumes_and_learns(tiny_scene, tmp_path):
    cfg = from_dict({**TINY, "train_localizer": {**TINY["train_localizer"], "key_rotations": 3}})
    enc = _encoder(cfg, "proposed")
    full = train_localizer(cfg, "proposed", [tiny_scene], enc, tmp_path / "a.pt", tmp_path / "a.ckpt")
    train_localizer(cfg, "proposed", [tiny_scene], enc, tmp_path / "b.pt", tmp_path / "b.ckpt", stop_after=5)
    resumed = train_localizer(cfg, "proposed", [tiny_scene], enc, tmp_path / "b.pt", tmp_path / "b.ckpt")
    assert resumed["history"] == full["history"]
    as_recorded = {**TINY, "train_localizer": {**TINY["train_localizer"], "key_rotations": 1}}
    plain = train_localizer(from_dict(as_recorded), "proposed", [tiny_scene], enc, tmp_path / "c.pt",
                            tmp_path / "c.ckpt")
    assert [h["loss"] for h in plain["history"]] != [h["loss"] for h in full["history"]]
    assert full["heldout_queries"] == 3  # evaluated on the scene as recorded only
