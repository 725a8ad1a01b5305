import numpy as np
import pytest
import torch

from rnr.config import EncoderConfig, MapConfig
from rnr.geometry import backproject, transform_points
from rnr.mapping.encoder import MapEncoder
from rnr.mapping.fusion import weighted_map
from rnr.mapping.registration import (
    MapGrid,
    backproject_frames,
    grid_for_scene,
    register,
    register_frames,
    register_reference,
    registration_cells,
    registration_mask,
)
from rnr.mapping.weights import pixel_weights

CFG = MapConfig(size=8, cell_size=0.25, height_min=-0.1, height_max=2.8, max_depth_m=6.0)
GRID = MapGrid(origin_xy=(-1.0, 0.5), size=8, cell_size=0.25)
K = torch.tensor([[128.0, 0.0, 3.5], [0.0, 128.0, 2.5], [0.0, 0.0, 1.0]])


def random_inputs(seed, b=2, d=5, h=6, w=7):
    """Latents, beta, points and depth with some pixels of every dropped kind."""
    gen = torch.Generator().manual_seed(seed)
    latents = torch.randn(b, d, h, w, generator=gen)
    beta = torch.rand(b, h, w, generator=gen)
    x = GRID.origin_xy[0] + (torch.rand(b, h, w, generator=gen) * 1.4 - 0.2) * 2.0  # 2 m map, 20 % beyond each side
    y = GRID.origin_xy[1] + (torch.rand(b, h, w, generator=gen) * 1.4 - 0.2) * 2.0
    z = torch.rand(b, h, w, generator=gen) * 3.4 - 0.3
    depth = torch.rand(b, h, w, generator=gen) * 7.0
    depth[torch.rand(b, h, w, generator=gen) < 0.1] = 0.0
    depth[0, 0, 0] = float("nan")
    return latents, beta, torch.stack((x, y, z), dim=-1), depth


def test_register_equals_the_reference_loop():
    for seed in range(3):
        latents, beta, pts, depth = random_inputs(seed)
        mask = registration_mask(pts, depth, GRID, CFG)
        assert 0 < mask.sum() < mask.numel()
        S, N = register(latents, beta, pts, depth, GRID, CFG)
        S_ref, N_ref = register_reference(latents, beta, pts, depth, GRID, CFG)
        assert S.shape == (2, 5, 8, 8) and N.shape == (2, 8, 8)
        torch.testing.assert_close(S, S_ref, atol=1e-5, rtol=0)
        torch.testing.assert_close(N, N_ref, atol=1e-5, rtol=0)
        assert torch.allclose(N.sum(dim=(1, 2)), (beta * mask).sum(dim=(1, 2)))


def test_precomputed_cells_give_the_same_sums_and_the_same_mask():
    latents, beta, pts, depth = random_inputs(4)
    cells = registration_cells(pts, depth, GRID, CFG)
    assert torch.equal(cells[0], registration_mask(pts, depth, GRID, CFG))
    u, v = GRID.cells(pts[..., :2])
    assert torch.equal(cells[1][cells[0]], u[cells[0]]) and torch.equal(cells[2][cells[0]], v[cells[0]])
    S, N = register(latents, beta, pts, depth, GRID, CFG)
    S_c, N_c = register(latents, beta, pts, depth, GRID, CFG, cells)
    assert torch.equal(S, S_c) and torch.equal(N, N_c)


def test_inf_raises_but_finite_values_whose_sum_overflows_do_not():
    latents, beta, pts, depth = random_inputs(5)
    registered = registration_mask(pts, depth, GRID, CFG).nonzero().tolist()
    big = latents.clone()
    for i, r, c in registered[:3]:
        big[i, 0, r, c] = 3e38  # finite, but the check's sum overflows to inf
    register(big, beta, pts, depth, GRID, CFG)
    i, r, c = registered[0]
    big[i, 2, r, c] = float("inf")
    with pytest.raises(ValueError, match="latents"):
        register(big, beta, pts, depth, GRID, CFG)


