"""scene_height_share and scene_colour_r2: what an encoder's latents hold over a scene's map frames
(scripts/height_share.py)."""

import pytest
import torch

from rnr.config import from_dict
from rnr.mapping.encoder import MapEncoder
from rnr.model import RNRMapModel, Variant
from scripts.height_share import scene_colour_r2, scene_height_share
from scripts.pe_ablation import pe_channel_mask
from tests.conftest import tiny_room

CFG = from_dict({"model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 8, "pe_bands": 2},
                           "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 8}}})


class HeightEcho(MapEncoder):
    """An encoder whose latents are its input's height channels of gamma(q): a function of height alone."""

    def forward(self, rgb, depth_m, position=None):
        keep = pe_channel_mask(self.pe_bands, "height").bool()
        return position[:, keep], None


@pytest.fixture(scope="module")
def scene():
    room = tiny_room(30, 0.25)
    assert len(room.map_frames) >= 2
    return room


class ColourEcho(MapEncoder):
    """An encoder whose latents are the pixel's colour (zero-padded): linear in the colour by design."""

    def forward(self, rgb, depth_m, position=None):
        return torch.cat([rgb, torch.zeros_like(rgb[:, :1]).expand(-1, self.latent_dim - 3, -1, -1)], 1), None


@pytest.mark.parametrize("echo, pe, probe, keys", [
    (HeightEcho, True, scene_height_share, ("height_r2", "height_r2_cell")),
    (ColourEcho, False, scene_colour_r2, ("colour_r2", "colour_r2_cell")),
], ids=["height", "colour"])
def test_latents_that_echo_the_probed_quantity_explain_it_in_full(scene, echo, pe, probe, keys):
    model = RNRMapModel(CFG.model, Variant(False, pe))
    model.encoder = echo(CFG.model.encoder, weight=False, pe=pe)
    result = probe(model, scene, CFG)
    for key in keys:
        assert result[key] == pytest.approx(1.0, abs=1e-9), key


@pytest.mark.parametrize("probe, keys", [
    (scene_height_share, ("height_r2", "height_r2_cell")),
    (scene_colour_r2, ("colour_r2", "colour_r2_cell")),
], ids=["height", "colour"])
def test_an_untrained_encoder_gives_shares_between_zero_and_one(scene, probe, keys):
    torch.manual_seed(0)
    result = probe(RNRMapModel(CFG.model, Variant(False, False)), scene, CFG)
    for key in keys:
        assert 0 < result[key] < 1, key
