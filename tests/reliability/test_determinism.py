"""Determinism on the CPU: two seeded runs of tiny training + map building + evaluation give identical
weights, maps and metrics (times excepted), for the PE-only variant and the plain RNR-Map."""

import pytest
import torch

from rnr.config import from_dict
from rnr.evaluation.recon import LpipsMetric, build_scene_map, evaluate_scene
from rnr.model import Variant, load_model
from rnr.training.autoencoder import train_autoencoder
from tests.reliability.tiny_project import TINY_PARAMS, tiny_frames

TIMES = ("seconds", "seconds_per_step", "freg_ms_median")


def _timeless(d):
    if isinstance(d, dict):
        return {k: _timeless(v) for k, v in d.items() if k not in TIMES}
    return d


def _run(tmp_path, variant, train, test):
    cfg = from_dict({**TINY_PARAMS, "eval_recon": {"lpips": False, "full_stride": 2}})
    summary = train_autoencoder(cfg, variant, train, tmp_path / "m.pt", tmp_path / "m.ckpt")
    model = load_model(tmp_path / "m.pt", cfg.model, variant)
    gmap, map_stats = build_scene_map(model, test, cfg)
    metrics = evaluate_scene(model, gmap, test, cfg, LpipsMetric(False))
    return summary, model.state_dict(), gmap, map_stats, metrics


@pytest.mark.parametrize("variant", [Variant(weight=False, pe=True), Variant(weight=False, pe=False)])
def test_two_seeded_runs_are_bit_identical(tmp_path, variant):
    train, test = [tiny_frames(11), tiny_frames(12)], tiny_frames(13)
    a = _run(tmp_path / "a", variant, train, test)
    b = _run(tmp_path / "b", variant, train, test)
    assert _timeless(a[0]) == _timeless(b[0])
    assert all(torch.equal(a[1][k], b[1][k]) for k in a[1])
    assert torch.equal(a[2].S, b[2].S) and torch.equal(a[2].N, b[2].N)
    assert _timeless(a[3]) == _timeless(b[3]) and a[4] == b[4]