def test_dropped_points_are_not_counted():
    x0, y0 = GRID.origin_xy
    inside = (x0 + 0.3, y0 + 0.3, 1.0)
    cases = [  # (point, depth, registered?)
        (inside, 2.0, True),
        ((x0 + 1.99, y0 + 1.99, 2.8), 6.0, True),  # last cell, top of the band, range limit: kept
        ((x0, y0, -0.099), 0.5, True),  # first cell, bottom of the band
        (inside, 0.0, False),  # invalid depth
        (inside, -1.0, False),
        (inside, float("nan"), False),
        (inside, float("inf"), False),
        (inside, 6.01, False),  # beyond range
        ((x0 - 0.01, y0 + 0.3, 1.0), 2.0, False),  # outside the map: not clamped onto the border
        ((x0 + 2.0, y0 + 0.3, 1.0), 2.0, False),
        ((x0 + 0.3, y0 + 2.0, 1.0), 2.0, False),
        ((x0 + 0.3, y0 - 5.0, 1.0), 2.0, False),
        ((x0 + 0.3, y0 + 0.3, -0.11), 2.0, False),  # below the height band
        ((x0 + 0.3, y0 + 0.3, 2.81), 2.0, False),  # above it
    ]
    pts = torch.tensor([[[c[0] for c in cases]]], dtype=torch.float32)  # [1, 1, n, 3]
    depth = torch.tensor([[[c[1] for c in cases]]])
    keep = torch.tensor([[[c[2] for c in cases]]])
    assert torch.equal(registration_mask(pts, depth, GRID, CFG), keep)
    latents = torch.ones(1, 3, 1, len(cases))
    S, N = register(latents, torch.ones(1, 1, len(cases)), pts, depth, GRID, CFG)
    assert N.sum() == 3 and N[0, 1, 1] == 1 and N[0, 7, 7] == 1 and N[0, 0, 0] == 1
    assert S.sum() == 9


