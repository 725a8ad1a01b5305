"""The PE-channel ablation (scripts/pe_ablation.py): which channels each mask keeps, the masked encoder, and its
evaluation."""

import pytest
import torch

from rnr.config import EncoderConfig, from_dict
from rnr.evaluation.recon import build_scene_map
from rnr.mapping.encoder import MapEncoder
from rnr.mapping.positional import gamma_channels_first
from rnr.model import RNRMapModel, Variant
from scripts.pe_ablation import MASKS, evaluate_masks, masked_position, pe_channel_mask
from tests.reliability.tiny_project import TINY_PARAMS, tiny_frames


def changed_channels(coordinate: int, bands: int) -> torch.Tensor:
    """[6 bands] bool: the gamma channels that change when only ``coordinate`` of q changes."""
    q = torch.full((1, 3, 1, 1), 0.3)
    moved = q.clone()
    moved[0, coordinate] = -0.55
    return (gamma_channels_first(q, bands) != gamma_channels_first(moved, bands))[0, :, 0, 0]


def test_masks_keep_the_channels_of_their_coordinates():
    bands = 4
    height, cell_x, cell_y = (changed_channels(c, bands) for c in (2, 0, 1))
    assert torch.equal(pe_channel_mask(bands, "height").bool(), height)
    assert torch.equal(pe_channel_mask(bands, "cell").bool(), cell_x | cell_y)
    assert pe_channel_mask(bands, "all").sum() == 6 * bands and pe_channel_mask(bands, "none").sum() == 0
    assert pe_channel_mask(bands, "low_bands").sum() == 12  # 2 bands x sin / cos x 3 coordinates
    with pytest.raises(ValueError, match="unknown PE mask 'heigth'"):
        pe_channel_mask(bands, "heigth")


def test_masked_position_zeroes_the_dropped_channels_and_restores_the_encoder():
    torch.manual_seed(0)
    enc = MapEncoder(EncoderConfig(latent_dim=4, width=8, pe_bands=2), weight=False, pe=True)
    rgb, depth, position = torch.rand(1, 3, 7, 9), 1 + torch.rand(1, 1, 7, 9), torch.rand(1, 12, 7, 9) * 2 - 1
    mask = pe_channel_mask(2, "height")
    with torch.no_grad():
        full = enc(rgb, depth, position)[0]
        with masked_position(enc, mask):
            masked = enc(rgb, depth, position)[0]
        assert torch.equal(masked, enc(rgb, depth, position * mask.view(1, -1, 1, 1))[0])
        assert not torch.equal(masked, full)
        assert torch.equal(enc(rgb, depth, position)[0], full)  # restored after the block
    no_pe = MapEncoder(EncoderConfig(), weight=False, pe=False)
    with pytest.raises(ValueError, match="pe=False"), masked_position(no_pe, mask):
        pass
    with pytest.raises(ValueError, match="12 PE channels"), masked_position(enc, pe_channel_mask(3, "all")):
        pass


def test_evaluate_masks_renders_the_same_frames_from_each_masked_map():
    cfg = from_dict(TINY_PARAMS)
    scene = tiny_frames(13)
    torch.manual_seed(0)
    model = RNRMapModel(cfg.model, Variant(weight=False, pe=True)).eval()
    out = evaluate_masks(model, [scene], cfg, ["all", "none"], stride=5)
    assert set(out) == {"all", "none"} and out["all"]["frames"] == out["none"]["frames"] == 3
    with masked_position(model.encoder, pe_channel_mask(model.encoder.pe_bands, "none")):
        blank, _ = build_scene_map(model, scene, cfg)
    plain, _ = build_scene_map(model, scene, cfg)
    assert not torch.equal(blank.S, plain.S)  # the PE channels do reach the map
    assert set(MASKS) >= set(out)
    no_pe = RNRMapModel(cfg.model, Variant(weight=False, pe=False)).eval()
    assert evaluate_masks(no_pe, [scene], cfg, ["all"], stride=5)["all"]["frames"] == 3
    with pytest.raises(ValueError, match="pe=False"):
        evaluate_masks(no_pe, [scene], cfg, ["height"], stride=5)
