"""RNR-Map w/ Optim. as the navigation baseline runs it: correlation on the first frame, optimisation after."""

import numpy as np
import torch

from rnr.baselines.correlation_optim import CorrelationThenOptim
from rnr.baselines.optim_tracking import OptimTracking
from rnr.config import EncoderConfig, LocalizerConfig, MapConfig, OptimConfig
from rnr.localization.localizer import CorrelationLocalizer
from rnr.localization.net import LocalizationNet
from rnr.localization.pose import body_delta, camera_tilt, planar_pose
from rnr.mapping import GlobalMap, MapEncoder, grid_for_scene, register_frames


def _correlation(fit):
    torch.manual_seed(0)
    cfg = MapConfig(size=48)
    encoder = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=False, pe=False).eval()
    grid = grid_for_scene(fit.poses, cfg)
    gmap = GlobalMap.empty(grid, cfg, 4, weight=False, pe=False)
    rgb = torch.from_numpy(np.asarray(fit.rgb)).permute(0, 3, 1, 2).float() / 255
    with torch.no_grad():
        local = register_frames(encoder, rgb, torch.from_numpy(np.asarray(fit.depth, np.float32)),
                                torch.from_numpy(fit.K).float(), torch.from_numpy(fit.poses).float(), grid, cfg)
    gmap.add(local.S, local.N)
    lc = LocalizerConfig(window=12, rotations=8, feature_dim=4, unet_width=4, unet_levels=2, head_width=2)
    return CorrelationLocalizer(encoder, LocalizationNet(lc, 4, "plain").eval(), gmap, fit.K, lc)


def test_first_frame_by_correlation_then_tracking_by_optimisation(fitted_scene):
    fit = fitted_scene
    tilt = camera_tilt(fit.poses[0])
    optim = OptimTracking(OptimConfig(iterations=3, rays=64), fit.render_map, fit.K, tilt, seed=0)
    loc = CorrelationThenOptim(_correlation(fit), optim, max_depth_m=10.0)
    loc.reset()
    depth = [np.asarray(d, np.float32) for d in fit.depth]
    first = loc.step(fit.rgb[0], depth[0], None, tilt)
    alone = _correlation(fit)
    alone.reset()
    assert np.allclose(first.xya, alone.step(fit.rgb[0], depth[0], None, tilt).xya)  # the correlation estimate
    truth = planar_pose(fit.poses[:2])
    second = loc.step(fit.rgb[1], depth[1], body_delta(truth[0], truth[1]), camera_tilt(fit.poses[1]))
    reference = OptimTracking(OptimConfig(iterations=3, rays=64), fit.render_map, fit.K, tilt, seed=0)
    reference.reset(first.xya)
    expected = reference.step(fit.rgb[1], depth[1], body_delta(truth[0], truth[1]), camera_tilt(fit.poses[1]))
    np.testing.assert_allclose(second.xya, expected.xya, atol=1e-9)  # then optimisation from it
    assert np.isfinite(second.ms) and second.ms > 0


def test_a_known_start_skips_the_correlation_and_no_depth_waits(fitted_scene):
    fit = fitted_scene
    tilt = camera_tilt(fit.poses[0])
    loc = CorrelationThenOptim(_correlation(fit), OptimTracking(OptimConfig(iterations=2, rays=32), fit.render_map,
                                                                fit.K, tilt, seed=0), max_depth_m=10.0)
    loc.reset()
    waiting = loc.step(fit.rgb[0], np.zeros_like(np.asarray(fit.depth[0], np.float32)), None, tilt)
    assert waiting.predict_only and not loc.started
    loc.reset(planar_pose(fit.poses[0]))
    assert loc.started
