"""Query map: the frame registered in its egocentric frame, camera at the centre of cell (c, c) heading +x."""

import math

import numpy as np
import pytest
import torch

from rnr.config import EncoderConfig, MapConfig, SyntheticConfig
from rnr.data.synthetic import intrinsics_matrix, make_scene, make_trajectory
from rnr.localization.pose import camera_tilt, planar_pose, pose_matrix
from rnr.localization.query import camera_cell, query_grid, query_map
from rnr.mapping import MapEncoder, MapGrid, register_frames

CAM = SyntheticConfig(width=40, height=30, fx=32.0, fy=32.0, cx=19.5, cy=14.5, frames_per_scene=6, max_rooms=1)


@pytest.fixture(scope="module")
def frame():
    scene = make_scene(CAM, seed=5)
    T = make_trajectory(scene, CAM, np.random.default_rng(5))[2]
    K = intrinsics_matrix(CAM)
    rgb, depth = scene.render(T, K, CAM.width, CAM.height)
    return (torch.from_numpy(rgb).permute(2, 0, 1)[None].float() / 255, torch.from_numpy(depth)[None],
            torch.from_numpy(K).float(), T)


@pytest.mark.parametrize("pe", [False, True])
def test_query_map_is_the_world_registration_at_yaw_zero_translated(frame, pe):
    rgb, depth, K, T = frame
    tilt = camera_tilt(T)
    torch.manual_seed(0)
    encoder = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=True, pe=pe)
    map_cfg, w, s = MapConfig(cell_size=0.25), 16, 0.25
    with torch.no_grad():
        q = query_map(encoder, rgb, depth, K, [tilt], w, map_cfg)
        # the same camera standing at (2, -1) heading +x, in a world grid that puts it at the centre of cell (c, c)
        T_world = torch.from_numpy(pose_matrix(np.array([2.0, -1.0, 0.0]), tilt)).float()[None]
        corner = -(camera_cell(w) + 0.5) * s
        grid = MapGrid(origin_xy=(2.0 + corner, -1.0 + corner), size=w, cell_size=s)
        world = register_frames(encoder, rgb, depth, K, T_world, grid, map_cfg)
    assert q.S.shape == (1, 4, w, w) and q.N.shape == (1, w, w) and q.M.shape == (1, 4, w, w)
    observed = (q.N > 0) & (world.N > 0)
    assert ((q.N > 0) != (world.N > 0)).sum() <= 2  # a point exactly on a cell boundary may round either way
    torch.testing.assert_close(q.M[:, :, observed[0]], world.S[:, :, observed[0]] / world.N[:, observed[0]],
                               atol=1e-4, rtol=1e-4)


def test_camera_at_the_window_centre_looks_along_plus_x(frame):
    rgb, depth, K, T = frame
    torch.manual_seed(0)
    encoder = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=False, pe=False)
    w = 32
    with torch.no_grad():
        q = query_map(encoder, rgb, depth, K, [camera_tilt(T)], w, MapConfig())
    c = camera_cell(w)
    u, v = torch.nonzero(q.N[0] > 0, as_tuple=True)
    assert len(u) > 10
    assert (u >= c).all()  # everything seen lies ahead of the camera
    # the horizontal field of view (about +-32 degrees) is centred on +x
    angles = torch.atan2(v.double() - c, u.double() - c + 1e-9)
    assert angles.abs().max() < math.radians(40) and abs(float(angles.mean())) < math.radians(12)
    grid = query_grid(w, 0.25)
    assert grid.cells(torch.zeros(1, 2, dtype=torch.float64)) == (torch.tensor([c]), torch.tensor([c]))
    assert planar_pose(pose_matrix(np.zeros(3), camera_tilt(T)))[2] == 0.0


def test_bad_shapes_are_rejected(frame):
    rgb, depth, K, T = frame
    encoder = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=False, pe=False)
    with pytest.raises(ValueError, match="tilts"):
        query_map(encoder, rgb, depth, K, [], 16, MapConfig())
    with pytest.raises(ValueError, match="depth"):
        query_map(encoder, rgb, depth[0], K, [camera_tilt(T)], 16, MapConfig())