def test_an_empty_depth_frame_is_a_no_op():
    torch.manual_seed(0)
    encoder = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=True, pe=True)
    rgb = torch.rand(2, 3, 6, 7)
    depth = torch.rand(2, 6, 7) * 2 + 0.5
    T = torch.eye(4).repeat(2, 1, 1)
    T[:, :3, :3] = torch.tensor([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # looking along +x
    T[:, :3, 3] = torch.tensor([-0.8, 1.5, 1.2])
    full = register_frames(encoder, rgb, depth, K, T, GRID, CFG)
    depth[1] = 0.0
    T[1] = float("nan")  # no valid depth: the pose is never used
    part = register_frames(encoder, rgb, depth, K, T, GRID, CFG)
    assert full.count[1] > 0 and part.count[1] == 0
    assert (part.S[1] == 0).all() and (part.N[1] == 0).all()
    torch.testing.assert_close(part.S[0], full.S[0])
    assert part.count[0] == full.count[0] > 0


def test_register_frames_weights_sum_to_one_per_frame_or_count_pixels():
    torch.manual_seed(0)
    rgb = torch.rand(1, 3, 6, 7)
    depth = torch.rand(1, 6, 7) * 2 + 0.5
    T = torch.eye(4)[None].clone()
    T[0, :3, :3] = torch.tensor([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    T[0, :3, 3] = torch.tensor([-0.8, 1.5, 1.2])
    for weight in (True, False):
        encoder = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=weight, pe=not weight)
        local = register_frames(encoder, rgb, depth, K, T, GRID, CFG)
        assert local.S.shape == (1, 4, 8, 8) and local.count[0] > 10
        expected = 1.0 if weight else float(local.count[0])
        assert local.N.sum().item() == pytest.approx(expected, rel=1e-5)


def test_nan_inputs_at_registered_pixels_raise_naming_the_input():
    latents, beta, pts, depth = random_inputs(0)
    mask = registration_mask(pts, depth, GRID, CFG)
    registered, dropped = mask.nonzero()[0].tolist(), (~mask).nonzero()[0].tolist()
    bad = latents.clone()
    bad[dropped[0], :, dropped[1], dropped[2]] = float("nan")
    register(bad, beta, pts, depth, GRID, CFG)  # NaN at a dropped pixel is harmless
    bad[registered[0], 1, registered[1], registered[2]] = float("nan")
    with pytest.raises(ValueError, match="latents"):
        register(bad, beta, pts, depth, GRID, CFG)
    bad_beta = beta.clone()
    bad_beta[tuple(registered)] = float("nan")
    with pytest.raises(ValueError, match="beta"):
        register(latents, bad_beta, pts, depth, GRID, CFG)
    bad_pts = pts.clone()
    bad_pts[tuple(registered)] = float("nan")
    with pytest.raises(ValueError, match="points_world"):
        register(latents, beta, bad_pts, depth, GRID, CFG)
    encoder = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=False, pe=False)
    T = torch.eye(4).repeat(2, 1, 1)
    T[1, 0, 3] = float("nan")
    with pytest.raises(ValueError, match="T_wc"):
        register_frames(encoder, torch.rand(2, 3, 6, 7), torch.ones(2, 6, 7), K, T, GRID, CFG)


def test_gradients_flow_to_latents_and_logits():
    latents, _, pts, depth = random_inputs(1)
    latents.requires_grad_(True)
    logits = torch.randn(2, 6, 7, requires_grad=True)
    beta = pixel_weights(logits, registration_mask(pts, depth, GRID, CFG))
    S, N = register(latents, beta, pts, depth, GRID, CFG)
    (weighted_map(S, N) ** 2).sum().backward()
    for grad in (latents.grad, logits.grad):
        assert torch.isfinite(grad).all() and grad.abs().sum() > 0


def test_backproject_frames_matches_the_numpy_geometry():
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.5, 5.0, (2, 6, 7))
    Ks = np.stack([K.numpy(), np.array([[100.0, 0, 3.0], [0, 110.0, 2.0], [0, 0, 1]])])
    T = np.tile(np.eye(4), (2, 1, 1))
    T[1, :3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    T[:, :3, 3] = rng.normal(size=(2, 3))
    pts = backproject_frames(torch.tensor(depth), torch.tensor(Ks), torch.tensor(T))
    for i in range(2):
        expected = transform_points(T[i], backproject(depth[i], Ks[i]))
        np.testing.assert_allclose(pts[i].numpy(), expected, atol=1e-9)
    shared_K = backproject_frames(torch.tensor(depth, dtype=torch.float32), K, torch.tensor(T, dtype=torch.float32))
    np.testing.assert_allclose(shared_K[0].numpy(), transform_points(T[0], backproject(depth[0], Ks[0])), atol=1e-5)


def test_grid_for_scene_is_centred_and_snapped_to_whole_cells():
    cfg = MapConfig(size=16, cell_size=0.25)
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, :2, 3] = [[1.03, -2.0], [3.0, 0.9], [2.0, 0.1]]
    poses[2] = -np.inf  # an invalid ScanNet pose is skipped
    grid = grid_for_scene(poses, cfg)
    assert (grid.size, grid.cell_size) == (16, 0.25)
    for x0, c in zip(grid.origin_xy, ((1.03 + 3.0) / 2, (-2.0 + 0.9) / 2), strict=True):
        assert x0 / 0.25 == pytest.approx(round(x0 / 0.25))
        assert abs(x0 + 2.0 - c) <= 0.125 + 1e-9
    assert grid_for_scene(torch.tensor([[0.0, 0.0, 1.0], [2.0, 4.0, 0.0]]), cfg).origin_xy == (-1.0, 0.0)
    u, v = grid.cells(torch.tensor([[grid.origin_xy[0] + 0.3, grid.origin_xy[1] - 0.01]]))
    assert (u.item(), v.item()) == (1, -1)
    with pytest.raises(ValueError, match="no finite position"):
        grid_for_scene(poses[2:], cfg)
