"""RNR-Map's optimisation-based tracking on the fitted synthetic scene."""

import dataclasses
import math

import numpy as np
import pytest

from rnr.baselines.optim_tracking import OptimTracking
from rnr.config import OptimConfig
from rnr.localization.pose import angle_error_deg, apply_delta, body_delta

OFFSET = np.array([0.3 * math.cos(0.7), 0.3 * math.sin(0.7), math.radians(10)])


def test_converges_from_offset_start(fitted_scene):
    fs = fitted_scene
    loc = OptimTracking(OptimConfig(), fs.render_map, fs.K, fs.tilts[0], seed=0)
    loc.reset(fs.xya[0] + OFFSET)
    errors = []
    frames = list(range(12))
    for k, i in enumerate(frames):
        delta = None if k == 0 else body_delta(fs.xya[frames[k - 1]], fs.xya[i])
        est = loc.step(fs.rgb[i], fs.depth[i], delta, fs.tilts[i])
        truth = fs.xya[i]
        errors.append((math.hypot(est.x - truth[0], est.y - truth[1]), float(angle_error_deg(est.yaw, truth[2]))))
    errors = np.array(errors)
    assert errors[-3:, 0].max() < 0.15, errors  # the 0.3 m error more than halved
    assert errors[-3:, 1].max() < 5.0, errors


def test_keeps_lowest_loss_pose(fitted_scene):
    """With one iteration the only evaluated pose is the odometry-propagated one: it is returned unchanged."""
    fs = fitted_scene
    loc = OptimTracking(dataclasses.replace(OptimConfig(), iterations=1), fs.render_map, fs.K, fs.tilts[0])
    start = fs.xya[0] + OFFSET
    loc.reset(start)
    delta = np.array([0.1, 0.02, 0.05])
    est = loc.step(fs.rgb[1], fs.depth[1], delta, fs.tilts[1])
    np.testing.assert_allclose(est.xya, apply_delta(start, delta), atol=1e-12)


def test_needs_start_pose_and_finite_odometry(fitted_scene):
    fs = fitted_scene
    loc = OptimTracking(OptimConfig(), fs.render_map, fs.K, fs.tilts[0])
    with pytest.raises(ValueError, match="start pose"):
        loc.step(fs.rgb[0], fs.depth[0], None, fs.tilts[0])
    loc.reset(fs.xya[0])
    with pytest.raises(ValueError, match="not finite"):
        loc.step(fs.rgb[0], fs.depth[0], np.array([np.inf, 0.0, 0.0]), fs.tilts[0])
