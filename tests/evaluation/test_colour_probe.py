"""scene_colour_r2: the colour a trained encoder's latents carry over a scene's map frames."""

import pytest
import torch

from rnr.config import from_dict
from rnr.evaluation.colour_probe import scene_colour_r2
from rnr.mapping.encoder import MapEncoder
from rnr.training.autoencoder import RNRMapModel, Variant
from tests.conftest import tiny_room

CFG = from_dict({"model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 8, "pe_bands": 2},
                           "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 8}}})


class ColourEcho(MapEncoder):
    """An encoder whose latents are the pixel's colour (and a constant): linear in the colour by design."""

    def forward(self, rgb, depth_m, position=None):
        ones = torch.ones_like(rgb[:, :1])
        pad = torch.zeros_like(rgb[:, :1]).expand(-1, self.latent_dim - 4, -1, -1)
        return torch.cat([rgb, ones, pad], 1), None


@pytest.fixture(scope="module")
def scene():
    room = tiny_room(30, 0.25)
    assert len(room.map_frames) >= 2
    return room


def test_latents_that_are_the_colours_explain_them_in_full(scene):
    model = RNRMapModel(CFG.model, Variant(False, False))
    model.encoder = ColourEcho(CFG.model.encoder, weight=False, pe=False)
    share = scene_colour_r2(model, scene, CFG)
    assert share["colour_r2"] == pytest.approx(1.0, abs=1e-9)
    assert share["colour_r2_cell"] == pytest.approx(1.0, abs=1e-9)


def test_an_untrained_encoder_carries_some_colour_but_not_all(scene):
    torch.manual_seed(0)
    share = scene_colour_r2(RNRMapModel(CFG.model, Variant(False, False)), scene, CFG)
    assert 0 < share["colour_r2"] < 1 and 0 < share["colour_r2_cell"] <= 1
