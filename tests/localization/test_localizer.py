"""CorrelationLocalizer frame by frame on a tiny generated scene (untrained tiny nets: API behaviour)."""

import math

import numpy as np
import pytest
import torch

from rnr.config import EncoderConfig, LocalizerConfig, MapConfig, ParticleFilterConfig, SyntheticConfig
from rnr.data.synthetic import intrinsics_matrix, make_scene, make_trajectory
from rnr.errors import DataError
from rnr.localization.api import Localizer
from rnr.localization.heatmap import Heatmap
from rnr.localization.localizer import CorrelationLocalizer, load_localizer
from rnr.localization.net import LocalizationNet, save_localizer
from rnr.localization.pose import apply_delta, body_delta, camera_tilt, planar_pose
from rnr.mapping import GlobalMap, MapEncoder, grid_for_scene, register_frames
from rnr.model import Variant

CAM = SyntheticConfig(width=40, height=30, fx=32.0, fy=32.0, cx=19.5, cy=14.5, frames_per_scene=8, max_rooms=1)
LOC = LocalizerConfig(window=12, rotations=8, feature_dim=4, unet_width=4, unet_levels=2, head_width=2)
MAP = MapConfig(size=48)


@pytest.fixture(scope="module")
def world():
    scene = make_scene(CAM, seed=7)
    poses = make_trajectory(scene, CAM, np.random.default_rng(7))
    K = intrinsics_matrix(CAM)
    frames = [scene.render(T, K, CAM.width, CAM.height) for T in poses]
    torch.manual_seed(0)
    encoder = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=True, pe=True).eval()
    grid = grid_for_scene(poses, MAP)
    gmap = GlobalMap.empty(grid, MAP, 4, weight=True, pe=True)
    rgb = torch.from_numpy(np.stack([f[0] for f in frames])).permute(0, 3, 1, 2).float() / 255
    depth = torch.from_numpy(np.stack([f[1] for f in frames]))
    with torch.no_grad():
        local = register_frames(encoder, rgb, depth, torch.from_numpy(K).float(), torch.from_numpy(poses).float(),
                                grid, MAP)
    gmap.add(local.S, local.N)
    net = LocalizationNet(LOC, 4, "weighted")
    return encoder, net, gmap, K, frames, poses


def test_correlation_only_steps_and_dead_reckons_without_depth(world):
    encoder, net, gmap, K, frames, poses = world
    loc = CorrelationLocalizer(encoder, net, gmap, K, LOC, None, seed=0, tilt=camera_tilt(poses[0]))
    assert callable(loc.reset) and callable(loc.step) and Localizer.step.__name__ == "step"
    loc.reset()
    xya = planar_pose(poses)
    est = loc.step(frames[0][0], frames[0][1], None)
    assert np.isfinite(est.xya).all() and est.ms > 0 and not est.predict_only
    assert est.covariance.shape == (3, 3) and np.isfinite(est.covariance).all()
    hm = loc.heatmap(frames[0][0], frames[0][1])
    assert isinstance(hm, Heatmap) and hm.log_prob.shape == (8, 48, 48)
    np.testing.assert_allclose(est.xya, hm.argmax())
    delta = body_delta(xya[0], xya[1])
    blind = loc.step(frames[1][0], np.zeros_like(frames[1][1]), delta)
    assert blind.predict_only
    np.testing.assert_allclose(blind.xya, apply_delta(est.xya, delta), atol=1e-9)
    with pytest.raises(ValueError, match="not finite"):
        loc.step(frames[2][0], frames[2][1], np.array([0.1, math.nan, 0.0]))


def test_particle_filter_track_initialises_predicts_and_updates(world):
    encoder, net, gmap, K, frames, poses = world
    pf = ParticleFilterConfig(particles=200)
    loc = CorrelationLocalizer(encoder, net, gmap, K, LOC, pf, seed=3)
    xya = planar_pose(poses)
    blind = loc.step(frames[0][0], np.zeros_like(frames[0][1]), None, tilt=camera_tilt(poses[0]))
    assert blind.predict_only and not np.isfinite(blind.xya).any()  # nothing to go on yet
    estimates = []
    for i in range(1, 5):
        delta = body_delta(xya[i - 1], xya[i])
        estimates.append(loc.step(frames[i][0], frames[i][1], delta, tilt=camera_tilt(poses[i])))
    assert loc.filter.initialised
    assert all(np.isfinite(e.xya).all() and e.ms > 0 and not e.predict_only for e in estimates)
    blind = loc.step(frames[5][0], np.full_like(frames[5][1], np.nan), body_delta(xya[4], xya[5]),
                     tilt=camera_tilt(poses[5]))
    assert blind.predict_only and np.isfinite(blind.xya).all()
    # a known start: the particles begin around it
    loc.reset(initial=xya[6])
    first = loc.filter.estimate()
    assert np.hypot(*(first.xya[:2] - xya[6, :2])) < 0.1
    with pytest.raises(ValueError, match="tilt"):
        loc.step(frames[6][0], frames[6][1], None)


