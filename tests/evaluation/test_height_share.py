"""scene_height_share: the height share of an encoder's latents over a scene's map frames."""

import pytest
import torch

from rnr.config import from_dict
from rnr.evaluation.height_share import scene_height_share
from rnr.evaluation.pe_ablation import pe_channel_mask
from rnr.mapping.encoder import MapEncoder
from rnr.training.autoencoder import RNRMapModel, Variant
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


def test_latents_that_are_the_heights_encoding_are_explained_in_full(scene):
    model = RNRMapModel(CFG.model, Variant(False, True))
    model.encoder = HeightEcho(CFG.model.encoder, weight=False, pe=True)
    share = scene_height_share(model, scene, CFG)
    assert share["height_r2"] == pytest.approx(1.0, abs=1e-9)
    assert share["height_r2_cell"] == pytest.approx(1.0, abs=1e-9)


def test_an_untrained_encoder_gives_shares_between_zero_and_one(scene):
    torch.manual_seed(0)
    share = scene_height_share(RNRMapModel(CFG.model, Variant(False, False)), scene, CFG)
    assert 0 < share["height_r2_cell"] < 1 and 0 < share["height_r2"] < 1
