"""The reconstruction diagnostics (studies/recon_diagnostics): per-cell, per-height-band colour tables, painting
frames from them and oracle latents."""

import numpy as np
import pytest
import torch

from rnr.config import MapConfig
from rnr.evaluation.recon import image_metrics, mean_colour_image
from rnr.mapping.registration import MapGrid, grid_for_scene
from studies.recon_diagnostics.band_colours import band_table, latent_gain, oracle_latents, paint_frame
from tests.conftest import tiny_room

CFG = MapConfig()


@pytest.fixture(scope="module")
def scene():
    return tiny_room(6, 0.5)


def test_a_fine_table_of_a_frame_paints_that_frame_better_than_its_mean_colour(scene):
    base = grid_for_scene(scene.poses, CFG)
    fine = MapGrid(base.origin_xy, base.size * 8, base.cell_size / 8)
    coarse = band_table(scene, np.array([0]), base, CFG, 1)
    table = band_table(scene, np.array([0]), fine, CFG, 32)
    flat = mean_colour_image(scene.rgb[0])
    painted, share = paint_frame(table, scene, 0, CFG, flat)
    painted_coarse, _ = paint_frame(coarse, scene, 0, CFG, flat)
    assert share > 0.9
    psnr = image_metrics(painted, scene.rgb[0])["psnr"]
    assert psnr > image_metrics(painted_coarse, scene.rgb[0])["psnr"] > image_metrics(flat, scene.rgb[0])["psnr"]
    assert psnr > 25.0


def test_pixels_without_depth_keep_the_fallback(scene):
    grid = grid_for_scene(scene.poses, CFG)
    table = band_table(scene, np.array([0, 1]), grid, CFG, 4)
    blind = type(scene)(**{**scene.__dict__, "depth": np.zeros_like(scene.depth)})
    fallback = np.full_like(scene.rgb[0], 77)
    painted, share = paint_frame(table, blind, 0, CFG, fallback)
    assert share == 0.0 and np.array_equal(painted, fallback)


def test_oracle_latents_hold_each_band_s_colour_and_occupancy_share(scene):
    grid = grid_for_scene(scene.poses, CFG)
    bands = 8
    table = band_table(scene, np.asarray(scene.map_frames), grid, CFG, bands)
    gain = latent_gain(1.0, 4 * bands)
    M = oracle_latents(table, gain)
    assert M.shape == (4 * bands, grid.size, grid.size)
    feats = (M * gain).permute(1, 2, 0).reshape(grid.size, grid.size, bands, 4)
    observed = table.count.view(grid.size, grid.size, bands).sum(-1) > 0
    assert observed.any()
    shares = feats[..., 3].sum(-1)
    assert torch.allclose(shares[observed], torch.ones(int(observed.sum())), atol=1e-5)
    assert torch.all(shares[~observed] == 0)
    assert feats[..., :3].min() >= 0 and feats[..., :3].max() <= 1
