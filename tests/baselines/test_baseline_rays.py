"""Rays of many planar poses equal the per-pose camera rays; down-sampled intrinsics match the pooled pixels."""

import math

import numpy as np
import torch

from rnr.baselines.rays import downsample_image, pixel_directions, pose_rays
from rnr.localization.pose import CameraTilt, pose_matrix
from rnr.rendering import camera_rays

K = np.array([[36.0, 0.0, 19.9], [0.0, 36.0, 15.2], [0.0, 0.0, 1.0]])


def test_pose_rays_equal_camera_rays():
    tilt = CameraTilt(height=1.3, pitch=-0.08, roll=0.03)
    xya = torch.tensor([[0.5, -1.0, 0.3], [2.0, 1.0, -2.9], [-1.0, 0.2, math.pi - 0.01]], dtype=torch.float64)
    pixels = torch.tensor([0, 17, 403, 1199])
    dirs_cam, z_scale = pixel_directions(torch.as_tensor(K), pixels, 40)
    origins, dirs = pose_rays(xya, tilt, dirs_cam)
    for p in range(3):
        o, d, z = camera_rays(torch.as_tensor(K), torch.as_tensor(pose_matrix(xya[p].numpy(), tilt)), 30, 40, pixels)
        torch.testing.assert_close(origins[4 * p:4 * p + 4], o)
        torch.testing.assert_close(dirs[4 * p:4 * p + 4], d)
        torch.testing.assert_close(z_scale, z)


def test_downsampled_intrinsics_hit_block_centres():
    rgb = np.random.default_rng(0).integers(0, 256, (30, 41, 3), dtype=np.uint8)
    img, Kd = downsample_image(rgb, K, 4)
    assert img.shape == (7, 10, 3)
    np.testing.assert_allclose(img[2, 3].numpy(), rgb[8:12, 12:16].reshape(-1, 3).mean(0) / 255.0, rtol=1e-5)
    for i, j in ((0, 0), (6, 9), (2, 3)):
        down = np.linalg.solve(Kd.numpy(), [j, i, 1.0])
        full = np.linalg.solve(K, [4 * j + 1.5, 4 * i + 1.5, 1.0])
        np.testing.assert_allclose(down, full, atol=1e-12)
