"""A renderer that really renders one tiny synthetic scene, fitted once per test session.

One single-room scene (``rnr.data.synthetic``) is rendered along its trajectory at 40 x 30 px; a latent
grid of the map's shape [D, U, V] and a small ``MapRenderer`` are fitted to those frames directly with
Adam (L1 colour + 0.1 L1 depth), a fixed number of steps (seeded, ~15 s on the 2-core CPU).
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from rnr.baselines.render_map import RenderMap
from rnr.config import MapConfig, RendererConfig, SyntheticConfig
from rnr.data.synthetic import intrinsics_matrix, make_scene, make_trajectory
from rnr.localization.pose import camera_tilt, planar_pose
from rnr.mapping import grid_for_scene
from rnr.rendering import MapRenderer, camera_rays

W, H, FRAMES, D, CELLS = 40, 30, 40, 8, 24
RENDERER = RendererConfig(layers=3, width=32, pe_bands=4, samples=16, near=0.1, far=6.0)
FIT_STEPS, FIT_RAYS = 500, 512


@pytest.fixture(autouse=True)
def _one_thread():
    """One intra-op thread: on 2 shared cores, two OpenMP threads waiting on each other run much slower."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def _fit(scene_seed: int = 3) -> SimpleNamespace:
    cfg = dataclasses.replace(SyntheticConfig(), min_rooms=1, max_rooms=1, frames_per_scene=FRAMES)
    scene = make_scene(cfg, seed=scene_seed)
    poses = make_trajectory(scene, cfg, np.random.default_rng(scene_seed))
    K = intrinsics_matrix(cfg)
    K[:2] *= W / cfg.width
    rgb, depth = (np.stack(x) for x in zip(*[scene.render(T, K, W, H) for T in poses], strict=True))
    grid = grid_for_scene(poses, MapConfig(size=CELLS, cell_size=0.25))
    rays = [camera_rays(torch.as_tensor(K), torch.as_tensor(T), H, W) for T in poses]
    origins, dirs, z_scale = (torch.cat(x).float() for x in zip(*rays, strict=True))
    target_rgb = torch.as_tensor(rgb).reshape(-1, 3).float() / 255.0
    target_depth = torch.as_tensor(depth).reshape(-1)

    torch.manual_seed(0)
    renderer = MapRenderer(RENDERER, D)
    latents = torch.nn.Parameter(torch.zeros(D, CELLS, CELLS))
    optimiser = torch.optim.Adam([{"params": renderer.parameters(), "lr": 5e-3}, {"params": [latents], "lr": 2e-2}])
    gen = torch.Generator().manual_seed(0)
    with torch.enable_grad():
        for _ in range(FIT_STEPS):
            idx = torch.randint(0, origins.shape[0], (FIT_RAYS,), generator=gen)
            out = renderer.render_rays(latents, grid.origin_xy, grid.cell_size, origins[idx], dirs[idx], z_scale[idx],
                                       stratified=True, generator=gen)
            valid = target_depth[idx] > 0
            loss = (out["rgb"] - target_rgb[idx]).abs().mean() + \
                0.1 * ((out["depth"] - target_depth[idx]).abs() * valid).mean()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
    observed = torch.ones(CELLS, CELLS, dtype=torch.bool)
    render_map = RenderMap(renderer, latents.detach(), grid.origin_xy, grid.cell_size, observed)
    return SimpleNamespace(scene=scene, render_map=render_map, rgb=rgb, depth=depth, poses=poses, K=K,
                           xya=planar_pose(poses), tilts=[camera_tilt(T) for T in poses])


@pytest.fixture(scope="session")
def fitted_scene() -> SimpleNamespace:
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _fit()
    finally:
        torch.set_num_threads(threads)
