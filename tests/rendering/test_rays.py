import math

import torch

from rnr.rendering import camera_rays


def _pose(yaw: float, pitch: float, centre) -> torch.Tensor:
    """Camera-to-world pose looking along yaw (from +x towards +y), pitched down by ``pitch``; z up."""
    forward = torch.tensor([math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), -math.sin(pitch)],
                           dtype=torch.float64)
    right = torch.tensor([math.sin(yaw), -math.cos(yaw), 0.0], dtype=torch.float64)
    T = torch.eye(4, dtype=torch.float64)
    T[:3, 0], T[:3, 1], T[:3, 2] = right, torch.linalg.cross(forward, right), forward
    T[:3, 3] = torch.tensor(centre, dtype=torch.float64)
    return T


def test_centre_pixel_ray_is_the_optical_axis():
    H, W = 5, 7
    K = torch.tensor([[6.0, 0.0, 3.0], [0.0, 6.0, 2.0], [0.0, 0.0, 1.0]], dtype=torch.float64)
    T = _pose(0.7, 0.3, [1.0, -2.0, 1.5])
    origins, dirs, z_scale = camera_rays(K, T, H, W)
    centre = 2 * W + 3
    assert torch.allclose(dirs[centre], T[:3, 2], atol=1e-12)
    assert torch.allclose(z_scale[centre], torch.tensor(1.0, dtype=torch.float64))
    assert torch.allclose(origins, T[:3, 3].expand(H * W, 3))
    assert torch.allclose(dirs.norm(dim=-1), torch.ones(H * W, dtype=torch.float64))


def test_z_scale_turns_distance_into_z_depth_on_a_plane():
    H, W = 6, 8
    K = torch.tensor([[5.0, 0.0, 3.2], [0.0, 4.0, 2.7], [0.0, 0.0, 1.0]], dtype=torch.float64)
    T = _pose(-1.1, 0.2, [0.5, 0.3, 1.2])
    pixels = torch.tensor([0, 5, 17, 47])
    origins, dirs, z_scale = camera_rays(K, T, H, W, pixels)
    # the plane z_cam = 2.5 in front of the camera, in world: n . p = c with n the optical axis
    normal, offset = T[:3, 2], 2.5 + T[:3, 2] @ T[:3, 3]
    dist = (offset - origins @ normal) / (dirs @ normal)
    hits = origins + dist[:, None] * dirs
    z_cam = ((hits - T[:3, 3]) @ T[:3, :3])[:, 2]
    assert torch.allclose(z_cam, torch.full_like(z_cam, 2.5))
    assert torch.allclose(z_scale * dist, z_cam)
    # the hits project back onto their pixels
    cam = (hits - T[:3, 3]) @ T[:3, :3]
    uv = (cam @ K.T)[:, :2] / cam[:, 2:]
    assert torch.allclose(uv, torch.stack([pixels % W, pixels // W], dim=-1).double())


def test_float32_pose_gives_float32_rays():
    K = torch.tensor([[28.0, 0.0, 15.5], [0.0, 28.0, 11.5], [0.0, 0.0, 1.0]])
    origins, dirs, z_scale = camera_rays(K, torch.eye(4), 24, 32)
    assert origins.dtype == dirs.dtype == z_scale.dtype == torch.float32
    assert dirs.shape == (24 * 32, 3) and z_scale.shape == (24 * 32,)


def test_surface_points_are_the_back_projected_depth_of_each_pixel():
    """A ray's surface point at the sensor's z-depth is the pixel back-projected (rnr.mapping.registration)."""
    from rnr.mapping.registration import backproject_frames
    from rnr.rendering import surface_points
    g = torch.Generator().manual_seed(3)
    K = torch.tensor([[32.0, 0, 19.5], [0, 32.0, 14.5], [0, 0, 1]])
    T = torch.eye(4)
    T[:3, :3] = torch.linalg.qr(torch.randn(3, 3, generator=g))[0]
    T[:3, 3] = torch.tensor([1.0, -2.0, 1.4])
    depth = 0.5 + 3 * torch.rand(30, 40, generator=g)
    origins, dirs, z_scale = camera_rays(K, T, 30, 40)
    points = surface_points(origins, dirs, z_scale, depth.reshape(-1))
    expected = backproject_frames(depth[None], K, T[None])[0].reshape(-1, 3)
    torch.testing.assert_close(points, expected, atol=1e-5, rtol=0)
