"""Map building of a test scene: F_reg timings and, for a weighted encoder, its weight head's spread."""

import torch

from rnr.config import from_dict
from rnr.evaluation.recon import build_scene_map
from rnr.model import RNRMapModel, Variant
from tests.reliability.tiny_project import TINY_PARAMS, tiny_frames


def test_build_scene_map_reports_the_weight_heads_logit_spread():
    cfg = from_dict(TINY_PARAMS)
    scene = tiny_frames(13)
    torch.manual_seed(0)
    weighted = RNRMapModel(cfg.model, Variant(weight=True, pe=False)).eval()
    _, fresh = build_scene_map(weighted, scene, cfg)
    assert fresh["logit_std"] == 0.0 and fresh["logit_saturated"] == 0.0  # the head starts at zero
    with torch.no_grad():
        weighted.encoder.logit_head.bias.fill_(40.0)  # the dead head: every logit at +bound, beta uniform
    _, stuck = build_scene_map(weighted, scene, cfg)
    assert stuck["logit_saturated"] == 1.0 and stuck["logit_std"] < 1e-3
    assert fresh["observed_cells"] == stuck["observed_cells"] > 0 and fresh["freg_ms_median"] > 0
    _, plain = build_scene_map(RNRMapModel(cfg.model, Variant(weight=False, pe=False)).eval(), scene, cfg)
    assert "logit_std" not in plain and plain["observed_cells"] == fresh["observed_cells"]
