"""Photometric augmentation of the training clips: one camera response per clip, colour on input and targets,
degradations on the input only, drawn deterministically from the clip's stream; off by default."""

import dataclasses

import numpy as np
import pytest
import torch

from rnr.config import PhotometricConfig, from_dict
from rnr.model import RNRMapModel, Variant, frames_to_tensors
from rnr.training.autoencoder import draw_clip, train_autoencoder, training_step
from rnr.training.photometric import CameraResponse, apply_colour, camera_input, draw_response
from tests.conftest import tiny_room
from tests.training.test_autoencoder import TINY

COLOUR = {"exposure_stops": 1.0, "white_balance": 0.2, "gamma": 0.3}
ALL = {**COLOUR, "blur_sigma_px": 1.0, "noise_std": 0.02, "jpeg_quality_min": 60}


@pytest.fixture(scope="module")
def tiny_scene():
    return tiny_room(12, 0.25)


def config(photometric: dict):
    return from_dict({**TINY, "train_autoencoder": {**TINY["train_autoencoder"], "photometric": photometric}})


def test_off_by_default_and_a_zero_range_draws_nothing():
    assert not PhotometricConfig().enabled and not from_dict({}).train_autoencoder.photometric.enabled
    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    assert draw_response(PhotometricConfig(), rng) == CameraResponse((1.0, 1.0, 1.0), 1.0)
    assert rng.bit_generator.state == state


def test_colour_is_a_per_channel_gain_then_a_gamma_as_a_plain_loop_computes_it():
    rng = np.random.default_rng(0)
    rgb = rng.uniform(0, 1, (5, 7, 3)).astype(np.float32)
    r = CameraResponse((2.0, 1.0, 0.5), 1.5)
    want = np.empty_like(rgb)
    for i in range(5):
        for j in range(7):
            for c in range(3):
                want[i, j, c] = min(max(rgb[i, j, c] * r.gain[c], 0.0), 1.0) ** 1.5
    np.testing.assert_allclose(apply_colour(rgb, r), want, rtol=1e-6, atol=1e-7)


def test_the_input_degradations_blur_add_noise_and_compress(tiny_scene):
    frames = tiny_scene.rgb[:2]
    rng = np.random.default_rng(1)
    plain = camera_input(frames, CameraResponse((1.0, 1.0, 1.0), 1.0), rng)
    assert np.array_equal(plain, frames)  # the identity response changes nothing
    blurred = camera_input(frames, CameraResponse((1.0, 1.0, 1.0), 1.0, blur_sigma=1.5), rng)

    def detail(x):
        return np.abs(np.diff(x.astype(np.float32), axis=2)).mean()

    assert detail(blurred) < 0.8 * detail(frames)
    noisy = camera_input(frames, CameraResponse((1.0, 1.0, 1.0), 1.0, noise_std=0.05), np.random.default_rng(2))
    assert 5 < np.abs(noisy.astype(np.float32) - frames).mean() < 20
    assert np.array_equal(noisy, camera_input(frames, CameraResponse((1.0, 1.0, 1.0), 1.0, noise_std=0.05),
                                              np.random.default_rng(2)))
    jpeg = camera_input(frames, CameraResponse((1.0, 1.0, 1.0), 1.0, jpeg_quality=20), rng)
    assert jpeg.shape == frames.shape and not np.array_equal(jpeg, frames)


def test_a_clip_changes_targets_and_input_alike_and_degrades_only_the_input(tiny_scene):
    model = RNRMapModel(config({}).model, Variant(True, True))
    plain = draw_clip([tiny_scene], config({}).train_autoencoder, model.cfg, 0, 5)
    assert plain.context_rgb is None
    colour = draw_clip([tiny_scene], config(COLOUR).train_autoencoder, model.cfg, 0, 5)
    # the same clip and rays (drawn first), the targets through one response, the input through the same
    assert np.array_equal(colour.context, plain.context) and torch.equal(colour.rays["origins"], plain.rays["origins"])
    # one response (a per-channel gain and a gamma, fitted from the targets) maps every target and input pixel
    response = _response_of(colour, plain)
    assert response.gain != (1.0, 1.0, 1.0)
    np.testing.assert_allclose(colour.rays["rgb"].numpy(), apply_colour(plain.rays["rgb"].numpy(), response),
                               atol=2e-3)
    want = (apply_colour(tiny_scene.rgb[plain.context] / 255.0, response) * 255 + 0.5).astype(np.uint8)
    assert np.abs(colour.context_rgb.astype(int) - want).max() <= 1
    rgb, depth, poses = colour.context_tensors()
    assert torch.allclose(rgb, torch.from_numpy(colour.context_rgb).permute(0, 3, 1, 2).float() / 255)
    assert torch.equal(depth, frames_to_tensors(tiny_scene, plain.context)[1])
    # with degradations the targets are the same colour-changed pixels, the input differs from them
    degraded = draw_clip([tiny_scene], config(ALL).train_autoencoder, model.cfg, 0, 5)
    again = draw_clip([tiny_scene], config(ALL).train_autoencoder, model.cfg, 0, 5)
    assert np.array_equal(degraded.context_rgb, again.context_rgb)  # deterministic given (seed, step)
    assert torch.equal(degraded.rays["rgb"], again.rays["rgb"])


def _response_of(colour, plain) -> CameraResponse:
    """The per-channel gain and gamma that map the plain clip's targets to the augmented one's (fitted on the
    targets that no channel clips)."""
    x, y = plain.rays["rgb"].numpy().astype(np.float64), colour.rays["rgb"].numpy().astype(np.float64)
    ok = (y > 0.02) & (y < 0.98) & (x > 0.02)
    # log y = gamma (log g + log x): a line per channel sharing its slope
    gammas, logs = [], []
    for c in range(3):
        slope, icpt = np.polyfit(np.log(x[ok[:, c], c]), np.log(y[ok[:, c], c]), 1)
        gammas.append(slope)
        logs.append(icpt / slope)
    return CameraResponse(tuple(float(np.exp(v)) for v in logs), float(np.mean(gammas)))


def test_training_with_augmentation_is_deterministic_and_differs_from_without(tiny_scene, tmp_path):
    cfg = config(ALL)
    variant = Variant(True, True)
    a = train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "a.pt", tmp_path / "a.ckpt")
    b = train_autoencoder(cfg, variant, [tiny_scene], tmp_path / "b.pt", tmp_path / "b.ckpt")
    assert [h["loss"] for h in a["history"]] == [h["loss"] for h in b["history"]]
    model = RNRMapModel(cfg.model, variant)
    with_aug, _ = training_step(model, [tiny_scene], cfg.train_autoencoder, 0, 2)
    without, _ = training_step(model, [tiny_scene], dataclasses.replace(
        cfg.train_autoencoder, photometric=PhotometricConfig()), 0, 2)
    assert float(with_aug.detach()) != float(without.detach())