def test_the_same_seed_gives_the_same_track(world):
    encoder, net, gmap, K, frames, poses = world
    runs = []
    for _ in range(2):
        loc = CorrelationLocalizer(encoder, net, gmap, K, LOC, ParticleFilterConfig(particles=100), seed=5,
                                   tilt=camera_tilt(poses[0]))
        runs.append([loc.step(f[0], f[1], None if i == 0 else np.zeros(3)).xya for i, f in enumerate(frames[:3])])
    np.testing.assert_array_equal(np.array(runs[0]), np.array(runs[1]))


def test_load_localizer_reads_a_saved_net_and_refuses_another_architecture(world, tmp_path):
    encoder, net, gmap, K, frames, poses = world
    save_localizer(tmp_path / "loc.pt", net, "proposed", Variant(True, True), LOC)
    loc = load_localizer(tmp_path / "loc.pt", encoder, gmap, K, LOC, None, tilt=camera_tilt(poses[0]))
    torch.testing.assert_close(loc.heatmap(*frames[0]).log_prob,
                               CorrelationLocalizer(encoder, net, gmap, K, LOC, tilt=camera_tilt(poses[0]))
                               .heatmap(*frames[0]).log_prob)
    import dataclasses
    with pytest.raises(DataError, match="localization.feature_dim"):
        load_localizer(tmp_path / "loc.pt", encoder, gmap, K, dataclasses.replace(LOC, feature_dim=8))
    with pytest.raises(ValueError, match="encoder"):
        CorrelationLocalizer(MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=False, pe=False),
                             net, gmap, K, LOC)


def test_an_odometry_dropout_is_an_update_without_prediction(world):
    encoder, net, gmap, K, frames, poses = world
    loc = CorrelationLocalizer(encoder, net, gmap, K, LOC, ParticleFilterConfig(particles=100, motion_noise_xy=0.05),
                               seed=2, tilt=camera_tilt(poses[0]))
    xya = planar_pose(poses)
    loc.step(frames[0][0], frames[0][1], None)
    loc.step(frames[1][0], frames[1][1], body_delta(xya[0], xya[1]))
    before = loc.filter.particles.clone()
    loc.filter.predict(None)  # a missing odometry message moves no particle
    assert torch.equal(loc.filter.particles, before)
    est = loc.step(frames[2][0], frames[2][1], None)  # the frame still updates the filter
    assert np.isfinite(est.xya).all() and not est.predict_only
    est = loc.step(frames[3][0], frames[3][1], body_delta(xya[2], xya[3]))  # odometry back: tracking goes on
    assert np.isfinite(est.xya).all()


def test_heatmap_covariance_from_marginals_equals_the_reference():
    from rnr.localization.localizer import heatmap_covariance, heatmap_covariance_reference

    g = torch.Generator().manual_seed(0)
    logits = torch.randn(8, 20, 16, generator=g) * 3
    logits[:, :3] = -math.inf  # masked cells
    hm = Heatmap(torch.log_softmax(logits.flatten(), 0).view(8, 20, 16), (-1.0, 2.0), 0.25)
    mean, cov = heatmap_covariance(hm)
    mean_ref, cov_ref = heatmap_covariance_reference(hm)
    np.testing.assert_allclose(mean, mean_ref, atol=1e-12)
    np.testing.assert_allclose(cov, cov_ref, atol=1e-12)
    assert np.allclose(cov, cov.T) and np.linalg.eigvalsh(cov).min() > 0


def test_match_returns_the_heatmap_and_the_log_partition_per_search_entry(world):
    encoder, net, gmap, K, frames, poses = world
    loc = CorrelationLocalizer(encoder, net, gmap, K, LOC, None, seed=0, tilt=camera_tilt(poses[0]))
    rgb, depth = frames[3]
    hm, score = loc.match(rgb, depth)
    assert torch.equal(hm.log_prob, loc.heatmap(rgb, depth).log_prob)
    from rnr.localization.query import query_map

    with torch.no_grad():
        rgb_t = torch.tensor(rgb).permute(2, 0, 1)[None].float() / 255.0
        q = query_map(encoder, rgb_t, torch.tensor(depth)[None], torch.as_tensor(K).float(), [camera_tilt(poses[3])],
                      LOC.window, gmap.cfg)
        logits = net.logits_box(loc.key, q.M, q.N)
        full = net(loc.key, q.M, q.N)[0]
    finite = torch.isfinite(logits)
    expected = float(torch.logsumexp(logits[finite], 0)) - math.log(int(finite.sum()))
    assert score == pytest.approx(expected, abs=1e-5)
    assert torch.equal(hm.log_prob, full.float())
