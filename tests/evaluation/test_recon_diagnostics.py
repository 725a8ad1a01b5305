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


def test_at_surface_scores_the_field_table_and_mean_colour_on_the_same_pixels(scene):
    """The table of a frame's own pixels scores above that frame's mean colour at its true points; the field image
    keeps the truth where the table holds nothing; a fresh renderer's colour is scored on those same pixels."""
    from rnr.config import Config
    from rnr.rendering import MapRenderer
    from studies.recon_diagnostics.oracle_renderer import at_surface
    cfg = Config()
    grid = grid_for_scene(scene.poses, cfg.model.map)
    bands = 8
    table = band_table(scene, np.array([0]), grid, cfg.model.map, bands)
    M = oracle_latents(table, latent_gain(cfg.model.renderer.latent_rms, 4 * bands))
    depth = scene.depth.copy()
    depth[0, :, : depth.shape[2] // 2] = 0  # the left half of frame 0 has no depth: nothing to score there
    half = type(scene)(**{**scene.__dict__, "depth": depth})
    torch.manual_seed(0)
    scores, image = at_surface(MapRenderer(cfg.model.renderer, 4 * bands), M, table, half, 0, cfg)
    assert 0.3 < scores["surface_share"] <= 0.5
    assert scores["table_at_surface_psnr"] > scores["oracle_at_surface_psnr"] > scores["field_at_surface_psnr"]
    assert image.shape == scene.rgb[0].shape and image.dtype == np.uint8
    left = np.s_[:, : depth.shape[2] // 2]
    assert np.array_equal(image[left], scene.rgb[0][left])
    assert not np.array_equal(image, scene.rgb[0])


def test_renderer_variants_are_named_mappings_of_param_changes_and_fill_the_table():
    from rnr.config import ConfigError
    from studies.recon_diagnostics.oracle_renderer import renderer_variants, results_table
    got = renderer_variants({"renderer_variants": {"paper": None, "feature": {"model.renderer.composite": "feature"}}})
    assert got == {"paper": {}, "feature": {"model.renderer.composite": "feature"}}
    for bad in ({}, {"renderer_variants": []}, {"renderer_variants": {"x": [1]}}):
        with pytest.raises(ConfigError, match="renderer_variants"):
            renderer_variants(bad)
    full = {"psnr": 20.0, "psnr_over_oracle": -1.0, "depth_abs_m": 0.3, "field_at_surface_psnr": 19.0,
            "table_at_surface_psnr": 25.0, "oracle_at_surface_psnr": 21.0, "depth_signed_median_m": -0.12,
            "density_profile": {"offsets_m": [-0.3, -0.2, -0.1, 0.0, 0.1], "median_per_m": [0.0, 1.0, 12.0, 20.0, 9.0]}}
    table = results_table({"paper": {"changes": {}, "full": full, "seconds": 12.3},
                           "feature": {"changes": {"model.renderer.composite": "feature"}, "full": full, "seconds": 4}})
    lines = table.strip().splitlines()
    assert len(lines) == 4 and "the paper's (defaults)" in lines[2]
    assert "`model.renderer.composite: feature`" in lines[3]
    assert "| 20.00 dB | -1.00 | 0.300 m | -0.120 m | -0.10 m | 19.00 dB | 25.00 dB | 21.00 dB | 12 |" in lines[2]


def test_density_profile_probes_the_field_around_each_true_surface_point(scene):
    """One row per probed valid pixel, one column per offset; the same frame gives the same rays (seeded)."""
    from rnr.config import Config
    from rnr.rendering import MapRenderer
    from studies.recon_diagnostics.oracle_renderer import PROFILE_OFFSETS_M, PROFILE_RAYS, density_profile
    cfg = Config()
    grid = grid_for_scene(scene.poses, cfg.model.map)
    table = band_table(scene, np.array([0]), grid, cfg.model.map, 8)
    M = oracle_latents(table, latent_gain(cfg.model.renderer.latent_rms, 32))
    torch.manual_seed(0)
    renderer = MapRenderer(cfg.model.renderer, 32)
    got = density_profile(renderer, M, grid, scene, 0)
    assert got.shape == (min(PROFILE_RAYS, int((scene.depth[0] > 0).sum())), len(PROFILE_OFFSETS_M))
    assert (got >= 0).all() and np.array_equal(got, density_profile(renderer, M, grid, scene, 0))


def test_the_ceiling_on_the_painted_pixels_only_separates_pixels_without_depth(scene):
    from studies.recon_diagnostics.ceiling import ceiling_results

    full = np.arange(len(scene))
    (row,), _ = ceiling_results([(scene, full)], [4], [1], CFG)
    assert row["frames"] == len(scene) and row["psnr_over_oracle"] > 0
    # half of every frame without depth: those pixels keep the mean colour, so only the painted half gains
    half = scene.depth.copy()
    half[:, :, : half.shape[2] // 2] = 0
    blind = type(scene)(**{**scene.__dict__, "depth": half})
    (cut,), _ = ceiling_results([(blind, full)], [4], [1], CFG)
    assert 0.4 < cut["painted_share"] < 0.6
    assert cut["painted_pixels_over_oracle"] > cut["psnr_over_oracle"] > 0
    # nearly every pixel painted: the two comparisons nearly agree
    assert row["painted_share"] > 0.95
    assert abs(row["painted_pixels_over_oracle"] - row["psnr_over_oracle"]) < 0.1


def test_ceiling_real_refuses_scene_folders_that_are_not_data_real_s():
    from pathlib import Path

    from rnr.config import Config, ConfigError
    from studies.common import check_real_scene_dirs

    cfg = Config()
    check_real_scene_dirs(cfg, [Path(r.root) / r.scene for r in cfg.data.real], "ceiling_real")
    check_real_scene_dirs(cfg, [Path(r.root + "/") / r.scene for r in cfg.data.real], "ceiling_real")
    with pytest.raises(ConfigError, match="ceiling_real: --scene-dir .* are not data.real's folders"):
        check_real_scene_dirs(cfg, [Path(cfg.data.real[0].root) / cfg.data.real[0].scene], "ceiling_real")
