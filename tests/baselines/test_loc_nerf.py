"""Loc-NeRF on the fitted synthetic scene: weights prefer the true pose; it converges from an offset start."""

import dataclasses
import math

import numpy as np
import pytest
import torch

from rnr.baselines.loc_nerf import LocNerf
from rnr.config import LocNerfConfig
from rnr.localization.pose import angle_error_deg, body_delta

OFFSET = np.array([0.3 * math.cos(0.7), 0.3 * math.sin(0.7), math.radians(10)])  # 0.3 m and 10 degrees off


def small_cfg(**kw):
    return dataclasses.replace(LocNerfConfig(), **{"max_particles": 200, "min_particles": 100, "downsample": 2, **kw})


def track(loc, fs, frames, start):
    loc.reset(start)
    errors = []
    for k, i in enumerate(frames):
        delta = None if k == 0 else body_delta(fs.xya[frames[k - 1]], fs.xya[i])
        est = loc.step(fs.rgb[i], fs.depth[i], delta, fs.tilts[i])
        truth = fs.xya[i]
        errors.append((math.hypot(est.x - truth[0], est.y - truth[1]), float(angle_error_deg(est.yaw, truth[2]))))
    return np.array(errors), est


def test_weights_prefer_true_pose(fitted_scene):
    fs = fitted_scene
    loc = LocNerf(small_cfg(batch_pixels=128), fs.render_map, fs.K, fs.tilts[0], seed=0)
    for i in (0, 6, 12):
        poses = torch.tensor(np.array([fs.xya[i], fs.xya[i] + OFFSET, fs.xya[i] - OFFSET,
                                       fs.xya[i] + np.array([0.0, 0.3, 0.0])]))
        log_w = loc.particle_log_weights(fs.rgb[i], poses, fs.tilts[i])
        assert int(torch.argmax(log_w)) == 0, (i, log_w.tolist())


def test_converges_from_offset_start(fitted_scene):
    fs = fitted_scene
    loc = LocNerf(small_cfg(), fs.render_map, fs.K, fs.tilts[0], seed=0)
    errors, est = track(loc, fs, list(range(12)), fs.xya[0] + OFFSET)
    assert errors[-3:, 0].max() < 0.15, errors  # the 0.3 m error more than halved
    assert errors[-3:, 1].max() < 5.0, errors
    assert est.covariance.shape == (3, 3) and est.ms > 0


def test_seeded_determinism(fitted_scene):
    fs = fitted_scene
    runs = [track(LocNerf(small_cfg(max_particles=40), fs.render_map, fs.K, fs.tilts[0], seed=5), fs, [0, 1, 2],
                  fs.xya[0] + OFFSET)[0] for _ in range(2)]
    assert np.array_equal(runs[0], runs[1])


def test_global_initialisation_over_free_space(fitted_scene):
    fs = fitted_scene
    U, V = fs.render_map.latents.shape[1:]
    free = torch.zeros(U, V, dtype=torch.bool)
    free[5:9, 10:13] = True  # 12 cells = 0.75 m^2
    loc = LocNerf(small_cfg(particles_per_m2=20.0), fs.render_map, fs.K, fs.tilts[0], free_space=free, seed=1)
    assert loc.particles.shape[0] == 15  # min(200, 20 * 0.75)
    cells = torch.floor((loc.particles[:, :2] - torch.tensor(fs.render_map.origin_xy, dtype=torch.float64)) / 0.25)
    assert bool(free[cells[:, 0].long(), cells[:, 1].long()].all())
    assert bool((loc.particles[:, 2].abs() <= math.pi).all())
    big = LocNerf(small_cfg(max_particles=30), fs.render_map, fs.K, fs.tilts[0], seed=1)  # all observed cells
    assert big.particles.shape[0] == 30
    listed = LocNerf(small_cfg(), fs.render_map, fs.K, fs.tilts[0], seed=1,
                     free_space=np.array([[2.0, 2.0], [2.1, 2.05], [3.0, 2.0]]))
    assert listed.free.sum() == 2 and listed.particles.shape[0] == round(20.0 * 2 * 0.0625)


def test_particle_cut_and_annealing(fitted_scene):
    fs = fitted_scene
    cfg = small_cfg(init_xy_m=0.005, init_yaw_deg=1.0, jitter_particles=0, motion_noise_xy=0.001)
    loc = LocNerf(cfg, fs.render_map, fs.K, fs.tilts[0], seed=2)
    loc.reset(fs.xya[0])
    assert loc.particles.shape[0] == 200 and not loc.cut_done
    loc.step(fs.rgb[0], fs.depth[0], None, fs.tilts[0])
    assert loc.cut_done and loc.particles.shape[0] == 100 and loc.noise_scale == 0.25
    loc.step(fs.rgb[1], fs.depth[1], body_delta(fs.xya[0], fs.xya[1]), fs.tilts[1])
    assert loc.particles.shape[0] == 100  # the cut is one way


def test_bad_odometry_raises(fitted_scene):
    fs = fitted_scene
    loc = LocNerf(small_cfg(max_particles=10), fs.render_map, fs.K, fs.tilts[0], seed=0)
    with pytest.raises(ValueError, match="not finite"):
        loc.step(fs.rgb[0], fs.depth[0], np.array([0.1, np.nan, 0.0]), fs.tilts[0])
