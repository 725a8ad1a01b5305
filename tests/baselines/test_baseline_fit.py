"""The fitted scene of conftest.py renders the true pose clearly better than shifted ones (the baselines rely on it)."""

import math

import numpy as np
import torch

from rnr.baselines.rays import pixel_directions, pose_rays

SHIFTS = [(0.3, 0.0, 0.0), (0.0, 0.3, 0.0), (-0.3, 0.0, 0.0), (0.0, -0.3, 0.0), (0.0, 0.0, math.radians(10))]


def test_fit_prefers_true_pose(fitted_scene):
    fs = fitted_scene
    H, W = fs.rgb.shape[1:3]
    dirs_cam, _ = pixel_directions(torch.as_tensor(fs.K), torch.arange(H * W), W)
    ratios = []
    for i in (0, 4, 8, 12):
        poses = torch.tensor(np.array([fs.xya[i]] + [fs.xya[i] + np.array(s) for s in SHIFTS]))
        with torch.no_grad():
            origins, dirs = pose_rays(poses, fs.tilts[i], dirs_cam)
            rgb = fs.render_map.render(origins, dirs)["rgb"].view(len(poses), H * W, 3)
        target = torch.as_tensor(fs.rgb[i]).reshape(-1, 3).float() / 255.0
        mse = ((rgb - target) ** 2).mean(dim=(1, 2))
        ratios.append(float(mse[0] / mse[1:].min()))
        assert ratios[-1] < 0.9, (i, mse.tolist())
    assert np.mean(ratios) < 0.75, ratios
