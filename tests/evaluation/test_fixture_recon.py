"""The real-scene study (studies/real_scene): Table I's harness on the real SUN3D frames with tiny untrained models,
its table and figure, and its settings."""

import numpy as np
import pytest
import torch
import yaml

from rnr.config import from_dict
from rnr.evaluation.recon import LpipsMetric
from rnr.model import RNRMapModel, Variant
from studies.real_scene.fixture_recon import fixture_recon_markdown, plot_fixture_samples, recon_on_scene
from studies.real_scene.scene import load_real_scene
from tests.conftest import REPO

TINY = {"model": {"map": {"size": 48}, "encoder": {"width": 8, "latent_dim": 4, "pe_bands": 2},
                  "renderer": {"layers": 2, "width": 16, "pe_bands": 2, "samples": 8}}}


@pytest.fixture(scope="module")
def real_scene(fixture_dir):
    cfg = from_dict(TINY)
    scene, info = load_real_scene(fixture_dir / "export", "scene_sun3d_studyroom", cfg)
    return cfg, scene, info


def test_the_real_scene_is_resized_to_focal_128_with_gravity_estimated(real_scene):
    _, scene, info = real_scene
    assert scene.K[0, 0] == scene.K[1, 1] == 128.0
    assert len(scene) == 49  # 50 frames, frame 17's pose is -inf (dropped and counted)
    assert 1 <= len(scene.map_frames) < len(scene) and info["gravity"]["mode"] == "auto"


@pytest.mark.parametrize("variant", [Variant(False, False), Variant(True, True)])
def test_every_frame_is_rendered_once_into_seen_unseen_and_full(real_scene, variant):
    cfg, scene, _ = real_scene
    torch.manual_seed(0)
    model = RNRMapModel(cfg.model, variant).eval()
    out = recon_on_scene(model, scene, cfg, LpipsMetric(False))
    n, seen = len(scene), len(scene.map_frames)
    assert (out["seen"]["frames"], out["unseen"]["frames"], out["full"]["frames"]) == (seen, n - seen, n)
    full = (seen * out["seen"]["psnr"] + (n - seen) * out["unseen"]["psnr"]) / n
    assert out["full"]["psnr"] == pytest.approx(full)
    assert np.isfinite(out["full"]["map_gain_db"]) and out["map"]["observed_cells"] > 0
    s = out["samples"]
    assert not set(s["frames"].tolist()) & {int(i) for i in scene.map_frames}
    assert s["gt"].shape == s["pred"].shape == (len(s["frames"]), *scene.rgb.shape[1:]) and s["pred"].dtype == np.uint8
    assert "lpips" not in out["full"]


def result(psnr):
    return {"seen": {"psnr": psnr + 1, "ssim": 0.5, "frames": 5}, "unseen": {"psnr": psnr, "ssim": 0.4, "frames": 44},
            "full": {"psnr": psnr + 0.1, "ssim": 0.41, "frames": 49, "map_gain_db": 2.5},
            "map": {"observed_cells": 181}}


def test_rows_follow_table_one_with_the_synthetic_column_when_given():
    results = {"true_true": result(14.0), "false_false": result(13.0)}
    table = fixture_recon_markdown(results, {"false_false": 19.25, "true_true": 20.36}, "no lpips").splitlines()
    assert table[0].count("|") == table[1].count("|") == table[2].count("|") == 12
    assert table[2] == "| ✗ | ✗ | 14.00 | 0.500 | 13.00 | 0.400 | 13.10 | 0.410 | +2.50 | 181 | 19.25 |"
    assert table[3].startswith("| ✓ | ✓ | 15.00 |") and table[3].endswith("| 20.36 |")
    assert "5 Seen (the map's 10 %), 44 Unseen, 49 Full" in table[5] and "LPIPS n/a: no lpips." in table[5]
    plain = fixture_recon_markdown(results).splitlines()
    assert plain[0].count("|") == 11 and "synthetic" not in plain[0]


def test_the_figure_is_written(tmp_path):
    gt, pred = np.zeros((2, 8, 10, 3), np.uint8), np.full((2, 8, 10, 3), 200, np.uint8)
    sample = {"frames": np.array([3, 9]), "gt": gt, "pred": pred}
    plot_fixture_samples({"false_false": sample, "true_true": sample}, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 1000


@pytest.mark.parametrize("missing", ["seen", "full"])
def test_a_result_without_a_set_is_an_error(missing):
    r = result(13.0)
    del r[missing]
    with pytest.raises(KeyError):
        fixture_recon_markdown({"false_false": r})


def test_the_study_names_the_fixture_beside_the_clone(fixture_dir):
    fixture = yaml.safe_load((REPO / "studies/real_scene/params.yaml").read_text())["fixture"]
    scene = (REPO / fixture["root"] / fixture["scene"]).resolve()
    assert scene == (fixture_dir / "export" / "scene_sun3d_studyroom").resolve() and scene.is_dir()
